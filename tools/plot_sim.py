#!/usr/bin/env python3
"""Draws quarter-car responses written by `qcar sim` / `qcar compare`.

Usage: plot_sim.py --out OUT.png [--title TEXT] [--t-max T] LABEL=RUN.csv [LABEL=RUN.csv ...]

Each CSV has the columns of `qcar sim --out` (SI, units in the header). With
several runs (compare) they are overlaid, one colour per model. --t-max shows
only the first T seconds (where a step response happens) and says so on the
time axis.
"""
import argparse
import csv
import sys

from qcar_plot import axis_label, finish, save_atomically

import matplotlib.pyplot as plt  # noqa: E402

PANELS = [
    ("x_s", "sprung displacement", "m"),
    ("a_s", "sprung acceleration", "m/s^2"),
    ("x_u", "unsprung displacement", "m"),
    ("susp_travel", "suspension travel", "m"),
    ("tire_force", "tire contact force", "N"),
    ("road", "road height", "m"),
]


def read_run(path):
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        names = [h.split("[")[0].strip() for h in header]
        columns = {name: [] for name in names}
        for row in reader:
            for name, cell in zip(names, row):
                columns[name].append(float(cell))
    return columns


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", required=True)
    parser.add_argument("--title", default="")
    parser.add_argument("--t-max", type=float, help="show 0 <= t <= T only (s)")
    parser.add_argument("runs", nargs="+", help="LABEL=PATH.csv")
    args = parser.parse_args()

    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex=True)
    t_end = 0.0
    for spec in args.runs:
        label, _, path = spec.partition("=")
        run = read_run(path)
        t_end = max(t_end, run["t"][-1])
        for ax, (column, quantity, unit) in zip(axes.flat, PANELS):
            ax.plot(run["t"], run[column], label=label, linewidth=1.0)
            ax.set_ylabel(axis_label(quantity, unit))
    time_label = axis_label("time", "s")
    if args.t_max and args.t_max < t_end:
        axes.flat[0].set_xlim(0, args.t_max)
        time_label += f" (first {args.t_max:g} s of {t_end:.3g} s)"
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(time_label)
    finish(fig, args.title)
    save_atomically(fig, args.out, dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
