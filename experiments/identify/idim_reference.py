#!/usr/bin/env python3
"""The EMPS benchmark's IDIM-LS protocol re-done in numpy/scipy, as its reference
script states it (butter(4, 100 Hz) + filtfilt on qm, central differences,
50 edge samples dropped, MATLAB-style decimate by 10: Chebyshev I order 8,
0.05 dB, at 0.8 x the new Nyquist frequency, zero phase; the observation
matrix columns, sign(qd) included, decimated in parallel with the force;
relative error 100 ||e|| / ||y|| on the decimated samples), and variants that
isolate qcar's differences: a Butterworth order-8 decimation filter and the
sign evaluated on the decimated velocity instead of decimated after."""
import argparse
import json

import numpy as np
import scipy.io
import scipy.signal as sg

GTAU = 35.15065188


def load(path):
    m = scipy.io.loadmat(path)
    return m["qm"].ravel(), GTAU * m["vir"].ravel()


def decimate(x, r, kind):
    if kind == "chebyshev":
        b, a = sg.cheby1(8, 0.05, 0.8 / r)
        y = sg.filtfilt(b, a, x)
        nout = int(np.ceil(len(x) / r))
        return y[r - (r * nout - len(x)) - 1::r]
    return sg.sosfiltfilt(sg.butter(8, 0.8 / r, output="sos"), x)[::r]


def columns(a, v, asym):
    if asym:
        return [a, v * (v > 0), v * (v < 0), 1.0 * (v > 0), -1.0 * (v < 0), np.ones_like(v)]
    return [a, v, np.sign(v), np.ones_like(v)]


def run(path, kind, sign_after, asym, beta=None):
    q, force = load(path)
    b, a = sg.butter(4, 100 / 500)
    qf = sg.filtfilt(b, a, q)
    v = np.gradient(qf, 1e-3)
    acc = np.gradient(v, 1e-3)
    v, acc, force = v[49:], acc[49:], force[49:]
    if sign_after:
        x = np.column_stack(columns(decimate(acc, 10, kind), decimate(v, 10, kind), asym))
    else:
        x = np.column_stack([decimate(c, 10, kind) for c in columns(acc, v, asym)])
    y = decimate(force, 10, kind)
    if beta is None:
        beta = np.linalg.lstsq(x, y, rcond=None)[0]
    return float(100 * np.linalg.norm(y - x @ beta) / np.linalg.norm(y)), beta


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    rows = []
    for asym in (False, True):
        for kind, sign_after in (("chebyshev", False), ("butterworth", False), ("butterworth", True)):
            train, beta = run(f"{a.data}/DATA_EMPS.mat", kind, sign_after, asym)
            test, _ = run(f"{a.data}/DATA_EMPS_PULSES.mat", kind, sign_after, asym, beta)
            rows.append({"law": "asymmetric" if asym else "symmetric", "decimation_filter": kind,
                         "sign": "evaluated after decimation" if sign_after else "decimated (parallel)",
                         "train_pct": train, "test_pct": test, "mass_kg": float(beta[0])})
    json.dump(rows, open(a.out, "w"), indent=1)


if __name__ == "__main__":
    main()
