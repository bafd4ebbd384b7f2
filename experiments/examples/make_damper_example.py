#!/usr/bin/env python3
"""Generates damper_dyno.csv, the example record that `qcar identify` is shown on.

A synthetic damper dyno record with a known truth. The piston is driven
sinusoidally, x(t) = A sin(2 pi f t) with A = 25 mm, at f = 0.5, 1, 2 and 4 Hz
(peak velocities 0.079, 0.157, 0.314 and 0.628 m/s), 4 s per test sampled at
250 Hz, the tests 0.5 s apart (so `qcar identify` sees four segments). The
velocity is the exact derivative, extension (rebound) positive. The force is

    F(v) = 1500 v + 600 v^2 + 900 v^3 + 80 tanh(v / 0.03)   [N, v in m/s]

a cubic damping law plus 80 N of seal friction (smoothed over 0.03 m/s) that
the polynomial lacks, plus Gaussian noise of sigma = 10 N. Seed 20261215.

Run: python3 experiments/examples/make_damper_example.py  (rewrites the CSV)
"""
import math
import os
import random

SEED = 20261215
AMPLITUDE_MM = 25.0
FREQUENCIES_HZ = (0.5, 1.0, 2.0, 4.0)
SECONDS_PER_TEST = 4.0
RATE_HZ = 250
GAP_S = 0.5
FRICTION_N = 80.0
SMOOTHING_M_S = 0.03
NOISE_N = 10.0


def damper_force(v):
    return 1500 * v + 600 * v**2 + 900 * v**3 + FRICTION_N * math.tanh(v / SMOOTHING_M_S)


def main():
    rng = random.Random(SEED)
    here = os.path.dirname(os.path.abspath(__file__))
    rows = []
    start = 0.0
    samples = int(SECONDS_PER_TEST * RATE_HZ)
    for f in FREQUENCIES_HZ:
        w = 2 * math.pi * f
        for i in range(samples):
            t = i / RATE_HZ
            x_mm = AMPLITUDE_MM * math.sin(w * t)
            v = AMPLITUDE_MM * 1e-3 * w * math.cos(w * t)
            rows.append((start + t, x_mm, v, damper_force(v) + rng.gauss(0, NOISE_N)))
        start += SECONDS_PER_TEST + GAP_S
    path = os.path.join(here, "damper_dyno.csv")
    tmp = path + ".tmp"
    with open(tmp, "w") as out:
        out.write("# Synthetic damper dyno record made by make_damper_example.py (seed %d).\n" % SEED)
        out.write("# Truth: F = 1500 v + 600 v^2 + 900 v^3 + %.0f tanh(v / %.2f) N, plus N(0, %.0f N) noise.\n"
                  % (FRICTION_N, SMOOTHING_M_S, NOISE_N))
        out.write("# Sign convention: velocity and displacement extension (rebound) positive; "
                  "force resisting extension positive.\n")
        out.write("time [s],displacement [mm],velocity [m/s],force [N]\n")
        for t, x, v, force in rows:
            out.write("%.4f,%.4f,%.6f,%.3f\n" % (t, x, v, force))
    os.replace(tmp, path)


if __name__ == "__main__":
    main()
