"""How a sweep scales: the same 8 runs of 30 s on 1 and on 2 local Dask workers.

    python benchmarks/sweep_scaling.py [--runs 8] [--stop-time 30] [--repeat 1] [--system SSP]

Each measurement starts a LocalCluster (single-threaded worker processes), then times
one call of orchestrator.sweep.sweep with that client: planning, shipping the system
file, all runs, writing the tables; the cluster's start is reported apart.  The points
are a grid over controller.Ac1, so no run is reused.  With --repeat the best time per
worker count is used (the order alternates 1, 2, 1, 2, ...).  Prints the ratio
(1-worker time / 2-worker time); the goal is at least 1.7 on a 2-core machine.  The
load average is printed first: other processes on the machine distort the ratio.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import tempfile
import time
from pathlib import Path


def measure(system: Path, workers: int, runs: int, stop_time: float, out: Path) -> tuple[float, float, float]:
    """(sweep time, cluster start time, sum of the runs' wall times) in s."""
    from dask.distributed import Client, LocalCluster

    from orchestrator.tora.sweep import sweep

    began = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    client = Client(cluster)
    started = time.perf_counter() - began
    try:
        began = time.perf_counter()
        result = sweep(system, grid={"controller.Ac1": f"-2:-0.25:{runs}"}, stop_time=stop_time, out=out,
                       client=client)
        elapsed = time.perf_counter() - began
    finally:
        client.close()
        cluster.close()
    if result.failed or result.executed != runs:
        raise SystemExit(f"unexpected sweep result: {result.executed} run, {result.failed} failed")
    return elapsed, started, float(result.frame["wall_time"].sum())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--stop-time", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--system", type=Path, help="SSP file (default: a fresh build in a temporary folder)")
    args = parser.parse_args(argv)
    logging.getLogger("distributed").setLevel(logging.WARNING)
    load = os.getloadavg()
    print(f"cores {os.cpu_count()}, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    best: dict[int, float] = {}
    with tempfile.TemporaryDirectory(prefix="tora-sweep-bench-") as folder:
        folder = Path(folder)
        if args.system is not None:
            system = args.system
        else:
            from orchestrator.tora.system import build_default_system

            system = build_default_system(folder / "build")
        for repeat in range(args.repeat):
            for workers in (1, 2):
                elapsed, started, run_sum = measure(system, workers, args.runs, args.stop_time,
                                                    folder / f"out-{workers}-{repeat}")
                best[workers] = min(best.get(workers, float("inf")), elapsed)
                print(f"{workers} worker(s): {args.runs} runs of {args.stop_time:g} s in {elapsed:.2f} s "
                      f"(cluster start {started:.2f} s, runs' own wall times add up to {run_sum:.2f} s)")
    ratio = best[1] / best[2]
    print(f"ratio 1 worker / 2 workers: {ratio:.2f}x (goal >= 1.7x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
