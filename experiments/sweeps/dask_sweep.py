#!/usr/bin/env python3
"""Runs a qcar sweep as shards on a Dask cluster and merges them.

    python3 experiments/sweeps/dask_sweep.py SPEC.json --out ALL.csv [--shards N]
        [--threads-per-shard T] (--local WORKERS | --scheduler ADDRESS | --slurm JOBS) [--force]

Each shard i of N is one task: qcar.sweep(spec, shard=(i, N)) on a worker,
the same engine and the same rows as `qcar sweep SPEC --shard i/N`. The
shards' result files come back to this process and are joined by the merge
code of `qcar sweep merge` (qcar.merge_sweep_shards: one sweep, no shard or
run twice, none missing), so ALL.csv is byte for byte the file a single
`qcar sweep SPEC --out ALL.csv` writes. The spec travels as its text and
file name (qcar.SweepSpec); files it names (a vehicle, model files, a road
file) must be readable at the same path on the workers (a shared file
system, as on any cluster).

Clusters:
  --local W          a LocalCluster of W worker processes on this machine
  --scheduler ADDR   an existing cluster: `dask scheduler` on one host,
                     `dask worker ADDR` on the others (tcp://host:8786)
  --slurm J          J Slurm jobs through dask-jobqueue (SLURMCluster; not a
                     Debian package: pip install dask-jobqueue), each one
                     worker with --threads-per-shard cores; --slurm-queue,
                     --slurm-walltime, --slurm-memory set the job's partition,
                     time and memory

Needs Debian's python3-distributed and the qcar module (PYTHONPATH=build/python,
or an installed qcar) on this machine and on every worker.
"""
import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BUILD_PACKAGE = os.path.join(HERE, "..", "..", "build", "python")
if os.path.isdir(BUILD_PACKAGE):
    sys.path.append(BUILD_PACKAGE)  # a source checkout's build, after anything on PYTHONPATH
import qcar  # noqa: E402


def run_shard(spec, index, count, threads):
    """One task: shard index/count of the sweep; returns its result file's text."""
    import qcar as worker_qcar
    result = worker_qcar.sweep(spec, shard=(index, count), threads=threads, progress=False)
    return f"shard {index}/{count}", result.text


def cluster_from(args):
    """(cluster, client): a new cluster for --local/--slurm, or a client of --scheduler."""
    from distributed import Client
    if args.scheduler:
        return None, Client(args.scheduler)
    if args.slurm:
        from dask_jobqueue import SLURMCluster
        cluster = SLURMCluster(cores=args.threads_per_shard, processes=1, memory=args.slurm_memory,
                               queue=args.slurm_queue, walltime=args.slurm_walltime)
        cluster.scale(jobs=args.slurm)
        return cluster, Client(cluster)
    from distributed import LocalCluster
    # The worker processes import qcar from where this process found it.
    package_dir = os.path.dirname(os.path.dirname(os.path.abspath(qcar.__file__)))
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (package_dir, os.environ.get("PYTHONPATH")) if p)
    cluster = LocalCluster(n_workers=args.local, threads_per_worker=args.threads_per_shard, processes=True,
                           dashboard_address=None)
    return cluster, Client(cluster)


def sweep_on_cluster(client, spec, shards, threads_per_shard):
    """Runs every shard on the cluster and returns the merged result file's text."""
    futures = [client.submit(run_shard, spec, i, shards, threads_per_shard, pure=False) for i in range(shards)]
    files = client.gather(futures)
    return qcar.merge_sweep_shards(files, out="merged")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", help="sweep specification (JSON, schema qcar.sweep)")
    p.add_argument("--out", required=True, help="merged results CSV")
    p.add_argument("--shards", type=int, default=0, help="number of shards (default: 4 per worker)")
    p.add_argument("--threads-per-shard", type=int, default=1, help="worker threads each shard runs with")
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--local", type=int, metavar="WORKERS", help="a LocalCluster with this many workers")
    where.add_argument("--scheduler", metavar="ADDRESS", help="the scheduler of a running cluster")
    where.add_argument("--slurm", type=int, metavar="JOBS", help="Slurm jobs through dask-jobqueue")
    p.add_argument("--slurm-queue", default=None)
    p.add_argument("--slurm-walltime", default="01:00:00")
    p.add_argument("--slurm-memory", default="4GB")
    p.add_argument("--force", action="store_true", help="replace a read-only --out")
    args = p.parse_args(argv)
    if args.shards < 0 or args.threads_per_shard < 1:
        p.error("--shards must be >= 0 and --threads-per-shard >= 1")

    spec = qcar.SweepSpec.load(args.spec)  # read (and checked) here, sent to the workers as text
    runs = spec.info()["runs"]
    cluster, client = cluster_from(args)
    try:
        workers = max(1, len(client.scheduler_info()["workers"]))
        shards = min(args.shards or 4 * workers, runs)
        text = sweep_on_cluster(client, spec, max(1, shards), args.threads_per_shard)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    qcar.write_output(args.out, text, force=args.force)
    print(f"dask_sweep: {runs} runs in {shards} shards -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
