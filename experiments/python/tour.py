#!/usr/bin/env python3
"""qcar from Python, top to bottom: fit a spring, identify a damper, put both
in a quarter car, sweep damper against spring and draw the Pareto front.

    PYTHONPATH=build/python python3 experiments/python/tour.py [--out DIR]

regenerates this folder's figures (laws.png, ride.png, pareto.png) and prints
what each step found. Everything is computed by the qcar module, the same
C++ as the `qcar` command; only the drawing is matplotlib (with the helpers
every qcar figure uses, tools/qcar_plot.py). About 15 s on 2 cores.
"""
import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))  # qcar_plot, plot_sweep (figure helpers)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import qcar  # noqa: E402
from plot_sweep import pareto_front  # noqa: E402
from qcar_plot import axis_label, finish, readable_log_axis, save_atomically  # noqa: E402

SPRING_RECORD = os.path.join(ROOT, "experiments", "examples", "spring_rig.csv")
DAMPER_RECORD = os.path.join(ROOT, "experiments", "identify", "data", "mr_damper_labcontrol",
                             "data_simulation_4.1_MRdamper.csv")
ROAD = "iso8608:class=C,speed=20,seed=1"  # ISO 8608 class C (average road) at 72 km/h
T_END = 10.0  # s of road per run
DT = 5e-5  # s: RK4 is stable for the Dahl state while rho |v| dt < 2.8


def describe(name, report):
    added = [e["type"] for e in report["effects_added"]]
    print(f"\n{name}: effects added {', '.join(added) or 'none'}; test RMSE "
          f"{report['test']['baseline']['rmse']:.4g} -> {report['test']['rmse']:.4g} N; the residual is "
          + ("white" if report["residual"]["white"] else "not white"))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=HERE, help="folder for the figures (default: this script's)")
    out = parser.parse_args().out

    # 1. Fit the spring rig record: 302 points of force [N] against deflection
    #    [mm] (the paper's quartic, 12 N of friction, 6 N of noise; see
    #    experiments/examples/SOURCE.md). BIC chooses the degree.
    spring_data = qcar.read_csv(SPRING_RECORD, ["deflection", "force"])
    spring = qcar.fit(spring_data["deflection"], spring_data["force"], x_unit=spring_data.units["deflection"],
                      y_unit=spring_data.units["force"], component="spring", x_name="deflection", y_name="force")
    print(spring)  # the table `qcar fit` prints, with its bands

    # 2. Identify the Labcontrol MR damper on its shaking table (test 4.1,
    #    12.4 mm at 0.84 Hz): which effects does a viscous line miss? Degree 1,
    #    as in the authors' Dahl model (F = Kx v + Kw z): a free degree fits
    #    the hysteresis loop with a polynomial whose slope at rest is
    #    negative, which no car damper has (and similarity scaling refuses).
    damper_data = qcar.read_csv(DAMPER_RECORD)
    damper = qcar.identify(damper_data["t_s"], damper_data["velocity_mm_s"], damper_data["force_N"],
                           aux=[damper_data["displacement_mm"]], x_unit="mm/s", y_unit="N", aux_units=["mm"],
                           component="damper", x_name="velocity", y_name="force", max_degree=1)
    describe("MR damper, free search", damper.report)
    # The free search also adds Coulomb friction with a smoothing velocity of
    # a few um/s, a near step that makes the car's equations too stiff for
    # an explicit RK4 step. For the car, the authors' structure: a viscous
    # line and Dahl hysteresis (still stiff: rho ~ 4e4 1/m, hence dt below).
    dahl = qcar.identify(damper_data["t_s"], damper_data["velocity_mm_s"], damper_data["force_N"],
                         aux=[damper_data["displacement_mm"]], x_unit="mm/s", y_unit="N", aux_units=["mm"],
                         component="damper", x_name="velocity", y_name="force", max_degree=1, effects=["hysteresis"])
    describe("MR damper, Dahl structure", dahl.report)

    # 3. The light car with both laws. The preset's similarity scaling is
    #    kept: the rig spring is sized for the car's static load and rate, the
    #    damper for its rate at rest; the hysteresis runs as simulator states.
    preset = qcar.Vehicle("light")
    car = preset.replace(spring=spring, damper=dahl.model, name="light, fitted spring and identified damper")
    for role, law in car.laws().items():
        print(f"{role}: {law['source']}, {law['scaling']} x{law['force_scale']:.4g} force, "
              f"x{law['input_scale']:.4g} input, effects: {', '.join(law['effects']) or 'none'}")
    runs = {"paper's laws (preset)": qcar.simulate(preset, ROAD, T_END, dt=DT),
            "fitted spring, identified damper": qcar.simulate(car, ROAD, T_END, dt=DT)}
    for name, run in runs.items():
        m = run.metrics["metrics"]
        print(f"{name}: Wk-weighted RMS sprung acceleration {m['sprung_acceleration_wk_rms']:.4g} m/s^2, "
              f"dynamic tire load RMS / static {m['dynamic_tire_load_rms_ratio']:.4g}")

    # 4. Sweep damper scale x spring scale on the same road: 9 x 5 runs on the
    #    batched engine, one row per run.
    sweep = qcar.sweep({"schema": "qcar.sweep", "version": 1, "vehicle": car, "road": ROAD, "t_end": T_END,
                        "dt": DT, "extrapolate": "linear", "sampling": {"method": "grid"},
                        "axes": [{"parameter": "spring.rate_scale", "range": [0.6, 1.6], "count": 5},
                                 {"parameter": "damper.rate_scale", "range": [0.3, 3.0], "count": 9,
                                  "spacing": "log"}],
                        "metrics": ["sprung_acceleration_wk_rms", "dynamic_tire_load_rms_ratio"]},
                       progress=False)
    print(f"sweep: {sweep!r}")

    draw_laws(spring, spring_data, dahl, os.path.join(out, "laws.png"))
    draw_ride(runs, os.path.join(out, "ride.png"))
    draw_pareto(sweep, os.path.join(out, "pareto.png"))
    print(f"wrote laws.png, ride.png, pareto.png in {out}")


def draw_laws(spring, spring_data, damper, path):
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.4))
    left.plot(spring_data["deflection"], spring_data["force"], ".", ms=2.5, color="0.55", label="measured")
    x = np.linspace(*spring.domain, 300)
    band = spring.prediction_interval(x)  # where a new measurement falls, 95 % (fit/bands.h)
    left.fill_between(x, band.low, band.high, color="C0", alpha=0.18, lw=0, label="95 % prediction interval")
    left.plot(x, spring(x), "-", lw=1.6, color="C0", label="qcar model")
    left.set_xlabel(axis_label("spring deflection", spring.x_unit))
    left.set_ylabel(axis_label("spring force", spring.y_unit))
    r = damper.residuals
    right.plot(r["x"], r["y"], ".", ms=2.5, color="0.55")
    right.plot(r["x"], r["final"], ".", ms=1.2, color="C0")
    right.set_xlabel(axis_label("damper velocity", damper.model.input["unit"]))
    right.set_ylabel(axis_label("damper force", damper.model.output["unit"]))
    for ax in (left, right):
        ax.grid(True, alpha=0.3)
    effects = ", ".join(e["type"].replace("_", " ") for e in damper.report["effects_added"]) or "no effect"
    finish(fig, f"Spring: degree {spring.degree} polynomial, RMSE {spring.statistics['rmse']:.3g} N.  "
                f"MR damper: degree {damper.model.degree} + {effects}")
    save_atomically(fig, path)
    plt.close(fig)


def draw_ride(runs, path):
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5.6), sharex=True)
    for (name, run), color in zip(runs.items(), ("0.45", "C0")):
        shown = run["t"] <= 5.0
        top.plot(run["t"][shown], run["a_s"][shown], lw=0.8, color=color, label=name)
        bottom.plot(run["t"][shown], run["susp_travel"][shown] * 1e3, lw=0.8, color=color)
    top.set_ylabel(axis_label("sprung acceleration", "m/s^2"))
    bottom.set_ylabel(axis_label("suspension travel", "mm"))
    bottom.set_xlabel(axis_label("time", "s"))
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    finish(fig, f"Light car over an ISO 8608 class C road at 20 m/s (first 5 s of {T_END:g})")
    save_atomically(fig, path)
    plt.close(fig)


def draw_pareto(sweep, path):
    ok = sweep["status"] == "ok"
    x, y = sweep["sprung_acceleration_wk_rms"][ok], sweep["dynamic_tire_load_rms_ratio"][ok]
    springs = sweep["spring.rate_scale"][ok]
    fig, ax = plt.subplots(figsize=(7.5, 5.6))
    for k, scale in enumerate(sorted(set(springs))):
        chosen = springs == scale
        ax.scatter(x[chosen], y[chosen], s=16, color=f"C{k}", label=f"{scale:g}")
    front = pareto_front(list(zip(x, y)))
    ax.plot([p[0] for p in front], [p[1] for p in front], "-", lw=1.2, color="0.2")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(axis_label("sprung acceleration, Wk-weighted RMS", sweep.units["sprung_acceleration_wk_rms"])
                  + "  (lower is better)")
    ax.set_ylabel(axis_label("dynamic tire load, RMS / static load", sweep.units["dynamic_tire_load_rms_ratio"])
                  + "  (lower is better)")
    readable_log_axis(ax.xaxis)
    readable_log_axis(ax.yaxis)
    ax.grid(True, which="both", alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    handles.append(matplotlib.lines.Line2D([], [], color="0.2"))
    labels.append("Pareto front")
    finish(fig, f"Damper scale 0.3-3 x spring scale 0.6-1.6, the fitted and identified car ({ok.sum()} runs)",
           legend=(handles, labels), legend_title="spring rate scale")
    save_atomically(fig, path)
    plt.close(fig)


if __name__ == "__main__":
    main()
