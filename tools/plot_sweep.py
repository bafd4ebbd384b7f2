#!/usr/bin/env python3
"""Draws results written by `qcar sweep` (one row per run, SI units in the header).

Usage:
  plot_sweep.py pareto RESULTS.csv --out OUT.png --x METRIC --y METRIC [--group PARAM] [--title T]
      every ok run as a point of (x, y), one colour per value of --group, and
      each group's Pareto front (the runs no other run of the group beats in
      both x and y, smaller being better) as a line; a comfort vs road-holding
      trade-off with x = sprung_acceleration_wk_rms, y = dynamic_tire_load_rms_ratio.
  plot_sweep.py lines RESULTS.csv --out OUT.png --x PARAM --y M1,M2,... [--group PARAM] [--title T]
      one panel per metric against a parameter, one line per --group value.

Columns are named as in the CSV header without the unit ("road.speed"); the
axes are labelled in words with the header's units ("speed [m/s]"). Runs that diverged or failed are left out
and counted in the title.
"""
import argparse
import csv
import sys

from qcar_plot import axis_label, finish, quantity_words, readable_log_axis, save_atomically

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        lines = [line for line in f if not line.startswith("#")]
    reader = csv.reader(lines)
    header = next(reader)
    names, units = [], {}
    for cell in header:
        name, _, unit = cell.partition(" [")
        names.append(name)
        units[name] = unit.rstrip("]") if unit else ""
    rows = [dict(zip(names, r)) for r in reader]
    return rows, units


def label(name, units):
    return axis_label(quantity_words(name, units.get(name, "")), units.get(name, ""))


def number(text):
    try:
        return float(text)
    except ValueError:
        return text


def groups(rows, key):
    out = {}
    for r in rows:
        out.setdefault(r[key] if key else "", []).append(r)
    return sorted(out.items(), key=lambda kv: number(kv[0]) if not isinstance(number(kv[0]), str) else kv[0])


def pareto_front(points):
    """Points not dominated (both coordinates smaller or equal, one smaller)."""
    front = []
    best_y = float("inf")
    for x, y in sorted(points):
        if y < best_y:
            front.append((x, y))
            best_y = y
    return front


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("kind", choices=["pareto", "lines"])
    p.add_argument("results")
    p.add_argument("--out", required=True)
    p.add_argument("--x", required=True)
    p.add_argument("--y", required=True)
    p.add_argument("--group")
    p.add_argument("--title", default="")
    a = p.parse_args()

    rows, units = read(a.results)
    for key in [a.x, a.group] + a.y.split(","):
        if key and key not in units:
            sys.exit(f"plot_sweep.py: {a.results}: no column '{key}' (have: {', '.join(units)})")
    ok = [r for r in rows if r["status"] == "ok"]
    dropped = len(rows) - len(ok)
    title = a.title + (f"\n({dropped} diverged/failed runs not shown)" if dropped else "")

    legend_title = quantity_words(a.group) if a.group else None
    if a.kind == "pareto":
        fig, ax = plt.subplots(figsize=(7.5, 5.8))
        for name, members in groups(ok, a.group):
            pts = [(float(r[a.x]), float(r[a.y])) for r in members]
            sc = ax.scatter([x for x, _ in pts], [y for _, y in pts], s=14, alpha=0.45,
                            label=name if a.group else "runs")
            front = pareto_front(pts)
            ax.plot([x for x, _ in front], [y for _, y in front], "-o", ms=4, color=sc.get_facecolor()[0][:3])
        ax.set_xlabel(label(a.x, units) + "  (lower is better)")
        ax.set_ylabel(label(a.y, units) + "  (lower is better)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        readable_log_axis(ax.xaxis)
        readable_log_axis(ax.yaxis)
        ax.grid(True, which="both", alpha=0.3)
        handles, names = ax.get_legend_handles_labels()
        handles.append(Line2D([], [], color="0.3", marker="o", ms=4))
        names.append("lines: Pareto fronts" if a.group else "line: Pareto front")
        finish(fig, title, legend=(handles, names), legend_title=legend_title)
    else:
        metrics = a.y.split(",")
        fig, axes = plt.subplots(len(metrics), 1, figsize=(7.5, 1.2 + 2.4 * len(metrics)), sharex=True,
                                 squeeze=False)
        for ax, metric in zip(axes[:, 0], metrics):
            for name, members in groups(ok, a.group):
                pts = sorted((float(r[a.x]), float(r[metric])) for r in members if r[metric] != "")
                ax.plot([x for x, _ in pts], [y for _, y in pts], "-o", ms=3, label=name if a.group else None)
            ax.set_ylabel(label(metric, units), fontsize=8)
            ax.grid(True, alpha=0.3)
        axes[-1, 0].set_xlabel(label(a.x, units))
        finish(fig, title, legend_title=legend_title)
    save_atomically(fig, a.out)


if __name__ == "__main__":
    main()
