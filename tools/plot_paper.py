#!/usr/bin/env python3
"""Draws a reconstructed test curve and its fits for `qcar paper`.

The CSV's first column is x, the second the data (drawn as points), every
further column a fitted curve (drawn as lines, labelled by its header).
Writes the PNG atomically (temporary name, then rename).
"""
import argparse
import csv

from qcar_plot import axis_label, finish, quantity_words, save_atomically

import matplotlib.pyplot as plt  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--x-name", default="x")
    parser.add_argument("--x-unit", default="")
    parser.add_argument("--y-name", default="y")
    parser.add_argument("--y-unit", default="")
    parser.add_argument("--title", default="")
    args = parser.parse_args()

    with open(args.data, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = [[float(v) for v in row] for row in reader]
    columns = list(zip(*rows))
    order = sorted(range(len(rows)), key=lambda i: columns[0][i])
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.plot(columns[0], columns[1], ".", ms=3, color="0.45", label=header[1])
    for k in range(2, len(header)):
        ax.plot([columns[0][i] for i in order], [columns[k][i] for i in order], "-", lw=1.8, label=header[k])
    ax.set_xlabel(axis_label(quantity_words(args.x_name, args.x_unit), args.x_unit))
    ax.set_ylabel(axis_label(quantity_words(args.y_name, args.y_unit), args.y_unit))
    ax.grid(alpha=0.3)
    finish(fig, args.title)
    save_atomically(fig, args.out, dpi=110)


if __name__ == "__main__":
    main()
