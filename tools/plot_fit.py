#!/usr/bin/env python3
"""Draws a `qcar fit` result: data, fitted curve, its confidence band and the
prediction interval above, residuals below.

Called by `qcar fit --plot`; reads the CSV files qcar writes to a temporary
directory, in the data's units (data.csv: x,y,fitted,residual,robust_weight;
curve.csv: x,fitted and, when the fit has an uncertainty, confidence_low,
confidence_high, prediction_low, prediction_high, computed by fit/bands.h)
and writes the figure atomically (temporary name, then rename). Points a
robust fit down-weighted below 0.5 are drawn apart.
"""
import argparse
import csv

from qcar_plot import axis_label, finish, quantity_words, save_atomically

import matplotlib.pyplot as plt  # noqa: E402


def read_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {key: [float(r[key]) for r in rows] for key in rows[0]}


DOWN_WEIGHTED = 0.5  # robust weight below which a point is drawn as down-weighted


def draw_bands(ax, curve, offset, confidence_label="", prediction_label=""):
    """The prediction interval (the wider, paler band) and the confidence band
    of the curve inside it, less `offset` (the fitted values, for the residual
    panel, where bands a few per cent of the range stay readable)."""
    if "prediction_low" not in curve:
        return
    for kind, color, alpha, label in (("prediction", "C0", 0.16, prediction_label),
                                      ("confidence", "C3", 0.32, confidence_label)):
        low = [v - o for v, o in zip(curve[kind + "_low"], offset)]
        high = [v - o for v, o in zip(curve[kind + "_high"], offset)]
        ax.fill_between(curve["x"], low, high, color=color, alpha=alpha, lw=0, label=label or None)


def split_by_weight(data):
    """Indices of the points kept and of those a robust fit down-weighted."""
    weights = data.get("robust_weight", [1.0] * len(data["x"]))
    return ([i for i, w in enumerate(weights) if w >= DOWN_WEIGHTED],
            [i for i, w in enumerate(weights) if w < DOWN_WEIGHTED])


def draw_law(ax, data, curve, confidence_label="", prediction_label=""):
    """The measured points, the fitted curve and its bands (the top panel).
    Whatever is drawn here with a label joins the figure's one legend
    (qcar_plot.finish)."""
    draw_bands(ax, curve, [0.0] * len(curve["x"]), confidence_label or "confidence band",
               prediction_label or "prediction interval")
    kept, dropped = split_by_weight(data)
    ax.plot([data["x"][i] for i in kept], [data["y"][i] for i in kept], ".", ms=3, color="0.3", label="data")
    if dropped:
        ax.plot([data["x"][i] for i in dropped], [data["y"][i] for i in dropped], "x", ms=4, mew=1, color="C1",
                label=f"down-weighted (robust weight < {DOWN_WEIGHTED:g})")
    ax.plot(curve["x"], curve["fitted"], "-", lw=1.8, color="C3", label="fit")


def draw_residuals(ax, data, curve):
    """Residuals over the same bands, taken about the fitted curve."""
    draw_bands(ax, curve, curve["fitted"])
    ax.axhline(0, color="0.5", lw=0.8)
    kept, dropped = split_by_weight(data)
    ax.plot([data["x"][i] for i in kept], [data["residual"][i] for i in kept], ".", ms=3, color="0.3")
    if dropped:
        ax.plot([data["x"][i] for i in dropped], [data["residual"][i] for i in dropped], "x", ms=4, mew=1,
                color="C1")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", required=True)
    parser.add_argument("--curve", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--x-name", default="x", help="the input quantity (a column name is turned into words)")
    parser.add_argument("--x-unit", default="")
    parser.add_argument("--y-name", default="y")
    parser.add_argument("--y-unit", default="")
    parser.add_argument("--title", default="")
    parser.add_argument("--confidence-label", default="", help='e.g. "95 % confidence band"')
    parser.add_argument("--prediction-label", default="", help='e.g. "95 % prediction interval"')
    args = parser.parse_args()

    data = read_columns(args.data)
    curve = read_columns(args.curve)
    y_words = quantity_words(args.y_name, args.y_unit)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.4]})
    draw_law(top, data, curve, args.confidence_label, args.prediction_label)
    top.set_ylabel(axis_label(y_words, args.y_unit))
    top.grid(alpha=0.3)
    draw_residuals(bottom, data, curve)
    bottom.set_xlabel(axis_label(quantity_words(args.x_name, args.x_unit), args.x_unit))
    bottom.set_ylabel(axis_label("residual " + y_words, args.y_unit))
    bottom.grid(alpha=0.3)
    finish(fig, args.title)
    save_atomically(fig, args.out, dpi=120)


if __name__ == "__main__":
    main()
