"""Every CSV file qcar writes starts with its header line and reads as it is.

Each output CSV is made by the real command from files in the repository
(sim --out, compare --out, identify --residual-out, identify-system
--residual-out, predict --out, sweep --out and its shards and merge, the
CSV files of qcar paper) and read twice: with
numpy.genfromtxt(delimiter=",", names=True) (the delimiter is the only
option: numpy's default is whitespace) and with Python's csv module. Both
must see the same header, the same number of rows, every row as wide as the
header, and numbers where the header says a numeric column is.

Environment: QCAR (the binary) and QCAR_SOURCE_DIR, set by ctest.
"""
import csv
import json
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy

QCAR = os.environ["QCAR"]
SOURCE = os.environ["QCAR_SOURCE_DIR"]
EXAMPLES = os.path.join(SOURCE, "experiments", "examples")


def run(*args, cwd=None):
    result = subprocess.run([QCAR, *args], cwd=cwd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                            timeout=600)
    if result.returncode != 0:
        raise AssertionError("qcar %s: exit %d\n%s%s" % (" ".join(args), result.returncode, result.stdout,
                                                         result.stderr))
    return result


class OutputCsvTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="qcar-output-csv-")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def path(self, name):
        return os.path.join(self.dir, name)

    def check_csv(self, path, numeric=None):
        """Reads `path` both ways; returns the csv module's rows."""
        with open(path, newline="") as f:
            first = f.readline()
        self.assertFalse(first.startswith("#"), "%s starts with a comment: %r" % (path, first))
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        header, body = rows[0], rows[1:]
        self.assertGreater(len(body), 0, path)
        for number, row in enumerate(body, start=2):
            self.assertEqual(len(row), len(header), "%s line %d: %r" % (path, number, row))
        table = numpy.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
        table = numpy.atleast_1d(table)
        self.assertEqual(len(table.dtype.names), len(header), path)
        self.assertEqual(len(table), len(body), path)
        for column in numeric or []:
            index = header.index(column)
            values = table[table.dtype.names[index]]
            self.assertTrue(numpy.issubdtype(values.dtype, numpy.number), "%s: %s is %s" % (path, column,
                                                                                          values.dtype))
            self.assertTrue(numpy.all(numpy.isfinite(values)), "%s: %s" % (path, column))
            self.assertEqual(list(values), [float(row[index]) for row in body], "%s: %s" % (path, column))
        return header, body

    def test_sim_time_series(self):
        run("sim", "--vehicle", "light", "--road", "bump:height=0.05,length=0.5,speed=10", "--t-end", "1",
            "--out", self.path("sim.csv"))
        header, _ = self.check_csv(self.path("sim.csv"), numeric=["t [s]", "x_s [m]", "tire_force [N]"])
        self.assertEqual(header[0], "t [s]")

    def test_compare_series(self):
        run("compare", "--vehicle", "light", "--road", "sine:amplitude=0.02,frequency=1.5", "--t-end", "1",
            "--out", self.path("cmp.csv"))
        for model in ("nonlinear", "linear-fit", "tangent-linear"):
            self.check_csv(self.path("cmp-%s.csv" % model), numeric=["t [s]", "a_s [m/s^2]"])

    def test_identify_residuals(self):
        run("identify", os.path.join(EXAMPLES, "damper_dyno.csv"), "--x", "velocity", "--y", "force", "--t", "time",
            "--component", "damper", "--effects", "coulomb_friction", "--max-degree", "3", "--quiet",
            "--report", self.path("r.json"), "--residual-out", self.path("res.csv"))
        header, _ = self.check_csv(self.path("res.csv"), numeric=["t [s]", "x [m/s]", "y [N]", "residual_after [N]"])
        self.assertEqual(header[-1], "role [1]")

    def test_system_simulation_and_prediction(self):
        data = os.path.join(SOURCE, "experiments", "benchmarks", "data", "silverbox", "SNLS80mV.csv")
        model = self.path("silverbox.json")
        run("identify-system", data, "--structure", "oscillator", "--input", "V1:V", "--output", "V2:V",
            "--fs", "610.3515625", "--rows", "40650:46750", "--max-degree", "1", "--effects", "none",
            "--model-out", model, "--residual-out", self.path("sim.csv"), "--quiet")
        header, _ = self.check_csv(self.path("sim.csv"), numeric=["t [s]", "measured [V]", "residual [V]"])
        self.assertEqual(header[0], "t [s]")
        run("predict", model, data, "--input", "V1:V", "--output", "V2:V", "--fs", "610.3515625",
            "--rows", "105712:106712", "--out", self.path("predicted.csv"), "--quiet")
        header, body = self.check_csv(self.path("predicted.csv"), numeric=["t [s]", "V2 [V]", "residual [V]"])
        self.assertEqual(len(body), 1000)

    def test_sweep_results_shards_and_merge(self):
        spec = os.path.join(EXAMPLES, "damper_sweep.json")
        run("sweep", spec, "--out", self.path("all.csv"), "--threads", "1")
        header, body = self.check_csv(self.path("all.csv"),
                                      numeric=["run", "damper.rate_scale [1]", "sprung_acceleration_peak [m/s^2]"])
        self.assertEqual(len(body), 12)
        with open(self.path("all.csv.json")) as f:
            sidecar = json.load(f)
        self.assertEqual(sidecar["schema"], "qcar.sweep_results")
        self.assertEqual(sidecar["runs"], 12)
        self.assertEqual([c["name"] for c in sidecar["columns"]][:2], ["run", "damper.rate_scale"])
        for i in range(2):
            run("sweep", spec, "--out", self.path("shard-%d.csv" % i), "--shard", "%d/2" % i, "--threads", "1")
            self.check_csv(self.path("shard-%d.csv" % i), numeric=["run"])
        run("sweep", "merge", self.path("shard-0.csv"), self.path("shard-1.csv"), "--out", self.path("merged.csv"))
        self.check_csv(self.path("merged.csv"), numeric=["run"])
        with open(self.path("merged.csv"), "rb") as merged, open(self.path("all.csv"), "rb") as whole:
            self.assertEqual(merged.read(), whole.read())

    def test_sweep_failed_runs_keep_the_row_width(self):
        # A step of 0.2 s (under one step per wheel-hop period) diverges: the error message,
        # which holds commas as written, becomes a cell with none.
        spec = self.path("failing.json")
        with open(spec, "w") as f:
            json.dump({"schema": "qcar.sweep", "version": 1, "vehicle": "light",
                       "road": "sine:amplitude=0.01,frequency=1", "t_end": 2, "dt": 0.001,
                       "axes": [{"parameter": "dt", "values": [0.001, 0.2]}]}, f)
        run("sweep", spec, "--out", self.path("failing.csv"), "--threads", "1")
        header, body = self.check_csv(self.path("failing.csv"), numeric=["run"])
        statuses = [row[header.index("status")] for row in body]
        self.assertEqual(statuses, ["ok", "diverged"])
        self.assertIn("diverged at t", body[1][header.index("error")])

    def test_paper_csvs(self):
        run("paper", "--out", self.path("paper"), "--no-figures")
        names = sorted(n for n in os.listdir(self.path("paper")) if n.endswith(".csv"))
        self.assertTrue(any(n.startswith("reconstruction_") for n in names), names)
        self.assertTrue(any(n.startswith("sim_") for n in names), names)
        for name in names:
            header, _ = self.check_csv(os.path.join(self.path("paper"), name))
            self.assertIn("[", header[0], "%s: the first column has no unit: %r" % (name, header[0]))


if __name__ == "__main__":
    unittest.main()
