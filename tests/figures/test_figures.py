"""The figure test: every figure kind qcar draws, rendered from small generated
inputs by the real commands, checked through matplotlib (figure_audit.py).

qcar runs its plot scripts with $QCAR_PYTHON; here that is a wrapper around
figure_probe.py, which audits each figure just before it is saved. The fit,
identify, sim, compare and paper figures are drawn by `qcar ...  --plot` (so
the titles and labels the C++ side passes are checked too); the sweep figures
by tools/plot_sweep.py on the output of `qcar sweep`, with the arguments of
experiments/sweeps/run.sh. AuditCatchesDefects shows the audit can fail: it
draws each defect the figures once had and expects it to be reported.

Environment (set by ctest, tests/figures/CMakeLists.txt): QCAR (the binary),
QCAR_SOURCE_DIR. Run one class: python3 -m unittest test_figures.FitFigure
"""
import glob
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import figure_audit  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
SOURCE = os.environ.get("QCAR_SOURCE_DIR", os.path.normpath(os.path.join(HERE, "..", "..")))
QCAR = os.environ.get("QCAR", os.path.join(SOURCE, "build", "qcar"))


class AuditCatchesDefects(unittest.TestCase):
    """Each defect the figures had (issue 13) drawn on purpose: the audit must
    name it. And a figure without defects passes."""

    def tearDown(self):
        plt.close("all")

    def problems(self, fig):
        return figure_audit.audit(fig)

    @staticmethod
    def axes(xlabel="x [m]", ylabel="y [N]"):
        """A 6 x 4 inch figure with one labelled axes."""
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        return fig, ax

    def assertFlags(self, fig, words):
        found = self.problems(fig)
        self.assertTrue(any(words in p for p in found), f"expected a problem with {words!r}, got {found}")

    def test_a_clean_figure_passes(self):
        fig, ax = self.axes("deflection [mm]", "force [N]")
        ax.plot([0, 1, 2, 3], [0, 1, 4, 9], label="data")
        fig.legend(loc="upper center", ncol=1, frameon=False)
        fig.tight_layout(rect=(0, 0, 1, 0.9))
        self.assertEqual(self.problems(fig), [])

    def test_a_title_wider_than_the_canvas(self):
        fig, ax = self.axes()
        ax.plot([0, 1], [0, 1])
        fig.suptitle("a title far too long for a six inch wide canvas, as identify's were, " * 2, fontsize=10)
        self.assertFlags(fig, "leaves the canvas")

    def test_a_legend_over_the_data(self):
        fig, ax = self.axes()
        x = [i / 100 for i in range(101)]
        ax.plot(x, [0.5] * 101, label="flat line through the middle")
        ax.plot(x, [v for v in x], ".", label="points")
        ax.legend(loc="center")
        self.assertFlags(fig, "overlaps Line2D")

    def test_scatter_points_under_a_legend(self):
        fig, ax = self.axes()
        ax.scatter([0.1, 0.12, 0.9], [0.9, 0.88, 0.1], label="runs")
        ax.legend(loc="upper left")
        self.assertFlags(fig, "overlaps PathCollection")

    def test_the_held_out_marker_at_markerscale_8(self):
        # plot_identify.py before: '|' markers at ms=4, legend markerscale=8.
        fig, ax = self.axes("time [s]", "residual [N]")
        ax.plot([0, 10], [0, 1], ".", ms=1, label="after")
        ax.plot([5, 6], [0, 0], "|", ms=4, color="k", label="held out")
        ax.legend(markerscale=8, fontsize=8, loc="upper right")
        self.assertFlags(fig, "sticks out of the legend frame")

    def test_an_axis_without_a_unit(self):
        fig, ax = self.axes("frequency [Hz]", "residual amplitude spectrum")
        ax.plot([0, 1], [0, 1])
        self.assertFlags(fig, "has no unit")

    def test_an_axis_without_a_label(self):
        fig, ax = self.axes("time [s]", "")
        ax.plot([0, 1], [0, 1])
        self.assertFlags(fig, "no label")

    def test_a_column_name_as_label(self):
        fig, ax = self.axes("sprung_acceleration_wk_rms [m/s^2]", "road.speed [m/s]")
        ax.plot([0, 1], [0, 1])
        found = self.problems(fig)
        self.assertEqual(sum("column name" in p for p in found), 2, found)

    def test_a_path_in_the_title(self):
        for title in ("/work/wt/build/identify-work/DATA_EMPS.force.csv: lag",
                      "experiments/identify/data/mr_damper_labcontrol/data.csv: hysteresis",
                      "build/rig.csv: degree 4", "../rig.csv"):
            fig, ax = self.axes("velocity [m/s]", "force [N]")
            ax.plot([0, 1], [0, 1])
            ax.set_title(title, fontsize=6)
            self.assertFlags(fig, "filesystem path")
            plt.close(fig)

    def test_units_and_file_names_are_not_paths(self):
        fig, ax = self.axes("velocity [mm/s], rate [N/mm], damping [N·s/m], [m/s²]", "force [kN*s/m]")
        ax.plot([0, 1], [0, 1])
        ax.set_title("rig_data.csv: degree 4, R² = 0.9988", fontsize=8)
        self.assertFalse([p for p in self.problems(fig) if "path" in p])

    def test_a_log_axis_with_two_ticks(self):
        # The Pareto figure before: matplotlib's defaults on less than a decade.
        fig, ax = self.axes("comfort [m/s²]", "road holding [–]")
        ax.loglog([0.38, 0.6, 1.4, 5.2], [0.11, 0.2, 0.3, 0.65], "o")
        fig.tight_layout()
        self.assertEqual(self.problems(fig), ["log x axis 'comfort [m/s²]' has 1 labelled ticks ($\\mathdefault{10^{0}}$)"])


class QcarFigures(unittest.TestCase):
    """Runs a qcar command whose figures are audited on the way to disk."""

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="qcar-figures-")
        # A deep, build-like directory: any path leaking into a title shows.
        self.data = os.path.join(self.dir, "build", "figure-test", "data")
        os.makedirs(self.data)
        self.audit_dir = os.path.join(self.dir, "audit")
        os.makedirs(self.audit_dir)
        self.wrapper = os.path.join(self.dir, "python3")
        with open(self.wrapper, "w") as f:
            f.write(f'#!/bin/sh\nexec "{PYTHON}" "{os.path.join(HERE, "figure_probe.py")}" "$@"\n')
        os.chmod(self.wrapper, 0o755)
        self.env = dict(os.environ, QCAR_PYTHON=self.wrapper, QCAR_FIGURE_AUDIT_DIR=self.audit_dir,
                        PYTHONDONTWRITEBYTECODE="1", QCAR_TOOLS_DIR=os.path.join(SOURCE, "tools"))

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def run_command(self, *args):
        result = subprocess.run(list(args), env=self.env, capture_output=True, text=True, timeout=600)
        self.assertEqual(result.returncode, 0, f"{args}:\n{result.stdout[-2000:]}\n{result.stderr[-4000:]}")
        return result

    def qcar(self, *args):
        return self.run_command(QCAR, *args)

    def plot_script(self, script, *args):
        return self.run_command(self.wrapper, os.path.join(SOURCE, "tools", script), *args)

    def audits(self, expected):
        records = []
        for path in sorted(glob.glob(os.path.join(self.audit_dir, "*.json"))):
            with open(path) as f:
                records.append(json.load(f))
        self.assertEqual(len(records), expected, [r["out"] for r in records])
        for record in records:
            self.assertEqual(record["problems"], [], f"{record['script']} -> {record['out']}")
            self.assertTrue(os.path.isfile(record["out"]), record["out"])
        return records

    def write_csv(self, name, header, rows):
        path = os.path.join(self.data, name)
        with open(path, "w") as f:
            f.write(",".join(header) + "\n")
            for row in rows:
                f.write(",".join(f"{v:.10g}" for v in row) + "\n")
        return path


class FitFigure(QcarFigures):
    def test_spring_fit(self):
        rng = random.Random(1)
        rows = [(x, 60 - 3.1 * x + 0.081 * x * x - 4.4e-4 * x ** 3 + 7.8e-7 * x ** 4 + rng.gauss(0, 6))
                for x in (50 + 300 * i / 299 for i in range(300))]
        path = self.write_csv("spring_rig.csv", ["deflection [mm]", "force [N]"], rows)
        self.qcar("fit", path, "--x", "deflection", "--y", "force", "--component", "spring",
                  "--plot", os.path.join(self.dir, "fit.png"))
        (record,) = self.audits(1)
        self.assertIn("spring_rig.csv: degree", " ".join(record["texts"]))
        self.assertIn("95 % confidence band", record["texts"])
        self.assertIn("95 % prediction interval", record["texts"])

    def test_robust_fit_shows_the_down_weighted_points(self):
        rng = random.Random(4)
        rows = [(x, 60 - 3.1 * x + 0.081 * x * x - 4.4e-4 * x ** 3 + 7.8e-7 * x ** 4 + rng.gauss(0, 6)
                 + (250 if i % 25 == 24 else 0))
                for i, x in enumerate(50 + 300 * i / 299 for i in range(300))]
        path = self.write_csv("spiky_rig.csv", ["deflection [mm]", "force [N]"], rows)
        self.qcar("fit", path, "--x", "deflection", "--y", "force", "--component", "spring", "--robust",
                  "bisquare", "--simultaneous", "--plot", os.path.join(self.dir, "robust.png"))
        (record,) = self.audits(1)
        texts = record["texts"]
        self.assertIn("down-weighted (robust weight < 0.5)", texts)
        self.assertIn("95 % simultaneous confidence band", texts)
        self.assertTrue(any("robust (bisquare)" in t for t in texts), texts)

    def test_generic_fit_labels_column_names_as_words(self):
        rng = random.Random(2)
        rows = [(v, 2.1 * v + 170 + rng.gauss(0, 3)) for v in (-500 + i for i in range(0, 1001, 10))]
        path = self.write_csv("damper.csv", ["piston_speed_mm_s", "force_N"], rows)
        self.qcar("fit", path, "--x", "piston_speed_mm_s", "--x-unit", "mm/s", "--y", "force_N",
                  "--y-unit", "N", "--degree", "1", "--plot", os.path.join(self.dir, "generic.png"))
        (record,) = self.audits(1)
        self.assertIn("piston speed [mm/s]", record["texts"])
        self.assertIn("residual force [N]", record["texts"])


class IdentifyFigure(QcarFigures):
    def test_damper_with_friction(self):
        # A damper on a sine rig: viscous force plus Coulomb friction (a known
        # truth the baseline polynomial cannot follow), sampled at 200 Hz.
        rng = random.Random(3)
        rows = []
        for i in range(3000):
            t = i / 200
            v = 80 * math.sin(2 * math.pi * 0.8 * t) + 30 * math.sin(2 * math.pi * 2.1 * t)  # mm/s
            force = 1.2 * v + 25 * math.tanh(v / 2) + rng.gauss(0, 2)
            rows.append((t, v, force))
        path = self.write_csv("damper_rig.csv", ["t_s", "velocity_mm_s", "force_N"], rows)
        self.qcar("identify", path, "--x", "velocity_mm_s", "--x-unit", "mm/s", "--y", "force_N",
                  "--y-unit", "N", "--t", "t_s", "--component", "damper",
                  "--report", os.path.join(self.dir, "identify.json"), "--plot", os.path.join(self.dir, "identify.png"))
        (record,) = self.audits(1)
        texts = record["texts"]
        self.assertIn("velocity [mm/s]", texts)
        self.assertIn("residual amplitude [N]", texts)
        self.assertTrue(any(t.startswith("damper_rig.csv:") for t in texts), texts)


class SimFigure(QcarFigures):
    def test_step(self):
        self.qcar("sim", "--vehicle", "light", "--road", "step:height=0.05,rise=0.02", "--t-end", "2",
                  "--plot", os.path.join(self.dir, "sim.png"))
        self.audits(1)

    def test_road_from_a_file_is_titled_by_its_name(self):
        rows = [(x, 0.03 * math.sin(x)) for x in (i * 0.05 for i in range(2001))]
        path = self.write_csv("road_profile.csv", ["distance [m]", "height [m]"], rows)
        self.qcar("sim", "--vehicle", "light", "--road", f"file:{path},speed=10", "--t-end", "3",
                  "--plot", os.path.join(self.dir, "sim_file.png"))
        (record,) = self.audits(1)
        self.assertTrue(any("file:road_profile.csv" in t for t in record["texts"]), record["texts"])


class CompareFigure(QcarFigures):
    def test_bump(self):
        self.qcar("compare", "--vehicle", "heavy", "--road", "bump:height=0.05,length=1,speed=5",
                  "--t-end", "3", "--extrapolate", "linear", "--plot", os.path.join(self.dir, "compare.png"))
        (record,) = self.audits(1)
        for model in ("nonlinear", "linear-fit", "tangent-linear"):
            self.assertIn(model, record["texts"])


class PaperFigures(QcarFigures):
    def test_every_report_figure(self):
        out = os.path.join(self.dir, "paper")
        self.qcar("paper", "--out", out)
        with open(os.path.join(out, "report.md")) as f:
            linked = sorted(re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", f.read()))
        self.assertGreaterEqual(len(linked), 9)  # 3 reconstructions, at least one figure per simulated case
        records = self.audits(len(linked))
        self.assertEqual(sorted(os.path.basename(r["out"]) for r in records), linked)


class SweepFigures(QcarFigures):
    def sweep(self, name, spec):
        path = os.path.join(self.data, name + ".json")
        with open(path, "w") as f:
            json.dump(dict({"schema": "qcar.sweep", "version": 1, "vehicle": "light", "model": "nonlinear",
                            "extrapolate": "linear"}, **spec), f)
        out = os.path.join(self.data, name + ".csv")
        self.qcar("sweep", path, "--out", out)
        return out

    def test_pareto(self):
        results = self.sweep("pareto", {
            "road": "iso8608:class=C,speed=20,seed=1", "t_end": 4, "dt": 0.001, "sampling": {"method": "grid"},
            "axes": [{"parameter": "road.class", "values": ["B", "C"]},
                     {"parameter": "damper.rate_scale", "range": [0.3, 3.0], "count": 5, "spacing": "log"}],
            "metrics": ["sprung_acceleration_wk_rms", "dynamic_tire_load_rms_ratio"]})
        self.plot_script("plot_sweep.py", "pareto", results, "--out", os.path.join(self.dir, "pareto.png"),
                         "--x", "sprung_acceleration_wk_rms", "--y", "dynamic_tire_load_rms_ratio",
                         "--group", "road.class", "--title", "Comfort vs road holding")
        (record,) = self.audits(1)
        self.assertIn("ISO 8608 road class", record["texts"])

    def test_lines(self):
        results = self.sweep("bump", {
            "road": "bump:height=0.05,length=0.5,speed=10", "t_end": 2, "dt": 0.0005, "sampling": {"method": "grid"},
            "axes": [{"parameter": "damper.rate_scale", "values": [0.5, 1, 2]},
                     {"parameter": "road.speed", "range": [2, 20], "count": 7}],
            "metrics": ["sprung_acceleration_peak", "suspension_travel_peak_to_peak",
                        "dynamic_tire_load_rms_ratio", "lift_off_time"]})
        self.plot_script("plot_sweep.py", "lines", results, "--out", os.path.join(self.dir, "lines.png"),
                         "--x", "road.speed", "--group", "damper.rate_scale",
                         "--y", "sprung_acceleration_peak,suspension_travel_peak_to_peak,"
                                "dynamic_tire_load_rms_ratio,lift_off_time",
                         "--title", "50 mm bump, 0.5 m long: response vs speed")
        (record,) = self.audits(1)
        self.assertIn("speed [m/s]", record["texts"])


class PythonTourFigures(QcarFigures):
    """experiments/python/tour.py, the Python module's worked example: its
    three figures, drawn through the module and tools/qcar_plot.py."""

    def test_tour(self):
        script = os.path.join(SOURCE, "experiments", "python", "tour.py")
        result = self.run_command(self.wrapper, script, "--out", self.dir)
        records = self.audits(3)
        self.assertEqual(sorted(os.path.basename(r["out"]) for r in records), ["laws.png", "pareto.png", "ride.png"])
        self.assertIn("effects added hysteresis", result.stdout)


if __name__ == "__main__":
    unittest.main()
