"""The command line on units and usage: units are never guessed, --assume-si is
recorded, header unit spellings are read, implausible scales are warned about,
misspelt names get the nearest one, exit codes follow the README's table
(1 usage, 2 bad input), --quiet keeps the one-line result, and --help lists
the units.

The records are generated here with a known truth: a linear damper
F = 2000 N*s/m * v, v = 0.5 sin(2 pi t) m/s, no noise, so the fitted slope is
known in every unit the file could be read in.

Environment: QCAR (the binary) and QCAR_SOURCE_DIR, set by ctest.
"""
import json
import math
import os
import shutil
import subprocess
import tempfile
import unittest

QCAR = os.environ["QCAR"]
SOURCE = os.environ["QCAR_SOURCE_DIR"]
RATE = 2000.0  # N*s/m


def run(*args):
    return subprocess.run([QCAR, *args], stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=300)


class CliUnitsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="qcar-cli-units-")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def record(self, name, header, velocity_scale):
        """A damper record; velocity written as v * velocity_scale."""
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(header + "\n")
            for i in range(200):
                v = 0.5 * math.sin(2 * math.pi * i / 200)
                f.write("%.12g,%.12g\n" % (v * velocity_scale, RATE * v))
        return path

    def model(self, name):
        with open(os.path.join(self.dir, name)) as f:
            return json.load(f)

    def test_no_unit_is_an_error_naming_column_and_flag(self):
        data = self.record("plain.csv", "velocity,force", 1.0)
        result = run("fit", data, "--x", "velocity", "--y", "force", "--component", "damper")
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertTrue(result.stderr.startswith("qcar: error: "), result.stderr)
        self.assertIn("'velocity'", result.stderr)
        self.assertIn("--x-unit", result.stderr)
        self.assertIn("--assume-si", result.stderr)
        self.assertEqual(result.stdout, "")

    def test_assume_si_is_recorded(self):
        data = self.record("plain_si.csv", "velocity,force", 1.0)
        out = os.path.join(self.dir, "si.json")
        result = run("fit", data, "--x", "velocity", "--y", "force", "--component", "damper", "--degree", "1",
                     "--assume-si", "--json", out, "--quiet")
        self.assertEqual(result.returncode, 0, result.stderr)
        m = self.model("si.json")
        self.assertIs(m["provenance"]["options"]["assume_si"], True)
        self.assertEqual(m["provenance"]["columns"]["x_unit_source"], "assumed SI")
        self.assertEqual(m["provenance"]["columns"]["y_unit_source"], "assumed SI")
        self.assertAlmostEqual(m["coefficients_si"][1], RATE, delta=1e-6 * RATE)

    def test_header_spellings(self):
        # The same record in mm/s, its unit spelt four ways: the SI slope is the truth in each.
        for i, header in enumerate(["velocity [mm/s],force [N]", "velocity (mm/s),force (N)",
                                    "velocity_mm_s,force_N", "velocity in mm/s,force in N",
                                    '"velocity (mm/s)","force (N)"']):
            with self.subTest(header=header):
                data = self.record("spelt%d.csv" % i, header, 1000.0)
                out = os.path.join(self.dir, "spelt%d.json" % i)
                result = run("fit", data, "--x", "velocity", "--y", "force", "--component", "damper",
                             "--degree", "1", "--json", out, "--quiet")
                self.assertEqual(result.returncode, 0, result.stderr)
                m = self.model("spelt%d.json" % i)
                self.assertEqual(m["input"]["unit"], "mm/s")
                self.assertEqual(m["provenance"]["columns"]["x_unit_source"], "header")
                self.assertAlmostEqual(m["coefficients_si"][1], RATE, delta=1e-6 * RATE)
                self.assertAlmostEqual(m["domain_si"][1], 0.5, delta=1e-3)
                self.assertNotIn("implausible", result.stderr)

    def test_implausible_scale_is_warned(self):
        # mm/s values under a header that says m/s: a domain of +-500 m/s.
        data = self.record("wrong_scale.csv", "velocity [m/s],force [N]", 1000.0)
        out = os.path.join(self.dir, "wrong.json")
        result = run("fit", data, "--x", "velocity", "--y", "force", "--component", "damper", "--degree", "1",
                     "--json", out, "--quiet")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("implausible damper velocity", result.stderr)
        self.assertIn("'velocity' (read in m/s)", result.stderr)
        self.assertTrue(any("implausible damper velocity" in w for w in self.model("wrong.json")["warnings"]))

    def test_bad_unit_options_are_usage_errors(self):
        data = self.record("units.csv", "velocity,force", 1.0)
        unknown = run("fit", data, "--x", "velocity", "--y", "force", "--component", "damper", "--x-unit", "furlong")
        self.assertEqual(unknown.returncode, 1, unknown.stderr)
        self.assertIn("--x-unit", unknown.stderr)
        self.assertIn("mm/s", unknown.stderr)  # the accepted symbols are listed
        wrong = run("fit", data, "--x", "velocity", "--y", "force", "--component", "damper", "--x-unit", "N",
                    "--y-unit", "N")
        self.assertEqual(wrong.returncode, 1, wrong.stderr)
        self.assertIn("--x-unit", wrong.stderr)
        self.assertIn("velocity", wrong.stderr)

    def test_did_you_mean(self):
        data = self.record("dym.csv", "velocity [m/s],force [N]", 1.0)
        option = run("fit", data, "--x", "velocity", "--y", "force", "--xunit", "m/s")
        self.assertEqual(option.returncode, 1)
        self.assertIn("qcar: error:", option.stderr)
        self.assertIn("did you mean --x-unit?", option.stderr)
        self.assertIn("qcar fit --help", option.stderr)
        command = run("fitt", data)
        self.assertEqual(command.returncode, 1)
        self.assertIn("unknown command 'fitt' (did you mean fit?)", command.stderr)
        choice = run("fit", data, "--x", "velocity", "--y", "force", "--component", "dampr")
        self.assertEqual(choice.returncode, 1)
        self.assertIn("did you mean damper?", choice.stderr)
        preset = run("sim", "--vehicle", "lite", "--road", "sine:amplitude=0.01,frequency=1", "--t-end", "1")
        self.assertEqual(preset.returncode, 1, preset.stderr)  # a misspelt preset is a bad option value
        self.assertIn("did you mean light?", preset.stderr)
        self.assertIn("heavy", preset.stderr)  # the presets are listed
        # A path that is not there is a file that cannot be read: bad input.
        missing = run("sim", "--vehicle", os.path.join(self.dir, "no_such_car.json"), "--road",
                      "sine:amplitude=0.01,frequency=1", "--t-end", "1")
        self.assertEqual(missing.returncode, 2, missing.stderr)

    def test_quiet_keeps_the_result_line(self):
        data = self.record("quiet.csv", "velocity [m/s],force [N]", 1.0)
        result = run("fit", data, "--x", "velocity", "--y", "force", "--component", "damper", "--quiet")
        self.assertEqual(result.returncode, 0, result.stderr)
        lines = result.stdout.splitlines()
        self.assertEqual(len(lines), 1, result.stdout)
        self.assertTrue(lines[0].startswith("chosen: degree "), lines[0])

    def test_system_commands_never_guess_units(self):
        data = os.path.join(self.dir, "system.csv")
        with open(data, "w") as f:
            f.write("u,y\n")
            for i in range(400):
                f.write("%.9g,%.9g\n" % (math.sin(i / 10.0), 0.5 * math.sin(i / 10.0 - 0.3)))
        result = run("identify-system", data, "--structure", "oscillator", "--input", "u", "--output", "y:m",
                     "--fs", "100")
        self.assertEqual(result.returncode, 2, result.stderr)
        self.assertIn("'u'", result.stderr)
        self.assertIn("--input u:UNIT", result.stderr)
        self.assertIn("--assume-si", result.stderr)
        typo = run("identify-system", data, "--structure", "oscilator", "--input", "u:N", "--output", "y:m",
                   "--fs", "100")
        self.assertEqual(typo.returncode, 1, typo.stderr)
        self.assertIn("did you mean oscillator?", typo.stderr)
        model = os.path.join(SOURCE, "experiments", "benchmarks", "bouc_wen_truth.json")
        predict = run("predict", model, data, "--input", "u", "--fs", "750")
        self.assertEqual(predict.returncode, 2, predict.stderr)
        self.assertIn("--input u:N", predict.stderr)  # the model says what the input measures
        hold = run("predict", model, data, "--input", "u:N", "--fs", "750", "--input-hold", "cubik")
        self.assertEqual(hold.returncode, 1, hold.stderr)
        self.assertIn("did you mean cubic?", hold.stderr)

    def test_sweep_file_road_needs_units_or_assume_si(self):
        road = os.path.join(self.dir, "road.csv")
        with open(road, "w") as f:
            f.write("t,road\n")
            for i in range(101):
                f.write("%.6g,%.6g\n" % (i * 0.01, 0.01 * math.sin(i * 0.1)))
        spec = {"schema": "qcar.sweep", "version": 1, "vehicle": "light", "road": "file:" + road, "t_end": 0.5,
                "dt": 0.001, "axes": [{"parameter": "damper.rate_scale", "values": [1.0]}],
                "metrics": ["sprung_acceleration_rms"]}
        path = os.path.join(self.dir, "road_spec.json")
        with open(path, "w") as f:
            json.dump(spec, f)
        out = os.path.join(self.dir, "road_sweep.csv")
        refused = run("sweep", path, "--out", out)
        self.assertEqual(refused.returncode, 2, refused.stderr)
        self.assertIn('"assume_si": true in the spec', refused.stderr)
        spec["assume_si"] = True
        with open(path, "w") as f:
            json.dump(spec, f)
        done = run("sweep", path, "--out", out)
        self.assertEqual(done.returncode, 0, done.stderr)
        with open(out) as f:
            self.assertTrue(f.readline().startswith("run,damper.rate_scale [1],sprung_acceleration_rms [m/s^2]"))

    def test_help_lists_units(self):
        sweep = run("sweep", "--help")
        self.assertEqual(sweep.returncode, 0)
        for field in ("SPEC.json", "axes", "sampling", "rate_scale", "sprung_acceleration_wk_rms", "RESULTS.csv.json"):
            self.assertIn(field, sweep.stdout)
        for command in ("fit", "identify", "sim", "identify-system", "predict"):
            with self.subTest(command=command):
                result = run(command, "--help")
                self.assertEqual(result.returncode, 0)
                self.assertIn("Units (", result.stdout)
                for symbol in ("mm/s", "kN", "N*s/m"):
                    self.assertIn(symbol, result.stdout)
                self.assertIn("--assume-si", result.stdout)

    def test_mat_file_through_the_command_line(self):
        data = os.path.join(SOURCE, "experiments", "identify", "data", "emps", "DATA_EMPS.mat")
        missing = run("fit", data, "--x", "qm", "--y", "vir", "--component", "generic", "--degree", "1")
        self.assertEqual(missing.returncode, 2)
        self.assertIn("'qm'", missing.stderr)
        # A generic column has no expected dimension: the hint asks for any unit, not a placeholder.
        self.assertIn("--x-unit with the unit the values are in", missing.stderr)
        self.assertNotIn("UNIT", missing.stderr)
        result = run("fit", data, "--x", "qm", "--y", "vir", "--x-unit", "m", "--y-unit", "N", "--component",
                     "generic", "--degree", "1")
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertIn("file: MATLAB 5.0 MAT-file", result.stdout)
        self.assertIn("24841 points", result.stdout)


if __name__ == "__main__":
    unittest.main()
