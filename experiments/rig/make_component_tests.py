#!/usr/bin/env python3
"""Synthetic component tests of the rig example's spring, damper and tire
(experiments/rig/run.sh): the laws of tests/rig/rig_generator.h's default
RigTruth, measured as a component lab would, with noise (seed 7).

- spring.csv: quasi-static deflection sweep, 0.05..0.25 m compression
  (deflection in mm), force noise 5 N;
- damper.csv: steady velocities -1..1 m/s (a dyno's constant-velocity
  points, each averaged, so a lag of the force cannot show), noise 10 N;
- tire.csv: quasi-static compression 0..30 mm, noise 20 N.
Each is compression positive, force resisting compression positive.
"""
import sys

import numpy as np

out = sys.argv[1]
rng = np.random.default_rng(7)


def write(name, header, x, y):
    with open("%s/%s" % (out, name), "w") as f:
        f.write(header + "\n")
        for a, b in zip(x, y):
            f.write("%.6f,%.4f\n" % (a, b))


z = np.linspace(0.05, 0.25, 81)
write("spring.csv", "deflection [mm],force [N]", 1e3 * z, 20000 * z + 2.0e6 * z ** 3 + rng.normal(0, 5, z.size))
v = np.linspace(-1, 1, 41)
write("damper.csv", "velocity [m/s],force [N]", v, 1500 * v + 400 * v ** 2 + rng.normal(0, 10, v.size))
e = np.linspace(0.0, 0.03, 61)
write("tire.csv", "deflection [mm],force [N]", 1e3 * e, 200000 * e + 3.0e5 * e ** 2 + rng.normal(0, 20, e.size))
