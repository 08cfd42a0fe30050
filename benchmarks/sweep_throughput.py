"""Sweep throughput on this machine's cores, serially, in local worker processes and on Dask,
measured side by side.

Usage: python benchmarks/sweep_throughput.py [--stop-time S] [--jobs N] [--repeat R]

Serial runs in this (warmed-up) process. Local workers fork from it for the first sweep
(paying the fork and the first touch of the memory they share with it) and are kept for the
next sweeps. The whole command, ``hapticfmu sweep`` in a fresh process, also pays its start-up
(~0.5 s) alone, and imports the points' analysis (numpy and scipy, ~0.5 s) while the workers
compute, which leaves the analysis of their points to it. A Dask LocalCluster pays for
its start (fresh interpreters importing numpy and scipy) on every sweep; a
cluster that is already running (``--scheduler``) pays nothing per sweep. Serial and parallel
sweeps are timed in alternating pairs; each figure is the median of the pairs' ratios.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

from distributed import LocalCluster

from orchestrator.runner import prepare
from orchestrator.studies.sweep import SweepJob, grid_points, release_instances, run_sweep

AXES = ["wall.K=200:1700:4", "controller.Bc=0,1,2,3"]


def seconds(points, stop_time=None, **kwargs) -> float:
    start = time.perf_counter()
    run_sweep(SweepJob("paper-proposed", stop_time=stop_time), points, **kwargs)
    return time.perf_counter() - start


def first_sweep(points, stop_time, jobs) -> float:
    release_instances()  # no workers; then this process's instances warmed up again
    run_sweep(SweepJob("paper-proposed", stop_time=stop_time), points[:1])
    return seconds(points, stop_time=stop_time, jobs=jobs)


def command(stop_time, jobs) -> float:
    args = [sys.executable, "-m", "orchestrator.cli", "sweep", "paper-proposed",
            *(a for axis in AXES for a in ("--set-grid", axis)), "--stop-time", str(stop_time),
            "-j", str(jobs)]
    start = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True)
    return time.perf_counter() - start


def paired(serial, parallel, repeat) -> tuple[list[float], float]:
    """Serial and parallel timed alternately: the ratio of each pair (the host's speed
    drifts over minutes, less within a pair), and the median parallel time."""
    ratios, times = [], []
    for _ in range(repeat):
        s, p = serial(), parallel()
        ratios.append(s / p)
        times.append(p)
    return ratios, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=5.0)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    p16 = grid_points(AXES)
    prepare("paper-proposed")  # FMUs built before timing
    run_sweep(SweepJob("paper-proposed", stop_time=args.stop_time), p16[:1])  # imports, first load
    common = dict(stop_time=args.stop_time)
    serial = lambda: seconds(p16, jobs=1, **common)  # noqa: E731
    rows = {
        f"{args.jobs} processes, first sweep (workers forked for it)": paired(
            serial, lambda: first_sweep(p16, args.stop_time, args.jobs), args.repeat),
        f"{args.jobs} processes, next sweeps (workers kept)": paired(
            serial, lambda: seconds(p16, jobs=args.jobs, **common), args.repeat),
    }
    release_instances()
    rows[f"whole command -j {args.jobs} vs -j 1 (with start-up)"] = paired(
        lambda: command(args.stop_time, 1), lambda: command(args.stop_time, args.jobs),
        max(3, args.repeat // 2))
    rows["Dask LocalCluster, one-shot (with its start)"] = paired(
        serial, lambda: seconds(p16, jobs=args.jobs, executor="dask", **common), 3)
    with LocalCluster(n_workers=args.jobs, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        # the workers import and load once
        run_sweep(SweepJob("paper-proposed", stop_time=0.01), p16[:args.jobs],
                  executor="dask", scheduler=address)
        rows["Dask, cluster already running"] = paired(
            serial, lambda: seconds(p16, executor="dask", scheduler=address, **common), 3)
    print(f"16 points of paper-proposed, {args.stop_time:g} s each, {args.jobs} cores; "
          f"x = points per second over serial's, median (range) of serial/parallel pairs")
    for label, (ratios, wall) in rows.items():
        print(f"  {label:58s}: {wall:6.2f} s  {statistics.median(ratios):4.2f}x "
              f"({min(ratios):.2f}-{max(ratios):.2f})")


if __name__ == "__main__":
    main()
