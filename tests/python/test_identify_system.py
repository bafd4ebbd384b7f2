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
