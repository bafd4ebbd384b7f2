#!/usr/bin/env python3
"""Writes the seed inputs of the fuzz corpora from the repository's own files.

    python3 tests/fuzz/make_seeds.py [QCAR_BINARY]

Each seed goes to tests/fuzz/corpus/TARGET/seed-NAME. With the qcar binary,
model files written by `qcar fit` and `qcar identify` (version 2, effects;
version 6, a joint law) are seeds too. `tools/fuzz.sh merge TARGET` then minimizes the corpus
(libFuzzer -merge=1), which keeps only the inputs that add coverage.

Sources: experiments/examples (the spring rig record), the measured records
of experiments/identify/data (first lines), the sweep examples and their
results (experiments/sweeps), the presets and the paper's laws
(model/presets), the NIST StRD files (tests/data/nist), and the dialects,
specs and vehicles the unit tests use (written out below).
"""
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORPUS = os.path.join(ROOT, "tests", "fuzz", "corpus")


def read(path, max_lines=None):
    with open(os.path.join(ROOT, path), "rb") as f:
        data = f.read()
    if max_lines is not None:
        data = b"".join(data.splitlines(keepends=True)[:max_lines])
    return data


def seed(target, name, data):
    os.makedirs(os.path.join(CORPUS, target), exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(CORPUS, target, "seed-" + name), "wb") as f:
        f.write(data)


def tables():
    seed("table", "spring_rig.csv", read("experiments/examples/spring_rig.csv", 80))
    seed("table", "mr_damper.csv", read("experiments/identify/data/mr_damper_labcontrol/data_simulation_4.1_MRdamper.csv", 40))
    seed("table", "emps.csv", read("experiments/identify/data/emps/DATA_EMPS_first500.csv", 40))
    seed("table", "bump_speed_results.csv", read("experiments/sweeps/bump_speed.csv", 12))
    seed("table", "pareto_results.csv", read("experiments/sweeps/pareto.csv", 12))
    seed("table", "nist_norris.dat", read("tests/data/nist/Norris.dat", 70))
    # Dialects from tests/model/test_table.cc.
    dialects = {
        "units.csv": "x [mm],force (kN),note\n1,2,a\n3,4,b\n",
        "semicolon.csv": "x;y\n1.5;2\n",
        "suffix_units.csv": "t_s,velocity_mm_s,force_N,a_m_s2\n0,1,2,3\n0.01,3,4,5\n",
        "in_units.csv": "deflection in mm,force in kN\n1,2\n3,4\n",
        "tab.tsv": "x\tforce, measured [N]\n1\t2\n",
        "bom_crlf.csv": "\ufeffx [mm],y\r\n1,2\r\n3,4\r\n",
        "blanks.csv": "  x [ mm ] ,  y \n 1 , 2\t\n",
        "no_header.csv": "0.5,10\n1.0,20\n",
        "comments.csv": "# note\nx [mm],force\n1,2\n\n# more\n3,4\n",
        "quoted.csv": "\"deflection (mm)\",\"force [N]\"\r\n\"1.5\",\"-2\"\r\n\"3\",\"4e1\"\r\n",
        "quotes_inside.csv": "name,value\n\"Smith, J.\",3\n\"a,b,c\",4\n\"say \"\"hi\"\"\",5\n",
        "quoted_newline.csv": "x,y\n\"1\n\",2\n3,4\n",
        "inch.csv": "size,v\n12\" wheel,1\n",
        "trailing.csv": "\"V1\",\"V2\",\n0.0057756,0.009397,\n0.0066102,0.012971,\n",
        "decimal_comma.csv": "Zeit [s];Weg [mm];Kraft [N]\n0,0;1,5;-0,25\n0,1;2,75;1e-1\n",
        "quoted_decimal_comma.csv": "\"1,5\",\"-0,25\"\n\"2\",\"1e-1\"\n",
        "pipe.csv": "a|b,c\n1|2\n",
        "ragged.csv": "x,y,z\n1,2,3\n4,5\n",
        "bad_number.csv": "x [mm],F\nnot a number,1\n2,nan\n3,1e400\n",
    }
    for name, text in dialects.items():
        seed("table", name, text)


def models(qcar):
    for name in ["paper_spring_nonlinear.json", "paper_spring_linear.json", "paper_damper_nonlinear.json",
                 "paper_damper_linear.json", "paper_tire_nonlinear.json", "paper_tire_linear.json"]:
        seed("component_model", name, read("model/presets/" + name))
    if not qcar:
        return
    with tempfile.TemporaryDirectory() as tmp:
        rig = os.path.join(ROOT, "experiments/examples/spring_rig.csv")
        runs = {
            "fit_robust.json": [qcar, "fit", rig, "--x", "deflection", "--y", "force", "--component", "spring",
                                "--robust", "bisquare", "--json", os.path.join(tmp, "fit_robust.json")],
            "fit_spring.json": [qcar, "fit", rig, "--x", "deflection", "--y", "force", "--component", "spring",
                                "--json", os.path.join(tmp, "fit_spring.json")],
            "fit_degree2_origin.json": [qcar, "fit", rig, "--x", "deflection", "--y", "force", "--degree", "2",
                                        "--through-origin", "--json", os.path.join(tmp, "fit_degree2_origin.json")],
            "identify_spring.json": [qcar, "identify", rig, "--x", "deflection", "--y", "force", "--t", "time",
                                     "--component", "spring", "--report", os.path.join(tmp, "report.json"),
                                     "--model-out", os.path.join(tmp, "identify_spring.json")],
        }
        # A joint-law damper (version 6): a record generated here, F = 1500 v
        # + 20000 d + 60000 d v + N(0, 5 N) on a two-tone stroke, identified
        # with --joint displacement.
        import math
        import random
        noise = random.Random(1)
        dyno = os.path.join(tmp, "joint_dyno.csv")
        with open(dyno, "w") as f:
            f.write("t [s],v [m/s],F [N],d [m]\n")
            for i in range(3000):
                t, w1, w2 = 0.002 * i, 2 * math.pi * 0.7, 2 * math.pi * 1.9
                d = 0.02 * math.sin(w1 * t) + 0.015 * math.sin(w2 * t + 1)
                v = 0.02 * w1 * math.cos(w1 * t) + 0.015 * w2 * math.cos(w2 * t + 1)
                f.write(f"{t:.6f},{v:.9g},{1500 * v + 20000 * d + 60000 * d * v + noise.gauss(0, 5):.9g},{d:.9g}\n")
        runs["identify_joint_damper.json"] = [
            qcar, "identify", dyno, "--x", "v", "--y", "F", "--t", "t", "--aux", "displacement=d",
            "--component", "damper", "--effects", "position_dependence", "--joint", "displacement",
            "--report", os.path.join(tmp, "report_joint.json"), "--model-out", os.path.join(tmp, "identify_joint_damper.json")]
        for name, command in runs.items():
            subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            with open(os.path.join(tmp, name), "rb") as f:
                seed("component_model", name, f.read())


def vehicles():
    seed("vehicle", "light.json", read("model/presets/light.json"))
    seed("vehicle", "heavy.json", read("model/presets/heavy.json"))
    inline = {
        "schema": "qcar.vehicle", "version": 1, "name": "inline", "sprung_mass": 300.0, "unsprung_mass": 40.0,
        "gravity": 9.81, "spring": {"law": {"coefficients_si": [0.0, 18000.0]}},
        "damper": {"law": {"coefficients_si": [0.0, 1200.0], "sense": "extension"}},
        "tire": {"law": {"coefficients_si": [0.0, 1e4, 2e5], "domain_si": [0.0, 0.5]}},
    }
    seed("vehicle", "inline.json", json.dumps(inline, indent=1))
    factors = json.loads(read("model/presets/light.json"))
    factors["spring"]["scaling"] = {"method": "factors", "force_scale": 2.0, "input_scale": 0.001}
    factors["damper"]["scaling"] = {"method": "none"}
    factors["tire"]["law"] = "builtin:paper_tire_nonlinear.json"
    factors["tire"]["scaling"] = {"method": "similarity", "operating_point": 2.0, "rate": 180000.0,
                                  "load": 3300.0}
    del factors["sources"]
    seed("vehicle", "factors.json", json.dumps(factors, indent=1))


def sweeps():
    seed("sweep_spec", "pareto.json", read("experiments/sweeps/pareto.json"))
    seed("sweep_spec", "bump_speed.json", read("experiments/sweeps/bump_speed.json"))
    head = '{"schema": "qcar.sweep", "version": 1, '
    specs = {
        "small.json": head + '"vehicle": "light", "road": "sine:amplitude=0.02,frequency=1.5", "t_end": 1.0, '
                      '"dt": 0.001, "axes": [{"parameter": "damper.rate_scale", "range": [0.5, 2], "count": 3}, '
                      '{"parameter": "sprung_mass", "values": [250, 300]}, '
                      '{"parameter": "road.frequency", "values": [1, 3, 9]}], '
                      '"metrics": ["sprung_acceleration_wk_rms", "dynamic_tire_load_rms_ratio"]}',
        "lhs.json": head + '"vehicle": "heavy", "model": "tangent-linear", "road": "step:height=0.05,rise=0.1", '
                    '"t_end": 0.5, "sampling": {"method": "lhs", "samples": 20, "seed": 11}, '
                    '"axes": [{"parameter": "sprung_mass", "range": [2000, 4000]}, '
                    '{"parameter": "tire.rate", "range": [1e6, 2e6], "spacing": "log"}, '
                    '{"parameter": "spring.coefficient[1]", "values": [5e5, 7e5]}]}',
        "random_file_vehicle.json": head + '"vehicle": "light.json", "model": "linear-fit", "extrapolate": "error", '
                                    '"road": "iso8608:class=C,speed=20,seed=3,length=100", "t_end": 0.5, "dt": 0.001, '
                                    '"divergence_limit": 5, "sampling": {"method": "random", "samples": 7, "seed": 2}, '
                                    '"axes": [{"parameter": "road.class", "values": ["A", "D", "H"]}, '
                                    '{"parameter": "damper.force_scale", "range": [0.5, 2]}, '
                                    '{"parameter": "spring.input_scale", "range": [0.9, 1.1]}, '
                                    '{"parameter": "t_end", "values": [0.2, 0.4]}]}',
        "bump_dt.json": head + '"vehicle": "light", "road": "bump:height=0.05,length=0.5,shape=double-cosine", '
                        '"t_end": 1, "axes": [{"parameter": "dt", "values": [0.001, 0.0005]}, '
                        '{"parameter": "gravity", "range": [9, 10], "count": 2}, '
                        '{"parameter": "unsprung_mass", "range": [30, 60], "count": 2, "spacing": "log"}]}',
        "file_road_assume_si.json": head + '"vehicle": "light", "road": "file:road.csv,speed=10", "assume_si": true, '
                                    '"t_end": 0.5, "axes": [{"parameter": "road.speed", "values": [5, 10]}]}',
    }
    for name, text in specs.items():
        seed("sweep_spec", name, text)


def roads():
    specs = {
        "sine": "sine:amplitude=0.02,frequency=1.5",
        "step": "step:height=0.05",
        "step_smooth": "step:height=-0.05,rise=0.1,start=0.25",
        "bump": "bump:height=0.05,length=0.5,speed=10,start=2",
        "bump_double": "bump:height=0.05,length=0.5,shape=double-cosine",
        "iso8608": "iso8608:class=C,speed=20,seed=1",
        "iso8608_length": "iso8608:class=H,speed=5,seed=7,length=50",
    }
    for name, spec in specs.items():
        seed("road", name, spec + "\n")
    seed("road", "file_time", b"file:road.csv\n" + read("experiments/examples/spring_rig.csv", 40))
    seed("road", "file_distance", "file:road.csv,speed=10\nx [m],height [mm]\n0,0\n1,5\n2.5,-3\n4,0\n")
    seed("road", "file_no_header", "file:road.csv\n0,0\n0.5,0.01\n1,0\n")
    seed("road", "file_semicolon", "file:road.csv\n# profile\nt;z [cm]\n0;0\n0.5;1\n1;0\n")


def records():
    # Columns as tests/fuzz/fuzz_record.cc reads them: time, input, output,
    # displacement.
    seed("record", "spring_rig.csv", read("experiments/examples/spring_rig.csv", 60))
    # Rows 500-619 (t = 4.99-6.18 s), where the damper strokes.
    mr = read("experiments/identify/data/mr_damper_labcontrol/data_simulation_4.1_MRdamper.csv", 620).decode()
    rows = ["t [s],x [mm],force [N],displacement [mm]"]
    for line in mr.splitlines()[500:]:
        t, d, _, f = line.split(",")
        rows.append(",".join([t, d, f, d]))
    seed("record", "mr_damper_position.csv", "\n".join(rows) + "\n")
    seed("record", "emps.csv", read("experiments/identify/data/emps/DATA_EMPS_first500.csv", 60))
    # Two segments (a gap, then time restarting) of a known linear spring,
    # F = 20 N/mm x, x = 10 mm sin(2 pi t).
    import math
    rows = ["time [ms],deflection [mm],force [N]"]
    for start, count in [(0.0, 25), (900.0, 25), (0.0, 20)]:
        for k in range(count):
            t = start + 10.0 * k
            x = 10.0 * math.sin(2 * math.pi * t / 1000.0)
            rows.append("%g,%.4f,%.3f" % (t, x, 20.0 * x))
    seed("record", "segments.csv", "\n".join(rows) + "\n")


def main():
    qcar = sys.argv[1] if len(sys.argv) > 1 else None
    tables()
    records()
    models(qcar)
    vehicles()
    sweeps()
    roads()


if __name__ == "__main__":
    main()
