"""qcar.identify_system against `qcar identify-system` on the same record files,
for both structures: an oscillator record (a Duffing oscillator integrated
here) and a quarter-car rig record from the in-repo generator
(experiments/rig/make_rig_record, the rig tests' generator) with a damper
friction. The reports must be equal field for field (numbers bit for bit:
the CLI writes the shortest text that reads back exactly), apart from the
wall and processor times."""
import json
import math
import os
import subprocess

import numpy as np
import pytest

import qcar
from conftest import read_json, run_qcar

MAKE_RIG_RECORD = os.environ.get("MAKE_RIG_RECORD",
                                 os.path.join(os.environ.get("QCAR_BUILD_DIR", "build"), "experiments", "rig",
                                              "make_rig_record"))
TIMES = ("seconds", "cpu_seconds")


def without_times(report):
    return {k: v for k, v in report.items() if k not in TIMES}


@pytest.fixture(scope="module")
def oscillator_record(tmp_path_factory):
    """m y'' + c y' + k y + k3 y^3 = u, RK4 at 8 steps per sample, 2e-6 m noise."""
    m, c, k, k3 = 2.0, 12.0, 5e4, 1e9
    fs, n, sub = 750.0, 3000, 8
    rng = np.random.default_rng(3)
    t = np.arange(n) / fs
    freqs = np.linspace(3, 120, 40)
    phases = rng.uniform(0, 2 * math.pi, freqs.size)
    def u(time):
        return 30 * math.sqrt(2 / freqs.size) * float(np.sum(np.sin(2 * math.pi * freqs * time + phases)))
    def f(time, y, v):
        return v, (u(time) - c * v - k * y - k3 * y ** 3) / m
    y, v, h = 0.0, 0.0, 1 / (fs * sub)
    out = np.empty(n)
    for i in range(n):
        out[i] = y
        for j in range(sub):
            s = t[i] + j * h
            k1 = f(s, y, v)
            k2 = f(s + h / 2, y + h / 2 * k1[0], v + h / 2 * k1[1])
            k3_ = f(s + h / 2, y + h / 2 * k2[0], v + h / 2 * k2[1])
            k4 = f(s + h, y + h * k3_[0], v + h * k3_[1])
            y += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3_[0] + k4[0])
            v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3_[1] + k4[1])
    out += rng.normal(0, 2e-6, n)
    path = tmp_path_factory.mktemp("oscillator") / "oscillator.csv"
    with open(path, "w") as file:
        file.write("time [s],force [N],displacement [mm]\n")
        for ti, yi in zip(t, out):
            file.write(f"{ti!r},{u(ti)!r},{yi * 1e3!r}\n")
    return path


@pytest.fixture(scope="module")
def rig_record(tmp_path_factory):
    directory = tmp_path_factory.mktemp("rig")
    record, vehicle = directory / "rig.csv", directory / "vehicle.json"
    subprocess.run([MAKE_RIG_RECORD, record, vehicle, "--effect", "damper_friction", "--duration", "8", "--rate",
                    "250", "--seed", "5"], check=True, capture_output=True, timeout=120)
    return record, vehicle


OSCILLATOR_OPTIONS = {"input": "force", "output": "displacement", "t": "time", "rows": "0:2400",
                      "test_rows": ["held=2400:3000"], "max_degree": 3}


def test_oscillator_report_and_model_equal_the_cli(tmp_path, oscillator_record):
    report, model = tmp_path / "r.json", tmp_path / "m.json"
    cli = run_qcar("identify-system", oscillator_record, "--structure", "oscillator", "--input", "force", "--output",
                   "displacement", "--t", "time", "--rows", "0:2400", "--test-rows", "held=2400:3000",
                   "--max-degree", "3", "--effects", "coulomb_friction", "--report", report, "--model-out", model)
    result = qcar.identify_system(oscillator_record, effects=["coulomb_friction"], **OSCILLATOR_OPTIONS)
    assert without_times(result.report) == without_times(read_json(report))
    assert result.model == read_json(model)
    assert result.report["schema"] == "qcar.system_report" and result.report["structure"] == "oscillator"
    # The summary the command prints, apart from its timing line and the files it wrote.
    def lines(text):
        return [line for line in text.splitlines() if "processor time" not in line and not line.startswith("wrote ")]
    assert lines(result.summary) == lines(cli.stdout)


def test_quarter_car_report_and_models_equal_the_cli(tmp_path, rig_record):
    record, vehicle = rig_record
    report = tmp_path / "r.json"
    run_qcar("identify-system", record, "--structure", "quarter-car", "--vehicle", vehicle, "--t", "t", "--road",
             "road", "--measure", "a_s=a_s", "--measure", "susp_travel=susp_travel", "--effects",
             "coulomb_friction,lag", "--max-changes", "1", "--report", report, "--model-out", tmp_path / "cli",
             "--quiet")
    result = qcar.identify_system(record, structure="quarter-car", vehicle=vehicle, t="t", road="road",
                                  measure={"a_s": "a_s", "susp_travel": "susp_travel"},
                                  effects=["coulomb_friction", "lag"], max_changes=1, model_out=tmp_path / "module")
    assert without_times(result.report) == without_times(read_json(report))
    assert result.model is None
    assert [(e["component"], e["type"]) for e in result.report["effects_added"]] == [("damper", "coulomb_friction")]
    for name in ("vehicle.json", "spring.json", "damper.json", "tire.json"):
        assert (tmp_path / "module" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    # The CLI's measures as a list are the same settings.
    assert "damper coulomb_friction" in result.summary


def test_errors_carry_the_cli_message(tmp_path, oscillator_record, rig_record):
    with pytest.raises(qcar.InputError, match="give exactly one of --t and --fs") as error:
        qcar.identify_system(oscillator_record, input="force", output="displacement")
    assert error.value.field == "--t/--fs"
    cli = run_qcar("identify-system", oscillator_record, "--input", "force", "--output", "displacement", check=False)
    assert cli.returncode == 1 and "give exactly one of --t and --fs" in cli.stderr
    record, vehicle = rig_record
    with pytest.raises(qcar.InputError, match="'a_q'") as error:
        qcar.identify_system(record, structure="quarter-car", vehicle=vehicle, t="t", road="road", measure=["a_q=a_s"])
    cli = run_qcar("identify-system", record, "--structure", "quarter-car", "--vehicle", vehicle, "--t", "t",
                   "--road", "road", "--measure", "a_q=a_s", check=False)
    assert cli.returncode == 2 and str(error.value) in cli.stderr
    with pytest.raises(qcar.InputError, match="unknown setting"):
        qcar.identify_system(record, no_such_option=1)
    with pytest.raises(qcar.InputError, match="no_such.csv"):
        qcar.identify_system(tmp_path / "no_such.csv", **OSCILLATOR_OPTIONS)


# --- records in memory ------------------------------------------------------------------------------------------------
# The same numbers as a dict of arrays (read here with Python's float(), which
# rounds as the C++ reader does) must give the file's report, apart from what
# names the input: its file name, its hash (null for arrays) and its format.

def read_columns(path):
    """{header: float64 array} of a CSV without comment lines."""
    with open(path) as file:
        headers = file.readline().rstrip("\n").split(",")
        rows = [[float(cell) for cell in line.split(",")] for line in file if line.strip()]
    return {h: np.array(column) for h, column in zip(headers, zip(*rows))}


def without_source(report):
    report = without_times(report)
    report["input"] = {k: v for k, v in report["input"].items() if k not in ("file", "sha256", "csv")}
    return report


def test_oscillator_arrays_give_the_file_report(oscillator_record):
    columns = read_columns(oscillator_record)
    # Units in the specs (COL:UNIT), the same on both sides: the arrays' keys carry none.
    plain = {"time": columns["time [s]"], "force": columns["force [N]"], "displacement": columns["displacement [mm]"]}
    options = dict(OSCILLATOR_OPTIONS, input="force:N", output="displacement:mm", t="time:s",
                   effects=["coulomb_friction"])
    from_file = qcar.identify_system(oscillator_record, **options)
    from_arrays = qcar.identify_system(plain, **options)
    assert without_source(from_arrays.report) == without_source(from_file.report)
    assert from_arrays.report["input"]["input_unit_source"] == "option"
    assert from_arrays.report["input"]["file"] == "data" and from_arrays.report["input"]["sha256"] is None
    assert from_arrays.report["input"]["csv"] == {"format": "arrays"}
    assert from_file.report["input"]["sha256"] is not None
    def without_file(model):
        provenance = {k: v for k, v in model["provenance"].items() if k not in ("file", "sha256")}
        provenance["options"] = {k: v for k, v in provenance["options"].items() if k != "csv"}
        return dict(model, provenance=provenance)
    assert without_file(from_arrays.model) == without_file(from_file.model)
    assert from_arrays.model["provenance"]["file"] == "data"


def test_quarter_car_arrays_and_validate_arrays_give_the_file_report(tmp_path, rig_record):
    record, vehicle = rig_record
    validate = tmp_path / "validate.csv"
    subprocess.run([MAKE_RIG_RECORD, validate, tmp_path / "v.json", "--effect", "damper_friction", "--duration", "4",
                    "--rate", "250", "--seed", "6"], check=True, capture_output=True, timeout=120)
    options = dict(structure="quarter-car", vehicle=vehicle, t="t", road="road",
                   measure={"a_s": "a_s", "susp_travel": "susp_travel"}, effects=["coulomb_friction"], max_changes=1)
    from_file = qcar.identify_system(record, validate=[validate], **options)
    # Units from the keys, as from the file's header cells ("a_s [m/s^2]").
    from_arrays = qcar.identify_system(read_columns(record), validate=read_columns(validate), **options)
    def unnamed(report):
        return [{k: v for k, v in test.items() if k != "name"} for test in report["tests"]]
    assert without_source(dict(from_arrays.report, tests=None)) == without_source(dict(from_file.report, tests=None))
    assert unnamed(from_arrays.report) == unnamed(from_file.report) and len(unnamed(from_file.report)) == 2
    assert [t["name"] for t in from_arrays.report["tests"]][1:] == ["validate[0]"]
    assert [(e["component"], e["type"]) for e in from_arrays.report["effects_added"]] == [("damper", "coulomb_friction")]


def test_dataframe_is_read_by_its_columns(oscillator_record):
    pandas = pytest.importorskip("pandas")
    columns = read_columns(oscillator_record)
    options = dict(OSCILLATOR_OPTIONS, effects=[])
    from_dict = qcar.identify_system(columns, **options)
    from_frame = qcar.identify_system(pandas.DataFrame(columns), **options)
    assert without_times(from_frame.report) == without_times(from_dict.report)


def test_array_errors_name_the_column_and_row(oscillator_record, rig_record):
    columns = read_columns(oscillator_record)
    plain = {"time": columns["time [s]"], "force": columns["force [N]"], "displacement": columns["displacement [mm]"]}
    options = dict(OSCILLATOR_OPTIONS, input="force:N", output="displacement:mm", t="time:s", effects=[])

    bad = dict(plain, force=plain["force"].copy())
    bad["force"][17] = np.nan
    with pytest.raises(qcar.InputError, match=r"^data: 'force': row 17 \(0-based\) is NaN") as error:
        qcar.identify_system(bad, **options)
    assert error.value.field == "force"

    short = dict(plain, displacement=plain["displacement"][:-1])
    with pytest.raises(qcar.InputError, match="'displacement': has 2999 rows but 'time' has 3000"):
        qcar.identify_system(short, **options)

    with pytest.raises(qcar.InputError, match=r"'forse': no column of that name \(available: 'time', 'force', "
                                              r"'displacement'\)"):
        qcar.identify_system(plain, **dict(options, input="forse:N"))

    with pytest.raises(qcar.InputError, match="'force': no unit: .*give --input force:UNIT.*--assume-si") as error:
        qcar.identify_system(plain, **dict(options, input="force"))
    # With assume_si the unitless column is N, as a file's would be.
    assert qcar.identify_system(plain, assume_si=True, **dict(options, input="force")).report["input"][
        "input_unit_source"] == "assumed SI"

    jitter = dict(plain, time=plain["time"].copy())
    jitter["time"][100] += 0.5 / 750
    with pytest.raises(qcar.InputError, match=r"'time': row 100 \(0-based\): time steps are not uniform"):
        qcar.identify_system(jitter, **options)

    with pytest.raises(qcar.InputError, match="'force': expected a 1-D array"):
        qcar.identify_system(dict(plain, force=np.ones((3000, 2))), **options)
    with pytest.raises(qcar.InputError, match="data: expected a record file path, a dict"):
        qcar.identify_system([plain["force"]], **options)

    # A validate record in memory is named validate[i].
    record, vehicle = rig_record
    rig = read_columns(record)
    broken = dict(rig, **{"a_s [m/s^2]": rig["a_s [m/s^2]"].copy()})
    broken["a_s [m/s^2]"][5] = np.inf
    with pytest.raises(qcar.InputError, match=r"^validate\[1\]: 'a_s \[m/s\^2\]': row 5 \(0-based\) is infinite"):
        qcar.identify_system(record, structure="quarter-car", vehicle=vehicle, t="t", road="road",
                             measure={"a_s": "a_s"}, validate=[record, broken])
