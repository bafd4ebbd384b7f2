#!/usr/bin/env python3
"""Draws a `qcar fit` result: data and fitted curve above, residuals below.

Called by `qcar fit --plot`; reads the CSV files qcar writes to a temporary
directory and writes the PNG atomically (temporary name, then rename).
"""
import argparse
import csv
from qcar_plot import save_atomically

import matplotlib.pyplot as plt  # noqa: E402


def read_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {key: [float(r[key]) for r in rows] for key in rows[0]}


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", required=True)
    parser.add_argument("--curve", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--xlabel", default="x")
    parser.add_argument("--ylabel", default="y")
    parser.add_argument("--title", default="")
    args = parser.parse_args()

    data = read_columns(args.data)
    curve = read_columns(args.curve)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.4]})
    top.plot(data["x"], data["y"], ".", ms=3, color="0.35", label="data")
    top.plot(curve["x"], curve["fitted"], "-", lw=1.8, color="C3", label="fit")
    top.set_ylabel(args.ylabel)
    top.set_title(args.title, fontsize=10)
    top.legend(loc="best")
    top.grid(alpha=0.3)
    bottom.axhline(0, color="0.5", lw=0.8)
    bottom.plot(data["x"], data["residual"], ".", ms=3, color="C0")
    bottom.set_xlabel(args.xlabel)
    bottom.set_ylabel("residual")
    bottom.grid(alpha=0.3)
    fig.tight_layout()

    save_atomically(fig, args.out, dpi=120)

if __name__ == "__main__":
    main()
