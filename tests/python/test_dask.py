"""experiments/sweeps/dask_sweep.py on a LocalCluster of 2 workers: the merged
result equals the single-process run (the module's and the CLI's) byte for byte."""
import os
import subprocess
import sys

import pytest

import qcar
from conftest import SOURCE, run_qcar

SCRIPT = os.path.join(SOURCE, "experiments", "sweeps", "dask_sweep.py")
SPEC = """{"schema": "qcar.sweep", "version": 1, "vehicle": "light", "extrapolate": "linear",
 "road": "iso8608:class=C,speed=20,seed=5", "t_end": 1, "dt": 0.001,
 "sampling": {"method": "lhs", "samples": 40, "seed": 11},
 "axes": [{"parameter": "damper.rate_scale", "range": [0.3, 3.0], "spacing": "log"},
          {"parameter": "spring.rate_scale", "range": [0.6, 1.6]},
          {"parameter": "road.class", "values": ["B", "C", "D"]}]}
"""


def test_dask_local_cluster_equals_the_single_run(tmp_path):
    pytest.importorskip("distributed")
    spec = tmp_path / "spec.json"
    spec.write_text(SPEC)
    out = tmp_path / "all.csv"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (os.environ.get("PYTHONPATH"),) if p))
    result = subprocess.run([sys.executable, SCRIPT, str(spec), "--out", str(out), "--local", "2", "--shards", "5"],
                            capture_output=True, text=True, timeout=300, env=env, stdin=subprocess.DEVNULL)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "40 runs in 5 shards" in result.stderr
    merged = out.read_text()
    assert merged == qcar.sweep(qcar.SweepSpec.load(spec), progress=False).text
    run_qcar("sweep", spec, "--out", tmp_path / "cli.csv")
    assert merged == (tmp_path / "cli.csv").read_text()
