"""Sweep throughput on this machine's cores, serially, in local worker processes and on Dask,
measured side by side.

Usage: python benchmarks/sweep_throughput.py [--stop-time S] [--jobs N] [--repeat R]

Serial runs in this (warmed-up) process. Local workers fork from it for the first sweep
(paying the fork and the first touch of the memory they share with it) and are kept for the
next sweeps. The whole command, ``hapticfmu sweep`` in a fresh process, also pays its start-up
(~0.5 s) alone, and imports python-control (~1 s) while the workers compute, which leaves the
analysis of their points to it. A Dask LocalCluster pays for
its start (fresh interpreters importing numpy, scipy, control: ~1.5 s each) on every sweep; a
cluster that is already running (``--scheduler``) pays nothing per sweep. Each figure is the
best of --repeat.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from distributed import LocalCluster

from orchestrator.runner import prepare
from orchestrator.sweep import grid_points, release_instances, run_sweep

AXES = ["wall.K=200:1700:4", "controller.Bc=0,1,2,3"]


def seconds(points, **kwargs) -> float:
    start = time.perf_counter()
    run_sweep("paper-proposed", points, **kwargs)
    return time.perf_counter() - start


def first_sweep(points, stop_time, jobs) -> float:
    release_instances()  # no workers; then this process's instances warmed up again
    run_sweep("paper-proposed", points[:1], stop_time=stop_time)
    return seconds(points, stop_time=stop_time, jobs=jobs)


def command(stop_time, jobs) -> float:
    args = [sys.executable, "-m", "orchestrator.cli", "sweep", "paper-proposed",
            *(a for axis in AXES for a in ("--set-grid", axis)), "--stop-time", str(stop_time),
            "-j", str(jobs)]
    start = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=5.0)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    p16 = grid_points(AXES)
    prepare("paper-proposed")  # FMUs built before timing
    run_sweep("paper-proposed", p16[:1], stop_time=args.stop_time)  # imports, first load
    common = dict(stop_time=args.stop_time)
    best = lambda **kw: min(seconds(p16, **kw, **common) for _ in range(args.repeat))  # noqa: E731
    serial = best(jobs=1) / 16
    first = min(first_sweep(p16, args.stop_time, args.jobs) for _ in range(args.repeat))
    local = best(jobs=args.jobs)
    release_instances()
    command1 = min(command(args.stop_time, 1) for _ in range(args.repeat))
    command_n = min(command(args.stop_time, args.jobs) for _ in range(args.repeat))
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
            (f"{args.jobs} processes, first sweep (workers forked for it)", first,
             16 * serial / first),
            (f"{args.jobs} processes, next sweeps (workers kept)", local, 16 * serial / local),
            (f"whole command -j {args.jobs} vs -j 1 (with start-up)", command_n,
             command1 / command_n),
            ("Dask LocalCluster, one-shot (with its start)", dask16, 16 * serial / dask16),
            ("Dask, cluster already running", running16, 16 * serial / running16)]
    for label, wall, ratio in rows:
        print(f"  {label:58s}: {wall:6.2f} s  {ratio:4.2f}x")


if __name__ == "__main__":
    main()
