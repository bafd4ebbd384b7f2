"""qcar.identify against `qcar identify` on a damper record with a known truth:
a viscous cubic plus Coulomb friction, 25 N, and 2 N of noise (generated here)."""
import json
import math

import numpy as np
import pytest

import qcar
from conftest import read_json, run_qcar

FRICTION = 25.0  # N, the truth


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    rng = np.random.default_rng(7)
    t = np.arange(1600) / 200.0
    v = 80 * np.sin(2 * math.pi * 0.8 * t) + 30 * np.sin(2 * math.pi * 2.1 * t)  # mm/s
    d = np.cumsum(v) / 200.0  # mm
    force = 1.2 * v + 4e-4 * v ** 3 / 100 + FRICTION * np.tanh(v / 2) + rng.normal(0, 2, t.size)
    path = tmp_path_factory.mktemp("identify") / "damper.csv"
    with open(path, "w") as f:
        f.write("t_s,velocity [mm/s],force [N],travel [mm]\n")
        for row in zip(t, v, force, d):
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    return path


# aux=False: without the travel column, for runs that would not read it (an
# unread --aux column is an error, fit/aux_use.h).
def cli_report(tmp_path, path, *options, aux=True):
    report, model = tmp_path / "r.json", tmp_path / "m.json"
    run_qcar("identify", path, "--x", "velocity", "--y", "force", "--t", "t_s", *(["--aux", "travel"] if aux else []),
             "--component", "damper", "--report", report, "--model-out", model, *options)
    return read_json(report), read_json(model)


def module_report(path, aux=True, **settings):
    table = qcar.read_csv(path)
    return qcar.identify(table["t_s"], table["velocity"], table["force"], aux=[table["travel"]] if aux else None,
                         x_unit=table.units["velocity"], y_unit=table.units["force"], t_unit=table.units["t_s"],
                         aux_units=["mm"] if aux else None,
                         component="damper", x_name="velocity", y_name="force", **settings)


def without_source(document, *keys):
    out = dict(document)
    for key in keys:
        out[key] = dict(out[key])
        # What only a file has, and where the units came from (its header; a script
        # passes them as arguments).
        for field in ("file", "sha256", "t", "aux", "csv", "x_unit_source", "y_unit_source"):
            out[key].pop(field, None)
        if "options" in out[key]:
            out[key]["options"] = {k: v for k, v in out[key]["options"].items() if k != "csv"}
        if "columns" in out[key]:  # arrays have no time and aux column names
            out[key]["columns"] = {k: v for k, v in out[key]["columns"].items()
                                   if k not in ("t", "aux", "x_unit_source", "y_unit_source")}
    return out


def test_report_and_model_equal_the_cli(tmp_path, record):
    cli, cli_model = cli_report(tmp_path, record, "--effects", "coulomb_friction,hysteresis,lag")
    result = module_report(record, effects=["coulomb_friction", "hysteresis", "lag"])
    assert without_source(result.report, "input") == without_source(cli, "input")
    assert cli["input"]["csv"]["delimiter"] == "," and result.report["input"]["csv"] is None
    assert [e["type"] for e in result.report["effects_added"]] == ["coulomb_friction"]
    friction = result.report["effects_added"][0]["parameters"]["force"]
    low, high = result.report["effects_added"][0]["intervals"]["force"]
    assert low < FRICTION < high and abs(friction - FRICTION) < 1.5
    model = result.model.to_dict()
    assert without_source(model, "provenance") == without_source(cli_model, "provenance")
    assert model["version"] == 2 and result.model.version == 2
    assert "coulomb_friction" in result.summary and "ADDED" in result.summary
    residuals = result.residuals
    assert set(residuals) == {"t", "x", "y", "baseline", "final", "residual_before", "residual_after", "role"}
    assert set(np.unique(residuals["role"])) == {0, 1, 2}
    np.testing.assert_allclose(residuals["y"] - residuals["final"], residuals["residual_after"], atol=1e-9)
    assert np.std(residuals["residual_after"]) < np.std(residuals["residual_before"])


def test_protocol_options_equal_the_cli(tmp_path, record):
    options = ("--split", "0.6,0.2,0.2", "--min-improvement", "0.02", "--effects", "coulomb_friction,lag")
    cli, _ = cli_report(tmp_path, record, *options, aux=False)
    result = module_report(record, aux=False, split=[0.6, 0.2, 0.2], min_improvement=0.02,
                           effects=["coulomb_friction", "lag"])
    assert without_source(result.report, "input") == without_source(cli, "input")
    assert result.report["protocol"]["method"].startswith("time-ordered split 0.6,0.2,0.2")
    assert "2 %" in result.report["protocol"]["acceptance"]
    n = len(result.residuals["role"])
    assert abs(result.report["protocol"]["test_rows"] - 0.2 * n) <= 2


def test_screening_windows_equal_the_cli(tmp_path, record):
    cli, _ = cli_report(tmp_path, record, "--screen-samples", "400", aux=False)
    result = module_report(record, aux=False, screen_samples=400)
    assert without_source(result.report, "input") == without_source(cli, "input")
    assert 400 <= result.report["protocol"]["screen_rows"] < 450
    assert any(trial.get("screened_out") for step in result.report["steps"] for trial in step)


def test_a_validate_record_is_the_test_set_as_on_the_cli(tmp_path, record):
    lines = open(record).read().splitlines()
    head, rows = lines[0], lines[1:]
    fit_file, test_file = tmp_path / "fit.csv", tmp_path / "test.csv"
    fit_file.write_text("\n".join([head] + rows[:1200]) + "\n")
    test_file.write_text("\n".join([head] + rows[1200:]) + "\n")
    cli, _ = cli_report(tmp_path, fit_file, "--validate", test_file, "--effects", "coulomb_friction", aux=False)
    other = qcar.read_csv(test_file)
    result = module_report(fit_file, aux=False, effects=["coulomb_friction"],
                           validate={"t": other["t_s"], "x": other["velocity"], "y": other["force"]})
    assert result.report["test"]["n"] == cli["test"]["n"] == 400
    for key in ("fit", "select", "test"):
        assert result.report[key]["rmse"] == pytest.approx(cli[key]["rmse"], rel=1e-12)
    assert result.report["parameters"] == cli["parameters"]
    with pytest.raises(qcar.InputError) as e:
        module_report(fit_file, split=[0.7, 0.15, 0.15], validate={"t": other["t_s"], "x": other["velocity"],
                                                                    "y": other["force"], "aux": [other["travel"]]})
    assert e.value.field == "--split"


def test_the_identified_damper_runs_in_a_vehicle(tmp_path, record):
    result = module_report(record, aux=False, effects=["coulomb_friction"])
    car = qcar.Vehicle("light").replace(damper=result.model,
                                        damper_scaling={"method": "factors", "force_scale": 10, "input_scale": 1})
    run = qcar.simulate(car, "sine:amplitude=0.01,frequency=1.5", 2)
    assert run.metrics["components"]["damper"]["effects"] == ["coulomb_friction"]
    path = tmp_path / "damper.json"
    result.model.save(path)
    cli = tmp_path / "m.json"
    car.save(tmp_path / "car.json")
    run_qcar("sim", "--vehicle", tmp_path / "car.json", "--road", "sine:amplitude=0.01,frequency=1.5", "--t-end", "2",
             "--json", cli)
    assert run.metrics["metrics"] == read_json(cli)["metrics"]


def test_identify_errors_name_the_argument(record):
    table = qcar.read_csv(record)
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(None, table["velocity"], table["force"], x_unit="mm", component="damper")
    assert e.value.field == "x_unit" and "velocity" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(table["t_s"][:10], table["velocity"], table["force"], x_unit="mm/s", y_unit="N",
                      component="damper")
    assert e.value.field == "t"
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(None, table["velocity"], table["force"], x_unit="mm/s", y_unit="N", component="damper",
                      lowpass_hz=5)
    assert e.value.field == "--lowpass-hz" and "time" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(None, table["velocity"], table["force"], component="damper", smoothness=3)
    assert "smoothness" in str(e.value)
    # Units are never guessed: an array without one names its argument.
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(table["t_s"], table["velocity"], table["force"], y_unit="N", component="damper")
    assert e.value.field == "x_unit" and "assume_si=True" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(table["t_s"], table["velocity"], table["force"], x_unit="mm/s", component="damper")
    assert e.value.field == "y_unit"


def write_mr_record(path, t, v, force, volts):
    """An MR damper record as a CSV for `qcar identify` (t in s, SI units in the header)."""
    with open(path, "w") as f:
        f.write("t_s,velocity [m/s],force [N],volts [V]\n")
        for row in zip(t, v, force, volts):
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    return path


def test_a_voltage_schedules_the_friction_as_on_the_cli(tmp_path):
    # An MR damper with a known truth: friction 40 + 80 u N, u the voltage (0..2 V).
    rng = np.random.default_rng(11)
    t = np.arange(4000) / 200.0
    v = 0.1 * np.sin(2 * math.pi * t) + 0.05 * np.sin(2 * math.pi * 2.7 * t + 0.3)
    u = 0.5 * np.floor(np.fmod(t / 0.8, 5.0))
    force = 1500 * v + (40 + 80 * u) * np.tanh(v / 0.02) + rng.normal(0, 5, t.size)
    path = write_mr_record(tmp_path / "mr.csv", t, v, force, u)
    report = tmp_path / "r.json"
    run_qcar("identify", path, "--x", "velocity", "--y", "force", "--t", "t_s", "--t-unit", "s", "--aux", "voltage=volts:V",
             "--component", "damper", "--effects", "coulomb_friction", "--max-degree", "5", "--report", report)
    cli = read_json(report)
    result = qcar.identify(t, v, force, aux={"voltage": u}, aux_units={"voltage": "V"}, component="damper",
                           x_unit="m/s", y_unit="N", t_unit="s",
                           x_name="velocity", y_name="force", effects=["coulomb_friction"], max_degree=5)
    document = json.loads(result.model.to_json())  # the model file carries the schedule (version 4)
    assert document["version"] == 4 and document["schedule"]["role"] == "voltage"
    assert document["effects"][0]["schedule"]["slopes"]["force"] == pytest.approx(
        cli["effects_added"][0]["schedule"]["slopes"]["force"]["value"], rel=1e-9)
    schedule = result.report["effects_added"][0]["schedule"]
    assert schedule == cli["effects_added"][0]["schedule"]
    assert schedule["input"] == "voltage" and schedule["slopes"]["force"]["unit"] == "N/V"
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(t, v, force, aux={"voltage": u, "temperature": u}, component="damper", x_unit="m/s",
                      y_unit="N", t_unit="s", aux_units={"voltage": "V", "temperature": "K"})
    assert "nothing uses it" in str(e.value) and "a law takes one" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(t, v, force, aux={"voltage": u}, aux_units={"voltage": "mm"}, component="damper",
                      x_unit="m/s", y_unit="N", t_unit="s")
    assert "voltage" in str(e.value)
    # A role no part of the run reads is an error naming it, as `--aux` is
    # on the CLI (fit/aux_use.h): here the voltage, with nothing to schedule.
    with pytest.raises(qcar.InputError) as e:
        qcar.identify(t, v, force, aux={"voltage": u}, aux_units={"voltage": "V"}, component="damper",
                      x_unit="m/s", y_unit="N", t_unit="s", max_effects=0)
    assert "aux['voltage']" in str(e.value) and "no part of this run reads the voltage" in str(e.value)


def test_an_unread_displacement_is_an_error(record):
    with pytest.raises(qcar.InputError) as e:
        module_report(record, effects=["coulomb_friction"])
    assert "aux[0]" in str(e.value) and "no part of this run reads the displacement" in str(e.value)


def test_a_joint_law_is_chosen_and_simulated_as_on_the_cli(tmp_path):
    # A damper whose force-velocity slope changes with stroke: F = 1500 v +
    # 20000 d + 60000 d v + N(0, 5 N), v = dd/dt of a two-tone stroke (SI).
    rng = np.random.default_rng(5)
    t = np.arange(3000) * 0.002
    w1, w2 = 2 * math.pi * 0.7, 2 * math.pi * 1.9
    d = 0.02 * np.sin(w1 * t) + 0.015 * np.sin(w2 * t + 1)
    v = 0.02 * w1 * np.cos(w1 * t) + 0.015 * w2 * np.cos(w2 * t + 1)
    force = 1500 * v + 20000 * d + 60000 * d * v + rng.normal(0, 5, t.size)
    path = tmp_path / "dyno.csv"
    with open(path, "w") as f:
        f.write("t_s,velocity [m/s],force [N],travel [m]\n")
        for row in zip(t, v, force, d):
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    report, model = tmp_path / "r.json", tmp_path / "m.json"
    run_qcar("identify", path, "--x", "velocity", "--y", "force", "--t", "t_s", "--t-unit", "s",
             "--aux", "displacement=travel", "--component", "damper", "--effects", "position_dependence",
             "--joint", "displacement", "--report", report, "--model-out", model)
    cli = read_json(report)["joint_law"]
    result = qcar.identify(t, v, force, aux={"displacement": d}, aux_units={"displacement": "m"}, component="damper",
                           x_unit="m/s", y_unit="N", t_unit="s", x_name="velocity", y_name="force",
                           effects=["position_dependence"], joint=["displacement"])
    assert result.report["joint_law"]["chosen"] and cli["chosen"]
    assert result.report["joint_law"]["parameters"] == cli["parameters"]
    assert result.model.version == 6 and result.model.joint["total_degree"] == 2
    car = qcar.Vehicle("light").replace(damper=result.model)
    run = qcar.simulate(car, "sine:amplitude=0.01,frequency=1.5", 1)
    car.save(tmp_path / "car.json")
    sim = tmp_path / "sim.json"
    run_qcar("sim", "--vehicle", tmp_path / "car.json", "--road", "sine:amplitude=0.01,frequency=1.5", "--t-end", "1",
             "--json", sim)
    assert run.metrics["metrics"] == read_json(sim)["metrics"]
    plain = qcar.simulate("light", "sine:amplitude=0.01,frequency=1.5", 1)
    assert plain.metrics["metrics"] != run.metrics["metrics"]


def test_a_lagged_voltage_gives_the_version_7_model_as_on_the_cli(tmp_path):
    # An MR damper whose friction 40 + 80 u N follows the field u, which lags
    # the command s by tau = 30 ms (tau du/dt = s - u, u(0) = s(0); RK4 here,
    # 20 substeps a sample).
    rate, tau, substeps = 500.0, 0.03, 20
    t = np.arange(10000) / rate
    command = lambda time: 1 + np.tanh(4 * np.sin(2 * math.pi * 2 * time))
    u = np.empty_like(t)
    u[0] = command(0.0)
    h = 1 / (rate * substeps)
    for k in range(1, t.size):
        x = u[k - 1]
        for j in range(substeps):
            s = t[k - 1] + j * h
            k1 = (command(s) - x) / tau
            k2 = (command(s + h / 2) - (x + h / 2 * k1)) / tau
            k3 = (command(s + h / 2) - (x + h / 2 * k2)) / tau
            k4 = (command(s + h) - (x + h * k3)) / tau
            x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        u[k] = x
    v = 0.1 * np.sin(2 * math.pi * t) + 0.05 * np.sin(2 * math.pi * 2.7 * t + 0.3)
    force = 1500 * v + (40 + 80 * u) * np.tanh(v / 0.02) + np.random.default_rng(5).normal(0, 5, t.size)
    s = command(t)
    path = write_mr_record(tmp_path / "mr.csv", t, v, force, s)
    model_file = tmp_path / "m.json"
    run_qcar("identify", path, "--x", "velocity", "--y", "force", "--t", "t_s", "--t-unit", "s", "--aux", "voltage=volts:V",
             "--component", "damper", "--effects", "coulomb_friction", "--max-degree", "3", "--no-polynomial-schedule",
             "--report", tmp_path / "r.json", "--model-out", model_file)
    result = qcar.identify(t, v, force, aux={"voltage": s}, aux_units={"voltage": "V"}, component="damper",
                           x_unit="m/s", y_unit="N", t_unit="s", x_name="velocity", y_name="force",
                           effects=["coulomb_friction"], max_degree=3, schedule_polynomial=False)
    document = json.loads(result.model.to_json())
    assert document["version"] == 7
    lag = document["schedule"]["lag"]
    assert lag == read_json(model_file)["schedule"]["lag"]
    assert lag["time_constant"] == result.report["schedule_lag"]["time_constant"]["value"]
    assert lag["time_constant"] == pytest.approx(tau, rel=0.05)
