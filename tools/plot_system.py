#!/usr/bin/env python3
"""A system model's simulation against the measurement (`qcar identify-system --plot`, matplotlib).

Input: a CSV with columns t,measured,simulated,residual (t in s, the rest in the
output's unit). Three panels: measured and simulated output over a window of the
record; the residual over the whole record; the residual's amplitude spectrum.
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
    parser.add_argument("--ylabel", default="y")
    parser.add_argument("--title", default="")
    args = parser.parse_args()

    with open(args.data) as f:
        rows = list(csv.DictReader(f))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0].keys()}
    t, y, sim, e = col["t"], col["measured"], col["simulated"], col["residual"]

    fig, ax = plt.subplots(3, 1, figsize=(11, 9))
    window = min(len(t), 600)
    a = ax[0]
    a.plot(t[:window], y[:window], color="0.5", lw=1.5, label="measured")
    a.plot(t[:window], sim[:window], color="tab:blue", lw=0.8, label="simulated")
    a.set_xlabel("time [s]")
    a.set_ylabel(args.ylabel)
    a.legend(fontsize=8)
    a = ax[1]
    a.plot(t, e, lw=0.4, color="tab:red")
    a.set_xlabel("time [s]")
    a.set_ylabel("residual (simulated - measured)")
    a = ax[2]
    if len(t) > 8:
        dt = t[1] - t[0]
        spectrum = np.abs(np.fft.rfft(e - e.mean())) / len(e)
        f = np.fft.rfftfreq(len(e), dt)
        a.semilogy(f[1:], spectrum[1:], lw=0.5, color="tab:red")
    a.set_xlabel("frequency [Hz]")
    a.set_ylabel("residual amplitude")
    fig.suptitle(args.title, fontsize=10)
    fig.tight_layout()
    save_atomically(fig, args.out)


if __name__ == "__main__":
    main()
