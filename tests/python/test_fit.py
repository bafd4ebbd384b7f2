"""qcar.fit, qcar.load_model and qcar.ComponentModel against `qcar fit` / `qcar eval`."""
import math
import os

import numpy as np
import pytest

import qcar
from conftest import SOURCE, SPRING, read_json, run_qcar

SPIKES = os.path.join(SOURCE, "experiments", "examples", "spring_rig_spikes.csv")


def spring_fit(path=SPRING, **options):
    table = qcar.read_csv(path, ["deflection", "force"])
    return qcar.fit(table["deflection"], table["force"], x_unit=table.units["deflection"],
                    y_unit=table.units["force"], component="spring", x_name="deflection", y_name="force", **options)


def without_file(document):
    """The model file less what only a file has: its name, hash and CSV dialect."""
    document = dict(document)
    provenance = document["provenance"]
    document["provenance"] = dict(provenance, file="", sha256="", options=dict(provenance["options"], csv=None))
    return document


@pytest.mark.parametrize("cli_options, options", [
    ([], {}),
    (["--select", "elbow"], {"select": "elbow"}),
    (["--degree", "3", "--through-origin", "--cv-folds", "0"], {"degree": 3, "through_origin": True, "cv_folds": 0}),
    (["--min-degree", "2", "--max-degree", "6", "--select", "cv", "--fixed-intercept", "55"],
     {"min_degree": 2, "max_degree": 6, "select": "cv", "fixed_intercept": 55.0}),
    (["--robust", "bisquare"], {"robust": "bisquare", "path": SPIKES}),
    (["--robust", "huber", "--degree", "4", "--level", "0.9", "--simultaneous"],
     {"robust": "huber", "degree": 4, "level": 0.9, "simultaneous": True, "path": SPIKES}),
])
def test_model_file_equals_the_cli_bit_for_bit(tmp_path, cli_options, options):
    out = tmp_path / "spring.json"
    path = options.get("path", SPRING)
    run_qcar("fit", path, "--x", "deflection", "--y", "force", "--component", "spring", "--json", out,
             *cli_options)
    cli = read_json(out)
    fit = spring_fit(**options)
    assert cli["version"] == 3 and cli["uncertainty"]["covariance"]
    assert cli["provenance"]["options"]["csv"]["delimiter"] == "," and fit.model.provenance["options"]["csv"] is None
    # json.loads reads the shortest round-trip text both sides write: equal
    # floats are equal bits.
    assert without_file(fit.model.to_dict()) == without_file(cli)
    assert cli["provenance"]["file"] == path and fit.model.provenance["file"] == ""
    np.testing.assert_array_equal(fit.coefficients, np.array(cli["coefficients"]))
    np.testing.assert_array_equal(fit.coefficients_si, np.array(cli["coefficients_si"]))
    np.testing.assert_array_equal(fit.stderr, np.array(cli["stats"]["stderr"]))
    np.testing.assert_array_equal(fit.ci95, np.array(cli["stats"]["ci95"]))


@pytest.mark.parametrize("path, cli_options, options", [
    (SPRING, [], {}),
    (SPIKES, ["--robust", "bisquare", "--level", "0.99"], {"robust": "bisquare", "level": 0.99}),
])
def test_repr_is_the_cli_summary(path, cli_options, options):
    printed = run_qcar("fit", path, "--x", "deflection", "--y", "force", "--component", "spring",
                       *cli_options).stdout
    headline, csv_line, rest = printed.split("\n", 2)
    assert headline.startswith(path + ": force [N] vs deflection [mm], 302 points, spring")
    assert csv_line.startswith("csv: delimiter ','")  # a file's dialect; arrays have none
    text = repr(spring_fit(path, **options))
    assert text.split("\n", 1)[0] == headline[len(path) + 2:]
    assert text.split("\n", 1)[1] == rest
    assert "bands (" in rest and ("robust: bisquare" in rest) == ("robust" in options)


def test_robust_weights_equal_the_cli_weights_out(tmp_path):
    out = tmp_path / "weights.csv"
    run_qcar("fit", SPIKES, "--x", "deflection", "--y", "force", "--component", "spring", "--robust", "bisquare",
             "--weights-out", out)
    cli = np.genfromtxt(out, delimiter=",", names=True)
    fit = spring_fit(SPIKES, robust="bisquare")
    np.testing.assert_array_equal(fit.robust_weights, cli["robust_weight"])
    assert fit.robust["method"].startswith("bisquare") and fit.robust["converged"]
    # The spikes (+250 N on every 25th sample) are the points rejected.
    assert set(np.flatnonzero(fit.robust_weights < 0.1)) == set(range(24, 302, 25))  # i + 1 divisible by 25
    assert spring_fit().robust_weights is None and spring_fit().robust is None


@pytest.mark.parametrize("kind, extra", [("prediction", []), ("confidence", []),
                                         ("prediction", ["--level", "0.9", "--simultaneous"]),
                                         ("confidence", ["--level", "0.99", "--simultaneous"])])
def test_intervals_equal_qcar_eval_interval(tmp_path, kind, extra):
    out = tmp_path / "spring.json"
    run_qcar("fit", SPRING, "--x", "deflection", "--y", "force", "--component", "spring", "--json", out)
    at = [20, 60.5, 200, 349.9, 400]
    printed = run_qcar("eval", out, *map(str, at), "--interval", kind, *extra).stdout.splitlines()
    rows = [list(map(float, line.split(",")[:4])) for line in printed if not line.startswith("#")]
    level = float(extra[1]) if extra else 0.95
    simultaneous = "--simultaneous" in extra
    for source in (qcar.load_model(out), spring_fit()):
        band = (source.prediction_interval if kind == "prediction" else source.confidence_band)(
            at, level, simultaneous=simultaneous)
        for row, fitted, low, high in zip(rows, band.fitted, band.low, band.high):
            assert row[1:] == [fitted, low, high]
        assert band.description in printed[1]
    # In other units: 0.2 m is 200 mm; kN is 1000 N.
    model = qcar.load_model(out)
    one = (model.prediction_interval if kind == "prediction" else model.confidence_band)(
        0.2, level, simultaneous=simultaneous, unit="m", output_unit="kN")
    assert isinstance(one.low, float)
    assert one.low == pytest.approx(rows[2][2] / 1000, rel=1e-15)
    assert one.high == pytest.approx(rows[2][3] / 1000, rel=1e-15)


def test_prediction_interval_covers_new_observations():
    # A generator with a known truth: y = 1 + 2x - x^2 + N(0, 0.05). Over
    # repeated experiments (a fresh record, a fit, a fresh observation at each
    # x) the 95 % pointwise interval covers the new observation 95 % of the
    # time; the simultaneous (Working-Hotelling) confidence band holds the
    # true curve at all nine x at once at least 95 % of the time.
    rng = np.random.default_rng(7)
    x = np.linspace(0, 2, 60)
    at = np.linspace(0, 2, 9)
    truth = lambda v: 1 + 2 * v - v ** 2  # noqa: E731
    pointwise, simultaneous = [], []
    for _ in range(600):
        fit = qcar.fit(x, truth(x) + rng.normal(0, 0.05, x.size), degree=2)
        fresh = truth(at) + rng.normal(0, 0.05, at.size)
        band = fit.prediction_interval(at)
        curve = fit.confidence_band(at, simultaneous=True)
        pointwise.append((fresh >= band.low) & (fresh <= band.high))
        simultaneous.append(np.all((truth(at) >= curve.low) & (truth(at) <= curve.high)))
    assert 0.935 < np.mean(pointwise) < 0.965
    assert np.mean(simultaneous) >= 0.95
    narrower = fit.confidence_band(at)
    assert np.all(narrower.high - narrower.low < band.high - band.low)
    with pytest.raises(qcar.InputError) as e:
        fit.prediction_interval(at, level=1.5)
    assert e.value.field == "level"


def test_statistics_degree_table_and_si_uncertainty():
    fit = spring_fit()
    assert fit.degree == 4 and fit.selection == "min bic"
    assert fit.statistics["n"] == 302 and fit.statistics["dof"] == 297
    table = fit.degrees
    degrees = list(table["degree"])
    assert degrees == list(range(1, 11))
    assert np.argmin(np.asarray(table["bic"])) == degrees.index(4)
    try:
        import pandas
        assert isinstance(table, pandas.DataFrame)
    except ImportError:
        assert isinstance(table, dict)
    # SI: x in mm (1e-3 m), so the coefficient of x^k and its errors scale by 1e3^k.
    for k in range(5):
        assert fit.stderr_si[k] == pytest.approx(fit.stderr[k] * 1e3 ** k, rel=1e-15)
        assert fit.ci95_si[k][0] == pytest.approx(fit.ci95[k][0] * 1e3 ** k, rel=1e-15)
    # The interval is the estimate +- t(0.975, dof) * stderr.
    half = (fit.ci95[:, 1] - fit.ci95[:, 0]) / 2
    np.testing.assert_allclose(half / fit.stderr, 1.9680, rtol=2e-4)


def test_evaluation_equals_qcar_eval(tmp_path):
    out = tmp_path / "spring.json"
    run_qcar("fit", SPRING, "--x", "deflection", "--y", "force", "--component", "spring", "--json", out)
    printed = run_qcar("eval", out, "20", "100", "350", "400").stdout.splitlines()[1:]
    model = qcar.load_model(out)
    y, inside = model([20, 100, 350, 400], with_domain=True)
    for line, yi, flag in zip(printed, y, inside):
        cells = line.split(",")
        assert float(cells[1]) == yi
        assert flag == (len(cells) == 2)
    assert list(inside) == [False, True, True, False]
    # Other units: 0.1 m is 100 mm; kN is 1000 N.
    assert model(0.1, unit="m") == y[1]
    assert model(100, output_unit="kN") == pytest.approx(y[1] / 1000, rel=1e-15)
    si = model.coefficients_in("m", "N")
    np.testing.assert_allclose(si, model.coefficients_si, rtol=1e-15)


def test_save_and_load_round_trip(tmp_path):
    fit = spring_fit()
    path = tmp_path / "saved.json"
    fit.save(path)
    assert path.read_text() == fit.to_json()
    assert qcar.load_model(path).to_json() == fit.to_json()
    os.chmod(path, 0o444)  # no write bit: replaced only with force (the rule holds for root too)
    with pytest.raises(qcar.InputError) as e:
        fit.save(path)
    assert "force" in str(e.value)
    fit.save(path, force=True)
    assert path.read_text() == fit.to_json()


def test_weights_and_zero_weight_points():
    x = np.linspace(0, 1, 50)
    rng = np.random.default_rng(4)
    y = 2 + 3 * x + rng.normal(0, 0.1, x.size)
    w = np.ones_like(x)
    w[::7] = 0  # dropped points
    fit = qcar.fit(x, y, w=w, degree=1)
    kept = w > 0
    exact = np.polyfit(x[kept], y[kept], 1)[::-1]
    np.testing.assert_allclose(fit.coefficients, exact, rtol=1e-12)
    assert fit.statistics["n"] == kept.sum()


def test_errors_name_the_field():
    with pytest.raises(qcar.InputError) as e:
        qcar.fit([1, 2, 3], [1, 2, 3], w=[1, -1, 1], degree=1)
    assert e.value.field == "w[1]" and "negative" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(qcar.InputError) as e:
        qcar.fit([1, 2, 3], [1, 2, 3], x_unit="N", component="spring")
    assert e.value.field == "x_unit" and "measures force" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.fit([1, 2, 3], [1, 2, 3], x_unit="furlong")
    assert e.value.field == "x_unit"
    with pytest.raises(qcar.InputError) as e:
        qcar.fit([1, 1, 1, 1], [1, 2, 3, 4], degree=2)
    assert "distinct" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.fit([1, 2, math.nan], [1, 2, 3])
    assert e.value.field == "x[2]"
    with pytest.raises(qcar.InputError) as e:
        qcar.fit([1, 2, 3], [1, 2, 3], select="best")
    assert "best" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.load_model(os.path.join(os.path.dirname(SPRING), "SOURCE.md"))
    assert e.value.file.endswith("SOURCE.md")


def test_arrays_of_other_layouts_are_accepted():
    x = np.linspace(-1, 1, 40)
    y = 1 - x + 2 * x ** 2
    strided = np.column_stack([x, y])  # columns are strided views
    as_int = (10 * x).astype(int)
    a = qcar.fit(strided[:, 0], strided[:, 1], degree=2)
    b = qcar.fit(list(x), list(y), degree=2)
    assert a.to_json() == b.to_json()
    assert qcar.fit(as_int, as_int * 2.0, degree=1).coefficients[1] == pytest.approx(2.0)
