#!/usr/bin/env python3
"""Residual before and after `qcar identify` (matplotlib).

Input: a CSV with columns t,x,y,baseline,final,residual_before,residual_after,holdout
(t in s or the sample index, x in the model input's unit, the rest in the output's unit).
Four panels: the law against the input (data, baseline polynomial, final law); the
residuals against time; the residuals against the input; their amplitude spectra
(when t is a time). Held-out samples are marked in the time panel.
"""
import argparse
import csv

from qcar_plot import save_atomically

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--xlabel", default="x")
    parser.add_argument("--ylabel", default="y")
    parser.add_argument("--tlabel", default="time [s]")
    parser.add_argument("--title", default="")
    args = parser.parse_args()

    with open(args.data) as f:
        rows = list(csv.DictReader(f))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}
    t, x, y = col["t"], col["x"], col["y"]
    before, after = col["residual_before"], col["residual_after"]
    held = col["holdout"] > 0.5

    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    a = ax[0, 0]
    a.plot(x, y, ".", ms=1.5, color="0.6", label="data")
    a.plot(x, col["baseline"], ".", ms=1, color="tab:orange", label="baseline polynomial")
    a.plot(x, col["final"], ".", ms=1, color="tab:blue", label="final law")
    a.set_xlabel(args.xlabel)
    a.set_ylabel(args.ylabel)
    a.legend(markerscale=8, fontsize=8)

    a = ax[0, 1]
    a.plot(t, before, ".", ms=1, color="tab:orange", label="before (baseline)")
    a.plot(t, after, ".", ms=1, color="tab:blue", label="after (final)")
    if held.any():
        a.plot(t[held], np.full(held.sum(), np.min(before)), "|", ms=4, color="k", label="held out")
    a.set_xlabel(args.tlabel)
    a.set_ylabel("residual " + args.ylabel)
    a.legend(markerscale=8, fontsize=8)

    a = ax[1, 0]
    a.plot(x, before, ".", ms=1, color="tab:orange", label="before")
    a.plot(x, after, ".", ms=1, color="tab:blue", label="after")
    a.set_xlabel(args.xlabel)
    a.set_ylabel("residual " + args.ylabel)
    a.legend(markerscale=8, fontsize=8)

    a = ax[1, 1]
    steps = np.diff(t)
    if args.tlabel.startswith("time") and len(t) > 16 and np.median(steps) > 0:
        dt = np.median(steps)
        for r, color, label in ((before, "tab:orange", "before"), (after, "tab:blue", "after")):
            spectrum = np.abs(np.fft.rfft(r - r.mean())) / len(r)
            freq = np.fft.rfftfreq(len(r), dt)
            a.semilogy(freq[1:], spectrum[1:], color=color, lw=0.8, label=label)
        a.set_xlabel("frequency [Hz] (gaps between segments ignored)")
        a.set_ylabel("residual amplitude spectrum")
    else:
        a.hist([before, after], bins=50, color=["tab:orange", "tab:blue"], label=["before", "after"])
        a.set_xlabel("residual " + args.ylabel)
    a.legend(fontsize=8)
    fig.suptitle(args.title, fontsize=10)
    fig.tight_layout()
    save_atomically(fig, args.out, dpi=110)


if __name__ == "__main__":
    main()
