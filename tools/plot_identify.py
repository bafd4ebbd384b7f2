#!/usr/bin/env python3
"""Residual before and after `qcar identify` (matplotlib).

Input: a CSV with columns t,x,y,baseline,final,residual_before,residual_after,role
(role: 0 fit, 1 select, 2 test)
(t in s or the sample index, x in the model input's unit, the rest in the output's unit).
Four panels: the law against the input (data drawn over the baseline polynomial and the
final law); the residuals against time, with the select and test samples shaded; the residuals
against the input; their one-sided amplitude spectra (when t is a time) or histograms.
One legend for all panels: orange is the baseline (before), blue the final law (after).
"""
import argparse
import csv

from qcar_plot import axis_label, finish, quantity_words, readable_log_axis, save_atomically

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

BEFORE, AFTER, DATA, HELD, TEST = "tab:orange", "tab:blue", "black", "0.85", "#f3d9d9"


def held_out_spans(t, held):
    """(start, end) of each run of held-out samples, half a step beyond its ends."""
    spans = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], held.astype(int), [0]])))
    step = np.median(np.diff(t)) if len(t) > 1 else 1.0
    for start, stop in zip(edges[::2], edges[1::2]):
        spans.append((t[start] - step / 2, t[stop - 1] + step / 2))
    return spans


def amplitude_spectrum(r, dt):
    """One-sided amplitude: a sinusoid of amplitude A shows as A at its frequency."""
    spectrum = 2 * np.abs(np.fft.rfft(r - r.mean())) / len(r)
    return np.fft.rfftfreq(len(r), dt)[1:], spectrum[1:]


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--x-name", default="x", help="the input quantity (a column name is turned into words)")
    parser.add_argument("--x-unit", default="")
    parser.add_argument("--y-name", default="y")
    parser.add_argument("--y-unit", default="")
    parser.add_argument("--time", action="store_true", help="t is a time in s (else a sample index)")
    parser.add_argument("--title", default="")
    args = parser.parse_args()

    with open(args.data) as f:
        rows = list(csv.DictReader(f))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}
    t, x, y = col["t"], col["x"], col["y"]
    before, after = col["residual_before"], col["residual_after"]
    held = col["role"] == 1
    tested = col["role"] == 2
    x_label = axis_label(quantity_words(args.x_name, args.x_unit), args.x_unit)
    y_words = quantity_words(args.y_name, args.y_unit)
    residual_label = axis_label("residual " + y_words, args.y_unit)
    t_label = axis_label("time", "s") if args.time else axis_label("sample", "index")

    fig, ax = plt.subplots(2, 2, figsize=(12, 8.5))
    a = ax[0, 0]  # the laws first, the data on top, so no law hides a measured point
    a.plot(x, col["baseline"], ".", ms=2.5, color=BEFORE, alpha=0.6, label="baseline polynomial / before")
    a.plot(x, col["final"], ".", ms=2.5, color=AFTER, alpha=0.6, label="final law / after")
    a.plot(x, y, ".", ms=1, color=DATA, alpha=0.5, label="data")
    a.set_xlabel(x_label)
    a.set_ylabel(axis_label(y_words, args.y_unit))

    a = ax[0, 1]
    for start, end in held_out_spans(t, held):
        a.axvspan(start, end, color=HELD, zorder=0, lw=0)
    for start, end in held_out_spans(t, tested):
        a.axvspan(start, end, color=TEST, zorder=0, lw=0)
    a.plot(t, before, ".", ms=1, color=BEFORE)
    a.plot(t, after, ".", ms=1, color=AFTER)
    a.set_xlabel(t_label)
    a.set_ylabel(residual_label)

    a = ax[1, 0]
    a.plot(x, before, ".", ms=1, color=BEFORE)
    a.plot(x, after, ".", ms=1, color=AFTER)
    a.set_xlabel(x_label)
    a.set_ylabel(residual_label)

    a = ax[1, 1]
    steps = np.diff(t)
    if args.time and len(t) > 16 and np.median(steps) > 0:
        dt = np.median(steps)
        for r, color in ((before, BEFORE), (after, AFTER)):
            a.semilogy(*amplitude_spectrum(r, dt), color=color, lw=0.8)
        a.set_xlabel(axis_label("frequency", "Hz") + " (gaps between segments ignored)")
        a.set_ylabel(axis_label("residual amplitude", args.y_unit))
        readable_log_axis(a.yaxis)
    else:
        a.hist([before, after], bins=50, color=[BEFORE, AFTER])
        a.set_xlabel(residual_label)
        a.set_ylabel(axis_label("samples per bin", "count"))
    for a in ax.flat:
        a.grid(alpha=0.3)

    handles, labels = ax[0, 0].get_legend_handles_labels()
    handles, labels = handles[-1:] + handles[:-1], labels[-1:] + labels[:-1]  # data first
    if held.any():
        handles.append(Patch(color=HELD, label="select rows (time panel)"))
        labels.append("select rows (time panel)")
    if tested.any():
        handles.append(Patch(color=TEST, label="test rows (time panel)"))
        labels.append("test rows (time panel)")
    finish(fig, args.title, legend=(handles, labels))
    save_atomically(fig, args.out, dpi=110)


if __name__ == "__main__":
    main()
