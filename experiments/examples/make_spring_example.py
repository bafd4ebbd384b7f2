#!/usr/bin/env python3
"""Generates spring_rig.csv, the example data set that `qcar fit` is shown on.

A synthetic coil-spring rig record with a known truth, so that anyone can see
what the fit should find. The stroke runs 50 -> 350 -> 50 mm (one loading and
one unloading branch, 151 samples each, as a quasi-static rig would log). The
force is the paper's fitted spring law (Abebe et al., Fig. 2 fit):

    F(x) = 7.8e-7 x^4 - 0.00044 x^3 + 0.081 x^2 - 3.1 x + 60   [N, x in mm]

plus 12 N of friction opposing the stroke direction (higher when loading,
lower when unloading) and Gaussian noise of sigma = 6 N. Seed 20261213.

The friction is deliberately not a polynomial in x: a fit explains the mean
curve and leaves the loading/unloading gap in its residual, which is what
`qcar identify` is for.

It also writes spring_rig_spikes.csv: the same record with a load-cell spike
of +250 N on every 25th sample (12 of 302), the kind of gross outlier a
robust fit (`qcar fit --robust`) is for. The spikes use no random numbers, so
spring_rig.csv is the same with or without them.

Run: python3 experiments/examples/make_spring_example.py  (rewrites both CSVs)
"""
import os
import random

SEED = 20261213
FRICTION_N = 12.0
NOISE_N = 6.0
SAMPLES_PER_BRANCH = 151
SPIKE_N = 250.0
SPIKE_EVERY = 25


def spring_force(x_mm):
    return 7.8e-7 * x_mm**4 - 0.00044 * x_mm**3 + 0.081 * x_mm**2 - 3.1 * x_mm + 60


def main():
    rng = random.Random(SEED)
    here = os.path.dirname(os.path.abspath(__file__))
    rows = []
    t = 0.0
    for direction in (+1, -1):
        for i in range(SAMPLES_PER_BRANCH):
            frac = i / (SAMPLES_PER_BRANCH - 1)
            x = 50 + 300 * frac if direction > 0 else 350 - 300 * frac
            f = spring_force(x) + direction * FRICTION_N + rng.gauss(0, NOISE_N)
            rows.append((t, x, f))
            t += 0.1
    write(os.path.join(here, "spring_rig.csv"), rows, [])
    spikes = [(t, x, f + SPIKE_N if (i + 1) % SPIKE_EVERY == 0 else f) for i, (t, x, f) in enumerate(rows)]
    write(os.path.join(here, "spring_rig_spikes.csv"), spikes,
          ["Load-cell spikes: +%.0f N on every %dth sample (the robust-fit example)." % (SPIKE_N, SPIKE_EVERY)])


def write(path, rows, notes):
    tmp = path + ".tmp"
    with open(tmp, "w") as out:
        out.write("# Synthetic coil-spring rig record made by make_spring_example.py (seed %d).\n" % SEED)
        out.write("# Truth: the paper's quartic spring law + %.0f N friction opposing the stroke + N(0, %.0f N) noise.\n"
                  % (FRICTION_N, NOISE_N))
        for note in notes:
            out.write("# " + note + "\n")
        out.write("# Sign convention: deflection is compression (mm, positive shortening); force is compressive (N).\n")
        out.write("time [s],deflection [mm],force [N]\n")
        for t, x, f in rows:
            out.write("%.1f,%.3f,%.3f\n" % (t, x, f))
    os.replace(tmp, path)

if __name__ == "__main__":
    main()
