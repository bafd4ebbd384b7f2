"""qcar.Vehicle, qcar.simulate and qcar.compare against `qcar sim` / `qcar compare`."""
import json
import numpy as np
import pytest

import qcar
from conftest import SPRING, read_json, run_qcar

ROAD = "bump:height=0.05,length=1,speed=5"


@pytest.mark.parametrize("preset, road, extra, kwargs", [
    ("light", ROAD, [], {}),
    ("heavy", "sine:amplitude=0.02,frequency=3", ["--model", "tangent-linear", "--dt", "0.002"],
     {"model": "tangent-linear", "dt": 0.002}),
    ("light", "step:height=0.05,rise=0.02", ["--every", "4", "--extrapolate", "linear"],
     {"every": 4, "extrapolate": "linear"}),
])
def test_metrics_and_series_equal_the_cli(tmp_path, preset, road, extra, kwargs):
    metrics, series = tmp_path / "m.json", tmp_path / "ts.csv"
    run_qcar("sim", "--vehicle", preset, "--road", road, "--t-end", "2", "--json", metrics, "--out", series, *extra)
    run = qcar.simulate(preset, road, 2, **kwargs)
    assert run.metrics == read_json(metrics)
    assert run.to_csv() == series.read_text()
    assert list(run) == ["t", "road", "x_s", "v_s", "a_s", "x_u", "v_u", "a_u", "susp_travel", "tire_force"]
    # The arrays are the full-precision values behind the CSV's 10 digits.
    cli = np.loadtxt(series, delimiter=",", skiprows=1)
    for k, name in enumerate(run):
        np.testing.assert_allclose(run[name], cli[:, k], rtol=1e-9, atol=1e-12)
    assert run["t"][-1] == pytest.approx(2.0)


def test_compare_equals_the_cli(tmp_path):
    out = tmp_path / "c.json"
    run_qcar("compare", "--vehicle", "heavy", "--road", ROAD, "--t-end", "2", "--extrapolate", "linear",
             "--json", out, "--out", tmp_path / "ts.csv")
    runs = qcar.compare("heavy", ROAD, 2, extrapolate="linear")
    assert runs.metrics == read_json(out)
    assert list(runs) == ["nonlinear", "linear-fit", "tangent-linear"]
    for kind, run in runs.items():
        assert run.to_csv() == (tmp_path / f"ts-{kind}.csv").read_text()
        assert run.metrics == runs.metrics["models"][kind]


def test_a_fitted_law_in_the_vehicle_equals_qcar_sim_with_the_model_file(tmp_path):
    model = tmp_path / "spring.json"
    run_qcar("fit", SPRING, "--x", "deflection", "--y", "force", "--component", "spring", "--json", model)
    metrics = tmp_path / "m.json"
    run_qcar("sim", "--vehicle", "light", "--spring", model, "--road", ROAD, "--t-end", "2", "--json", metrics)
    cli = read_json(metrics)
    for law in (str(model), qcar.load_model(model)):
        car = qcar.Vehicle("light").replace(spring=law)
        run = qcar.simulate(car, ROAD, 2)
        assert run.metrics["metrics"] == cli["metrics"]
        assert run.metrics["static"] == cli["static"]
        assert run.metrics["effective"] == cli["effective"]
        assert run.metrics["components"]["spring"]["force_scale"] == cli["components"]["spring"]["force_scale"]
    assert car.laws()["spring"]["scaling"] == "similarity"


def test_vehicle_changes_are_checked_like_a_vehicle_file(tmp_path):
    light = qcar.Vehicle("light")
    heavier = light.replace(sprung_mass=400, damper_scaling={"method": "similarity", "rate": 2400})
    assert heavier.sprung_mass == 400 and light.sprung_mass == 300
    assert heavier.laws()["damper"]["force_scale"] != light.laws()["damper"]["force_scale"]
    # The same vehicle written to a file and run by the CLI.
    path = tmp_path / "car.json"
    heavier.save(path)
    metrics = tmp_path / "m.json"
    run_qcar("sim", "--vehicle", path, "--road", ROAD, "--t-end", "1", "--json", metrics)
    assert qcar.simulate(heavier, ROAD, 1).metrics["metrics"] == read_json(metrics)["metrics"]
    assert qcar.Vehicle(path).to_dict() == heavier.to_dict()
    with pytest.raises(qcar.InputError) as e:
        light.replace(sprung_mass=-1)
    assert e.value.field == "sprung_mass"
    with pytest.raises(qcar.InputError) as e:
        light.replace(tyre=qcar.load_model)
    assert e.value.field == "tyre"
    with pytest.raises(qcar.InputError) as e:
        light.replace(spring_scaling={"method": "magic"})
    assert e.value.field == "spring.scaling.method"


def test_simulation_errors(tmp_path):
    with pytest.raises(qcar.InputError) as e:
        qcar.simulate("light", ROAD, 1, dt=0)
    assert e.value.field == "dt" and "positive" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.simulate("light", "sine:amplitude=0.02", 1)
    assert "frequency" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.simulate(tmp_path / "none.json", ROAD, 1)
    assert e.value.file.endswith("none.json")
    with pytest.raises(qcar.InputError) as e:
        qcar.simulate("light", ROAD, 1e9, dt=1e-3)
    assert "max-steps" in str(e.value) or "limit" in str(e.value)


def test_pickled_vehicles_and_models_travel(tmp_path):
    import pickle
    car = qcar.Vehicle("light").replace(unsprung_mass=45)
    assert pickle.loads(pickle.dumps(car)).to_dict() == car.to_dict()
    fit = qcar.fit(np.linspace(0, 1, 30), np.linspace(0, 1, 30) ** 2, degree=2, assume_si=True)
    assert pickle.loads(pickle.dumps(fit.model)).to_json() == fit.to_json()


def scheduled_damper(path):
    """A version-5 damper written here: c(u) = {0, 1500, 0, 4000} + u {0, 250, 0, -500} over [0, 2] V."""
    stats = {"n": 100, "dof": 96, "sse": None, "sst": None, "r2": None, "adj_r2": None, "rmse": None,
             "error_pct": None, "aic": None, "bic": None, "cond": None, "rank": 4, "cv_rmse": None,
             "stderr": [], "ci95": []}
    c, slopes = [0.0, 1500.0, 0.0, 4000.0], [0.0, 250.0, 0.0, -500.0]
    document = {
        "schema": "qcar.component_model", "version": 5, "component": "damper",
        "input": {"name": "velocity", "unit": "m/s", "convention": "extension (rebound) positive"},
        "output": {"name": "force", "unit": "N", "convention": "force resisting the input positive"},
        "degree": 3, "coefficients": c, "coefficients_si": c, "scaling": {"center": 0.0, "scale": 1.0},
        "scaled_coefficients": c, "domain": [-1.0, 1.0], "domain_si": [-1.0, 1.0], "stats": stats,
        "degrees": [], "selection": "by hand", "warnings": [],
        "provenance": {"file": "", "sha256": "", "columns": {}, "options": {}, "version": "test"},
        "units": {}, "effects": [],
        "schedule": {"role": "voltage", "name": "Y", "unit": "V", "convention": "as measured", "domain": [0.0, 2.0]},
        "coefficient_schedule": {"slopes": slopes, "slopes_si": slopes, "scaled_slopes": slopes,
                                 "slope_intervals_si": [[None, None]] * 4}}
    path.write_text(json.dumps(document))
    return path


def test_simulate_takes_a_constant_schedule_like_qcar_sim(tmp_path):
    damper = scheduled_damper(tmp_path / "mr5.json")
    metrics = tmp_path / "m.json"
    run_qcar("sim", "--vehicle", "light", "--damper", damper, "--road", ROAD, "--t-end", "2",
             "--schedule", "voltage=1.5", "--json", metrics)
    car = qcar.Vehicle("light").replace(damper=str(damper))
    run = qcar.simulate(car, ROAD, 2, schedule={"voltage": 1.5})
    assert run.metrics["metrics"] == read_json(metrics)["metrics"]
    assert qcar.simulate(car, ROAD, 2, schedule={"voltage": 0.0}).metrics["metrics"] != run.metrics["metrics"]
    with pytest.raises(qcar.InputError, match="coefficient_schedule"):
        qcar.simulate(car, ROAD, 2)
    with pytest.raises(qcar.InputError, match="unknown role 'pressure'"):
        qcar.simulate(car, ROAD, 2, schedule={"pressure": 1.0})
    with pytest.raises(qcar.InputError, match="schedule.domain"):
        qcar.simulate(car, ROAD, 2, schedule={"voltage": 2.5})


def sim_with_volts_file(tmp_path, damper, t, u):
    """`qcar sim` with the damper scheduled by the voltage (t, u) from a time file; its metrics file."""
    volts = tmp_path / "volts.csv"
    volts.write_text("t [s],u [V]\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t, u)))
    metrics = tmp_path / "m.json"
    run_qcar("sim", "--vehicle", "light", "--damper", damper, "--road", ROAD, "--t-end", "2",
             "--schedule", f"voltage={volts}:u", "--json", metrics)
    return metrics


def test_a_schedule_time_series_and_compare_take_schedules_like_the_cli(tmp_path):
    damper = scheduled_damper(tmp_path / "mr5.json")
    car = qcar.Vehicle("light").replace(damper=str(damper))
    # A voltage ramp 0 -> 2 V over the run, as a time file for the CLI and as arrays here.
    t, u = np.array([0.0, 0.5, 2.0]), np.array([0.0, 2.0, 0.5])
    metrics = sim_with_volts_file(tmp_path, damper, t, u)
    run = qcar.simulate(car, ROAD, 2, schedule={"voltage": (t, u)})
    assert run.metrics["metrics"] == read_json(metrics)["metrics"]
    assert run.metrics["metrics"] != qcar.simulate(car, ROAD, 2, schedule={"voltage": 0.5}).metrics["metrics"]
    compared = tmp_path / "c.json"
    run_qcar("compare", "--vehicle", "light", "--damper", damper, "--road", ROAD, "--t-end", "2",
             "--schedule", "voltage=1.5", "--json", compared)
    runs, cli = qcar.compare(car, ROAD, 2, schedule={"voltage": 1.5}).metrics, read_json(compared)
    assert runs.pop("vehicle_source") == "builtin:light.json (changed in Python)"
    assert cli.pop("vehicle_source") == "builtin:light.json"
    assert runs == cli
    with pytest.raises(qcar.InputError, match="coefficient_schedule"):
        qcar.compare(car, ROAD, 2)
    for bad, why in [((t[:1], u[:1]), "at least 2 rows"), ((t, u[:2]), "as many values as times"),
                     ((np.array([0.0, 0.5, 0.5]), u), "row 2.*increase strictly"),
                     ((t, np.array([0.0, np.nan, 1.0])), "row 1.*not finite"), ("1.5", "a number or a pair")]:
        with pytest.raises(qcar.InputError, match=why):
            qcar.simulate(car, ROAD, 2, schedule={"voltage": bad})


def test_laws_say_where_a_scheduled_polynomial_is_taken(tmp_path):
    car = qcar.Vehicle("light").replace(damper=str(scheduled_damper(tmp_path / "mr5.json")),
                                        damper_scaling={"method": "none"})
    c, slopes = np.array([0.0, 1500.0, 0.0, 4000.0]), np.array([0.0, 250.0, 0.0, -500.0])
    law = car.laws()["damper"]
    assert law["schedule"]["role"] == "voltage" and law["schedule"]["unit"] == "V"
    assert law["schedule"]["domain_si"] == (0.0, 2.0)
    # By default: the middle of the domain, and said so.
    assert law["schedule"]["coefficients_at_si"] == 1.0
    np.testing.assert_allclose(law["coefficients_si"], c + 1.0 * slopes, rtol=1e-12)
    np.testing.assert_allclose(law["schedule"]["coefficient_slopes_si"], slopes, rtol=1e-12)
    at = car.laws(schedule={"voltage": 0.25})["damper"]
    assert at["schedule"]["coefficients_at_si"] == 0.25
    np.testing.assert_allclose(at["coefficients_si"], c + 0.25 * slopes, rtol=1e-12)
    assert car.laws()["spring"]["schedule"] is None
    with pytest.raises(qcar.InputError, match="schedule.domain"):
        car.laws(schedule={"voltage": 3.0})
    with pytest.raises(qcar.InputError, match="no law is scheduled by it"):
        qcar.Vehicle("light").laws(schedule={"voltage": 1.0})


def test_a_lagged_schedule_runs_as_in_qcar_sim(tmp_path):
    # The version-5 damper with its voltage lagged by 30 ms (version 7).
    document = json.loads(scheduled_damper(tmp_path / "mr5.json").read_text())
    document["version"] = 7
    document["schedule"]["lag"] = {"time_constant": 0.03, "unit": "s", "ci95": [None, None],
                                   "model": "tau du/dt = s - u, u(0) = s(0)"}
    damper = tmp_path / "mr7.json"
    damper.write_text(json.dumps(document))
    car, unlagged = (qcar.Vehicle("light").replace(damper=str(p)) for p in (damper, tmp_path / "mr5.json"))
    assert car.laws()["damper"]["schedule"]["lag_time_constant_s"] == 0.03
    assert unlagged.laws()["damper"]["schedule"]["lag_time_constant_s"] is None
    t, u = np.array([0.0, 0.3, 0.301, 2.0]), np.array([0.0, 0.0, 2.0, 2.0])
    metrics = sim_with_volts_file(tmp_path, damper, t, u)
    run = qcar.simulate(car, ROAD, 2, schedule={"voltage": (t, u)})
    assert run.metrics["metrics"] == read_json(metrics)["metrics"]
    assert run.metrics["metrics"] != qcar.simulate(unlagged, ROAD, 2, schedule={"voltage": (t, u)}).metrics["metrics"]
    # At a constant voltage the lag is a no-op, bit for bit.
    assert qcar.simulate(car, ROAD, 2, schedule={"voltage": 1.5}).to_csv() == \
        qcar.simulate(unlagged, ROAD, 2, schedule={"voltage": 1.5}).to_csv()


def as_measured_damper(path):
    """A version-2 damper law whose input names no sense (qcar identify without --component):
    1500 v + 300 v^2 + 3 kg dv/dt (an inertance), then a 2 ms force lag."""
    def effect(kind, name, value, unit, stage, states):
        return {"type": kind, "stage": stage, "state_size": states, "parameters": {name: value},
                "units": {name: unit}, "intervals": {name: [None, None]}, "settings": {}, "settings_units": {}}
    stats = {k: None for k in ("sse", "sst", "r2", "adj_r2", "rmse", "error_pct", "aic", "bic", "cond", "cv_rmse")}
    stats.update({"n": 100, "dof": 96, "rank": 3, "stderr": [], "ci95": []})
    path.write_text(json.dumps({
        "schema": "qcar.component_model", "version": 2, "component": "generic",
        "input": {"name": "V", "unit": "m/s", "convention": "as measured"},
        "output": {"name": "F", "unit": "N", "convention": "as measured"},
        "degree": 2, "coefficients": [0.0, 1500.0, 300.0], "coefficients_si": [0.0, 1500.0, 300.0],
        "scaling": {"center": 0.0, "scale": 1.0}, "scaled_coefficients": [0.0, 1500.0, 300.0],
        "domain": [-1.0, 1.0], "domain_si": [-1.0, 1.0], "stats": stats, "degrees": [], "selection": "by hand",
        "warnings": [], "units": {},
        "provenance": {"file": "", "sha256": "", "columns": {}, "options": {}, "version": "test"},
        "effects": [effect("rate_dependence", "coefficient", 3.0, "kg", "additive", 0),
                    effect("lag", "time_constant", 0.002, "s", "filter", 1)]}))
    return path


def test_a_declared_sense_and_an_inertance_run_as_in_qcar_sim(tmp_path):
    damper = as_measured_damper(tmp_path / "measured.json")
    metrics = tmp_path / "m.json"
    run_qcar("sim", "--vehicle", "light", "--damper", damper, "--sense", "damper=extension", "--road", ROAD,
             "--t-end", "2", "--dt", "2e-4", "--json", metrics)
    car = qcar.Vehicle("light").replace(damper=str(damper), damper_sense="extension")
    run = qcar.simulate(car, ROAD, 2, dt=2e-4)
    cli = read_json(metrics)
    assert run.metrics["metrics"] == cli["metrics"]
    assert cli["components"]["damper"]["rig_sense_from"] == "declared"
    other = qcar.simulate(qcar.Vehicle("light").replace(damper=str(damper), damper_sense="compression"), ROAD, 2,
                          dt=2e-4)
    assert other.metrics["metrics"] != run.metrics["metrics"]
    # Without a declaration, or with a bad one, a clear error.
    with pytest.raises(Exception, match="input.convention"):
        qcar.simulate(qcar.Vehicle("light").replace(damper=str(damper)), ROAD, 2, dt=2e-4)
    with pytest.raises(Exception, match="law_sense"):
        qcar.Vehicle("light").replace(damper=str(damper), damper_sense="sideways")
