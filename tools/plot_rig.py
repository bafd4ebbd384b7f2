#!/usr/bin/env python3
"""A quarter-car rig record against the vehicle's simulation before and after
identification (`qcar identify-system --structure quarter-car --plot`, matplotlib).

Input: a CSV with column t [s] and, per signal NAME, NAME:measured,
NAME:baseline, NAME:final in the signal's column unit (--units lists them in
order). One panel per signal over a window of the record, one more with each
signal's residual RMS per second of the record, baseline and final.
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
    parser.add_argument("--units", default="")
    parser.add_argument("--title", default="")
    args = parser.parse_args()

    with open(args.data) as f:
        rows = list(csv.DictReader(f))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}
    t = col["t"]
    names = [k.split(":")[0] for k in rows[0].keys() if k.endswith(":measured")]
    units = args.units.split(",") if args.units else [""] * len(names)
    fig, ax = plt.subplots(len(names) + 1, 1, figsize=(11, 2.6 * (len(names) + 1)), squeeze=False)
    ax = ax[:, 0]
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    # A window of 2 s from a quarter of the way in (past the rest samples).
    start = len(t) // 4
    stop = min(len(t), start + max(int(2.0 / dt), 10))
    for i, n in enumerate(names):
        a = ax[i]
        a.plot(t[start:stop], col[n + ":measured"][start:stop], color="0.55", lw=1.6, label="measured")
        a.plot(t[start:stop], col[n + ":baseline"][start:stop], color="tab:red", lw=0.8, label="baseline")
        a.plot(t[start:stop], col[n + ":final"][start:stop], color="tab:blue", lw=0.8, ls="--", label="final")
        a.set_ylabel("%s [%s]" % (n, units[i] if i < len(units) else ""))
        a.legend(fontsize=7, loc="upper right")
    a = ax[-1]
    second = max(int(1.0 / dt), 1)
    for n in names:
        m = col[n + ":measured"]
        scale = np.std(m) if np.std(m) > 0 else 1.0
        for kind, style in (("baseline", "-"), ("final", "--")):
            e = (col[n + ":" + kind] - m) / scale
            blocks = len(e) // second
            if blocks == 0:
                continue
            rms = np.sqrt(np.mean(e[: blocks * second].reshape(blocks, second) ** 2, axis=1))
            a.semilogy(t[: blocks * second : second], rms, ls=style, lw=0.9, label="%s %s" % (n, kind))
    a.set_xlabel("time [s]")
    a.set_ylabel("residual RMS / std(signal), per second")
    a.legend(fontsize=6, ncol=4)
    fig.suptitle(args.title, fontsize=9)
    fig.tight_layout()
    save_atomically(fig, args.out)


if __name__ == "__main__":
    main()
