"""qcar.sweep and qcar.merge_sweep_shards against `qcar sweep` and `qcar sweep merge`."""
import json

import numpy as np
import pytest

import qcar
from conftest import run_qcar

SPEC = {"schema": "qcar.sweep", "version": 1, "vehicle": "light", "model": "nonlinear", "extrapolate": "linear",
        "road": "iso8608:class=C,speed=20,seed=3", "t_end": 2, "dt": 0.001, "sampling": {"method": "grid"},
        "axes": [{"parameter": "road.class", "values": ["B", "D"]},
                 {"parameter": "damper.rate_scale", "range": [0.3, 3.0], "count": 4, "spacing": "log"},
                 {"parameter": "spring.rate_scale", "values": [0.6, 1.0, 1.6]}]}


def write_spec(tmp_path, spec):
    """The spec as qcar.SweepSpec writes it, so the CLI reads the very same bytes (and hash)."""
    text = qcar.SweepSpec(spec).text
    path = tmp_path / "spec.json"
    path.write_text(text)
    return path


def test_rows_equal_the_cli_byte_for_byte(tmp_path):
    path = write_spec(tmp_path, SPEC)
    run_qcar("sweep", path, "--out", tmp_path / "cli.csv", "--threads", "2")
    cli = (tmp_path / "cli.csv").read_text()
    for spec in (qcar.SweepSpec(SPEC), qcar.SweepSpec.load(path), str(path), SPEC):
        result = qcar.sweep(spec, threads=1, progress=False)
        assert result.text == cli
    assert len(result["run"]) == 24 and result.counts == {"ok": 24, "failed": 0, "diverged": 0}


def test_columns_are_the_rows_numbers(tmp_path):
    result = qcar.sweep(SPEC, progress=False)
    lines = [line for line in result.text.splitlines() if not line.startswith("#")]
    header = lines[0].split(",")
    assert [h.split(" [")[0] for h in header] == list(result)
    for k, line in enumerate(lines[1:]):
        cells = line.split(",")
        assert int(cells[0]) == result["run"][k] == k
        assert cells[1] == result["road.class"][k]
        for name, cell in zip(header[2:-2], cells[2:-2]):
            value = result[name.split(" [")[0]][k]
            assert (cell == "" and np.isnan(value)) or float(cell) == value
    assert result.units["sprung_acceleration_wk_rms"] == "m/s^2"
    assert result.units["damper.rate_scale"] == "1"


def test_listed_members_one_per_row(tmp_path):
    damper = np.array([0.5, 1.0, 2.0, 1.0])
    spring = np.array([1.0, 1.0, 1.0, 1.5])
    car = qcar.Vehicle("light").replace(sprung_mass=320)
    result = qcar.sweep(car, parameters={"damper.rate_scale": damper, "spring.rate_scale": spring},
                        road="sine:amplitude=0.02,frequency=2", t_end=1, dt=0.001,
                        metrics=["sprung_acceleration_rms", "suspension_travel_peak_to_peak"], progress=False)
    np.testing.assert_array_equal(result["damper.rate_scale"], damper)
    np.testing.assert_array_equal(result["spring.rate_scale"], spring)
    assert list(result) == ["run", "damper.rate_scale", "spring.rate_scale", "sprung_acceleration_rms",
                            "suspension_travel_peak_to_peak", "status", "error"]
    # Row 1 is the unchanged car: the same number as qcar.simulate's (bitwise, as qcar sim's).
    single = qcar.simulate(car, "sine:amplitude=0.02,frequency=2", 1, dt=0.001)
    assert result["sprung_acceleration_rms"][1] == single.metrics["metrics"]["sprung_acceleration_rms"]
    assert result["sprung_acceleration_rms"][0] != result["sprung_acceleration_rms"][2]
    # The list spec, written to a file, gives the CLI the same rows.
    spec = json.loads(qcar.SweepSpec({"schema": "qcar.sweep", "version": 1, "vehicle": car, "road": "sine:amplitude=0.02,frequency=2",
                                      "t_end": 1, "dt": 0.001, "sampling": {"method": "list"},
                                      "metrics": ["sprung_acceleration_rms", "suspension_travel_peak_to_peak"],
                                      "axes": [{"parameter": "damper.rate_scale", "values": damper},
                                               {"parameter": "spring.rate_scale", "values": spring}]}).text)
    path = write_spec(tmp_path, spec)
    run_qcar("sweep", path, "--out", tmp_path / "cli.csv")
    cli_rows = (tmp_path / "cli.csv").read_text().splitlines()[3:]
    assert result.text.splitlines()[3:] == cli_rows


def test_shards_merge_to_the_single_run(tmp_path):
    whole = qcar.sweep(SPEC, progress=False)
    shards = [qcar.sweep(SPEC, shard=(i, 3), progress=False) for i in (2, 0, 1)]
    assert sum(len(s["run"]) for s in shards) == 24
    assert all(set(s["run"] % 3) == {s.shard[0]} for s in shards)
    assert qcar.merge_sweep_shards(shards) == whole.text
    # The CLI merges the module's shard files the same way, and the module the CLI's.
    paths = []
    for s in shards:
        paths.append(tmp_path / f"shard-{s.shard[0]}.csv")
        s.save(paths[-1])
    run_qcar("sweep", "merge", *paths, "--out", tmp_path / "all.csv")
    assert (tmp_path / "all.csv").read_text() == whole.text
    assert qcar.merge_sweep_shards(paths) == whole.text
    with pytest.raises(qcar.InputError) as e:
        qcar.merge_sweep_shards(shards[:2], out="all.csv")
    assert "missing" in str(e.value) and "shards not given: 1/3" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.merge_sweep_shards([shards[0], shards[0], shards[1], shards[2]])
    assert "given twice" in str(e.value)


def test_progress_reports_every_run():
    seen = []
    qcar.sweep(SPEC, progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (24, 24)
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))


def test_a_progress_callback_that_raises_stops_the_sweep():
    def fail(done, total):
        raise RuntimeError("stop here")
    with pytest.raises(RuntimeError, match="stop here"):
        qcar.sweep(SPEC, progress=fail)


def test_failed_runs_are_recorded_with_their_error():
    # A 0.4 m bump drives the spring out of its fitted domain; with
    # extrapolate "error" that run fails, and the sweep goes on.
    spec = dict(SPEC, extrapolate="error", road="bump:height=0.01,length=1,speed=5",
                axes=[{"parameter": "road.height", "values": [0.01, 0.4, 0.02]}])
    result = qcar.sweep(spec, progress=False)
    assert list(result["status"]) == ["ok", "failed", "ok"]
    assert result["error"][0] == "" and "domain" in result["error"][1]
    assert np.isnan(result["sprung_acceleration_rms"][1]) and not np.isnan(result["sprung_acceleration_rms"][2])


def test_spec_errors_name_the_field(tmp_path):
    with pytest.raises(qcar.InputError) as e:
        qcar.sweep(dict(SPEC, axes=[{"parameter": "spring.stiffness", "values": [1]}]))
    assert e.value.field == "axes[0].parameter"
    with pytest.raises(qcar.InputError) as e:
        qcar.sweep("light", parameters={"damper.rate_scale": [1, 2], "spring.rate_scale": [1]},
                   road="sine:amplitude=0.02,frequency=2", t_end=1)
    assert e.value.field == "axes[1].values" and "as many values" in str(e.value)
    with pytest.raises(qcar.InputError) as e:
        qcar.sweep(tmp_path / "absent.json")
    assert e.value.file.endswith("absent.json")
    with pytest.raises(qcar.InputError) as e:
        qcar.sweep(SPEC, shard=(3, 3))
    assert e.value.field == "shard"
