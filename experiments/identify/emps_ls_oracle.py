#!/usr/bin/env python3
"""The least-squares optimum of the EMPS benchmark's asymmetric law, computed
with numpy alone (no qcar code), to check what `qcar identify --effects
rate_dependence,coulomb_sign,asymmetry` reaches.

The law, linear in its 5 parameters: M qdd + Fv+ qd+ + Fv- qd- + Fc+ [qd > 0]
+ Fc- [qd < 0] (the benchmark's offset is the sum of its two Coulomb columns,
so it adds nothing). Two sets of samples:

1. qcar's own: qd and the force from --residual-out of a run whose law is c0 +
   M qdd (rate_dependence at degree 0), qdd recovered from its `final` column
   as (final - c0) / M; the sign columns evaluated on the decimated qd.
2. a scipy re-do of qcar's pipeline (butter(4, 100 Hz) forward-backward on qm
   and force, central differences, 50 samples dropped at both ends, a
   Butterworth order-8 anti-alias at 40 Hz forward-backward, every 10th
   sample), checked against qcar's samples (largest deviation reported), with
   the columns either evaluated on the decimated qd or decimated in parallel
   (IDIM: computed at 1 kHz, then filtered and decimated like the force).
"""
import argparse
import json

import numpy as np
import scipy.io
import scipy.signal as sg

GTAU = 35.15065188


def columns(v, a, ramp=None, sign=None):
    pos = np.maximum(v, 0) if ramp is None else ramp
    s = np.sign(v) if sign is None else sign
    # qd+ = max(qd, 0), qd- = qd - qd+; [qd > 0] = (1 + s) / 2, [qd < 0] = (1 - s) / 2
    return np.column_stack([a, pos, v - pos, 0.5 * (1 + s), 0.5 * (1 - s)])


def qcar_samples(work, name):
    d = np.genfromtxt(f"{work}/{name}.csv", delimiter=",", skip_header=1)
    p = {q["name"]: q["value"] for q in json.load(open(f"{work}/{name}.json"))["parameters"]}
    qdd = (d[:, 4] - p["c0"]) / p["rate_dependence.coefficient"]
    return d[:, 1], qdd, d[:, 2]


def redo(path, parallel):
    m = scipy.io.loadmat(path)
    low = sg.butter(4, 100 / 500, output="sos")
    q, force = sg.sosfiltfilt(low, m["qm"].ravel()), sg.sosfiltfilt(low, GTAU * m["vir"].ravel())
    v = np.gradient(q, 1e-3)
    a = np.gradient(v, 1e-3)
    keep = slice(50, len(v) - 50)
    v, a, force = v[keep], a[keep], force[keep]
    anti = sg.butter(8, 0.08, output="sos")
    dec = lambda x: sg.sosfiltfilt(anti, x)[::10]
    vd, ad, yd = dec(v), dec(a), dec(force)
    if parallel:
        return vd, ad, yd, columns(vd, ad, dec(np.maximum(v, 0)), dec(np.sign(v)))
    return vd, ad, yd, columns(vd, ad)


def rel(y, x, beta):
    return float(100 * np.linalg.norm(y - x @ beta) / np.linalg.norm(y))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--data", required=True)
    p.add_argument("--work", required=True)
    p.add_argument("--out", required=True)
    a = p.parse_args()
    rows = []
    (v, qdd, y), (vt, qddt, yt) = qcar_samples(a.work, "emps_samples"), qcar_samples(a.work, "emps_samples_test")
    x, xt = columns(v, qdd), columns(vt, qddt)
    beta = np.linalg.lstsq(x, y, rcond=None)[0]
    rows.append({"samples": "qcar's (--residual-out)", "sign": "of the decimated qd", "train_pct": rel(y, x, beta),
                 "test_pct": rel(yt, xt, beta), "mass_kg": float(beta[0]), "deviation": None})
    for parallel in (False, True):
        vd, ad, yd, x = redo(f"{a.data}/DATA_EMPS.mat", parallel)
        vdt, adt, ydt, xt = redo(f"{a.data}/DATA_EMPS_PULSES.mat", parallel)
        beta = np.linalg.lstsq(x, yd, rcond=None)[0]
        # Deviation from qcar's samples away from the ends (the two filters'
        # edge padding differs): the median over the record, relative to the peak.
        dev = max(float(np.median(np.abs(u - w)) / np.max(np.abs(w)))
                  for u, w in ((vd, v), (ad, qdd), (yd, y), (vdt, vt), (adt, qddt), (ydt, yt)))
        rows.append({"samples": "scipy re-do of qcar's pipeline",
                     "sign": "decimated in parallel (IDIM)" if parallel else "of the decimated qd",
                     "train_pct": rel(yd, x, beta), "test_pct": rel(ydt, xt, beta), "mass_kg": float(beta[0]),
                     "deviation": dev})
    json.dump(rows, open(a.out, "w"), indent=1)


if __name__ == "__main__":
    main()
