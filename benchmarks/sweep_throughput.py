"""Sweep throughput on this machine's cores: 16 points serially, in local worker processes and
on a Dask LocalCluster, measured side by side.

Usage: python benchmarks/sweep_throughput.py [--stop-time S] [--jobs N]
"""

from __future__ import annotations

import argparse
import os
import time

from orchestrator.runner import prepare
from orchestrator.sweep import grid_points, run_sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=5.0)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    args = parser.parse_args()
    points = grid_points(["wall.K=200:1700:4", "controller.Bc=0,1,2,3"])
    prepare("paper-proposed")  # FMUs built before timing
    seconds = {}
    for label, kwargs in (("serial", dict(jobs=1)),
                          (f"{args.jobs} processes", dict(jobs=args.jobs)),
                          (f"dask LocalCluster, {args.jobs} workers",
                           dict(jobs=args.jobs, executor="dask"))):
        start = time.perf_counter()
        run_sweep("paper-proposed", points, stop_time=args.stop_time, **kwargs)
        seconds[label] = time.perf_counter() - start
    serial = seconds["serial"]
    print(f"16 points of paper-proposed, {args.stop_time:g} s each")
    for label, s in seconds.items():
        print(f"{label:32s}: {s:6.2f} s = {serial / s:4.2f}x the serial throughput")


if __name__ == "__main__":
    main()
