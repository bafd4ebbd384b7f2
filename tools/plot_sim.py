#!/usr/bin/env python3
"""Draws quarter-car responses written by `qcar sim` / `qcar compare`.

Usage: plot_sim.py --out OUT.png [--title TEXT] LABEL=RUN.csv [LABEL=RUN.csv ...]

Each CSV has the columns of `qcar sim --out` (SI, units in the header). With
several runs (compare) they are overlaid, one colour per model.
"""
import argparse
import csv
import sys

from qcar_plot import save_atomically

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PANELS = [
    ("x_s", "sprung displacement [m]"),
    ("a_s", "sprung acceleration [m/s²]"),
    ("x_u", "unsprung displacement [m]"),
    ("susp_travel", "suspension travel [m]"),
    ("tire_force", "tire contact force [N]"),
    ("road", "road [m]"),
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
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", required=True)
    parser.add_argument("--title", default="")
    parser.add_argument("runs", nargs="+", help="LABEL=PATH.csv")
    args = parser.parse_args()

    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex=True)
    for spec in args.runs:
        label, _, path = spec.partition("=")
        run = read_run(path)
        for ax, (column, ylabel) in zip(axes.flat, PANELS):
            ax.plot(run["t"], run[column], label=label, linewidth=1.0)
            ax.set_ylabel(ylabel)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    if len(args.runs) > 1:
        axes.flat[0].legend()
    if args.title:
        fig.suptitle(args.title)
    fig.tight_layout()
    save_atomically(fig, args.out, dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
