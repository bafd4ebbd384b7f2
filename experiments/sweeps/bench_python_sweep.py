#!/usr/bin/env python3
"""What a sweep costs from Python against the command line (issue 14: at most 5 % more).

    PYTHONPATH=build/python python3 experiments/sweeps/bench_python_sweep.py [--qcar build/qcar]
        [--side 100] [--t-end 10] [--threads 2] [--repetitions 3]

Runs one sweep of side x side runs (default 10^4: damper rate scale x spring
rate scale, the light car over a sine road, dt 1 ms) through `qcar sweep SPEC
--out FILE` (a process: start, spec, runs, checkpoint, the finished file)
and through qcar.sweep(spec) in this process (the runs, the columns and the
file's text), interleaved, `repetitions` times each, wall clock. Prints the
medians, the min-max spread and the overhead of the module, and checks that
both wrote the same bytes.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
import qcar  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--qcar", default=os.path.join(ROOT, "build", "qcar"))
    p.add_argument("--side", type=int, default=100)
    p.add_argument("--t-end", type=float, default=10.0)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--repetitions", type=int, default=3)
    a = p.parse_args()

    spec = {"schema": "qcar.sweep", "version": 1, "vehicle": "light", "road": "sine:amplitude=0.02,frequency=1.5",
            "t_end": a.t_end, "dt": 0.001, "extrapolate": "linear", "sampling": {"method": "grid"},
            "axes": [{"parameter": "damper.rate_scale", "range": [0.3, 3.0], "count": a.side, "spacing": "log"},
                     {"parameter": "spring.rate_scale", "range": [0.6, 1.6], "count": a.side}]}
    work = tempfile.mkdtemp(prefix="qcar-bench-")
    path = os.path.join(work, "spec.json")
    with open(path, "w") as f:
        f.write(qcar.SweepSpec(spec).text)
    loaded = qcar.SweepSpec.load(path)
    runs = loaded.info()["runs"]
    cli_times, module_times = [], []
    for k in range(a.repetitions):
        out = os.path.join(work, f"cli-{k}.csv")
        start = time.perf_counter()
        subprocess.run([a.qcar, "sweep", path, "--out", out, "--threads", str(a.threads)], check=True,
                       stdin=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        cli_times.append(time.perf_counter() - start)
        start = time.perf_counter()
        result = qcar.sweep(loaded, threads=a.threads or None, progress=False)
        module_times.append(time.perf_counter() - start)
        with open(out) as f:
            if f.read() != result.text:
                sys.exit("bench_python_sweep: the module's rows differ from the CLI's")
    cli, module = statistics.median(cli_times), statistics.median(module_times)
    steps = runs * round(a.t_end / 0.001)
    report = {"runs": runs, "member_steps": steps, "threads": a.threads or os.cpu_count(),
              "cli_s": cli, "module_s": module, "cli_spread_s": [min(cli_times), max(cli_times)],
              "module_spread_s": [min(module_times), max(module_times)],
              "module_overhead_percent": 100 * (module - cli) / cli, "load_average": os.getloadavg()}
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
