#!/usr/bin/env python3
"""How far the fixed-step RK4 in time that integrated a Bouc-Wen state on a
record (until 2026-12-25; BoucWen::Substeps) was from the exact state.

The rule it replaced: over each sample, with the velocity linear between the
two samples, ceil(4 (|beta_gamma| + |beta_delta|) |z/z_ref|^(nu-1) distance)
RK4 steps in time, clamped to [1, 64]. The reference is scipy's DOP853 at
rtol 1e-12 on the same equation and velocity. The law is the Dyke study's
lag20 Bouc-Wen term at its low-voltage end, at its nu and four others; the
velocity is the record's first 3000 samples. fit/effect_model.h cites the
result; the integration that replaced it is checked in
tests/fit/test_effect_integration.cc.

    /usr/bin/python3 experiments/identify/dyke/old_substeps_check.py
"""
import csv
import gzip
import math
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

HERE = os.path.dirname(os.path.abspath(__file__))
RECORD = os.path.join(HERE, "..", "data", "mr_damper_dyke_nees", "ranran_50_converted.csv.gz")
ALPHA, BETA_GAMMA, BETA_DELTA, Z_REF = 1.4918e7, 1.348e5, -7.96e4, 1886.57  # N/m, 1/m, 1/m, N


def rate(v, z, nu):
    """dz/dt = alpha v - (beta_gamma |v| sgn z + beta_delta v) |z/z_ref|^nu z_ref."""
    power = (abs(z) / Z_REF) ** nu * Z_REF if z != 0 else 0.0
    return ALPHA * v - (BETA_GAMMA * abs(v) * math.copysign(1.0, z) * (z != 0) + BETA_DELTA * v) * power


def main(samples=3000):
    with gzip.open(RECORD, "rt") as f:
        rows = list(csv.reader(f))[1:samples + 1]
    t = np.array([float(r[0]) for r in rows])
    v = np.array([float(r[5]) for r in rows]) / 100  # cm/s -> m/s
    print("nu    max |error| / z_ref   rms / z_ref   rate evaluations a sample")
    for nu in (0.78, 1.0, 0.5, 1.5, 3.0):
        z_old = z_ref = 0.0
        worst = sum_sq = 0.0
        evaluations = 0
        for k in range(1, len(v)):
            v0, v1, dt = v[k - 1], v[k], t[k] - t[k - 1]
            velocity = lambda tau: v0 + (v1 - v0) * tau / dt
            z_ref = solve_ivp(lambda tau, y: [rate(velocity(tau), y[0], nu)], (0, dt), [z_ref],
                              method="DOP853", rtol=1e-12, atol=1e-9).y[0, -1]
            distance = 0.5 * (abs(v0) + abs(v1)) * dt
            relax = abs(BETA_GAMMA) + abs(BETA_DELTA)
            if nu != 1 and z_old != 0:
                relax *= abs(z_old / Z_REF) ** (nu - 1)
            steps = int(min(64, max(1, math.ceil(4 * relax * distance))))
            h = dt / steps
            for j in range(steps):
                tau = j * h
                k1 = rate(velocity(tau), z_old, nu)
                k2 = rate(velocity(tau + h / 2), z_old + h / 2 * k1, nu)
                k3 = rate(velocity(tau + h / 2), z_old + h / 2 * k2, nu)
                k4 = rate(velocity(tau + h), z_old + h * k3, nu)
                z_old += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            evaluations += 4 * steps
            error = abs(z_old - z_ref)
            worst = max(worst, error)
            sum_sq += error * error
        n = len(v)
        print("%-5g %-21.2e %-13.2e %.1f" % (nu, worst / Z_REF, math.sqrt(sum_sq / n) / Z_REF, evaluations / n))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3000)
