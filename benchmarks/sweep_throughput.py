"""Sweep throughput on this machine's cores, serially, in local worker processes and on Dask,
measured side by side.

Usage: python benchmarks/sweep_throughput.py [--stop-time S] [--jobs N]

Serial runs in this (warmed-up) process; local workers fork from it at the start of each
sweep, so they start warm. A Dask LocalCluster pays for its start (fresh interpreters
importing numpy, scipy, control: ~1.5 s each) on every sweep; a cluster that is already
running (``--scheduler``) pays nothing per sweep. Each figure is the best of --repeat, but the
first sweep's, which is measured once.
"""

from __future__ import annotations

import argparse
import os
import time

from distributed import LocalCluster

from orchestrator.runner import prepare
from orchestrator.sweep import grid_points, run_sweep


def seconds(points, **kwargs) -> float:
    start = time.perf_counter()
    run_sweep("paper-proposed", points, **kwargs)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=5.0)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    p16 = grid_points(["wall.K=200:1700:4", "controller.Bc=0,1,2,3"])
    prepare("paper-proposed")  # FMUs built before timing
    run_sweep("paper-proposed", p16[:1], stop_time=args.stop_time)  # imports, first load
    common = dict(stop_time=args.stop_time)
    best = lambda **kw: min(seconds(p16, **kw, **common) for _ in range(args.repeat))  # noqa: E731
    first = seconds(p16, jobs=args.jobs, **common)
    serial = best(jobs=1) / 16
    local = best(jobs=args.jobs)
    dask16 = best(jobs=args.jobs, executor="dask")
    with LocalCluster(n_workers=args.jobs, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        run_sweep("paper-proposed", p16[:args.jobs], stop_time=0.01, executor="dask",
                  scheduler=address)  # the workers import and load once
        running16 = best(executor="dask", scheduler=address)
    print(f"16 points of paper-proposed, {args.stop_time:g} s each, {args.jobs} cores; "
          f"x = points per second over serial's")
    rows = [("serial, this process", 16 * serial, 1.0),
            (f"{args.jobs} processes, first sweep", first, 16 * serial / first),
            (f"{args.jobs} processes, best of the next", local, 16 * serial / local),
            (f"Dask LocalCluster, one-shot (16 points, with its start)", dask16,
             16 * serial / dask16),
            (f"Dask, cluster already running (16 points)", running16, 16 * serial / running16)]
    for label, wall, ratio in rows:
        print(f"  {label:58s}: {wall:6.2f} s  {ratio:4.2f}x")


if __name__ == "__main__":
    main()
