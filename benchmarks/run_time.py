"""How long `hapticfmu run` takes, and how much of it is the closed loop and the recording.

Usage: python benchmarks/run_time.py [--repeat N]

Prints medians over N repetitions, measured side by side in one process so the ratios hold on a
noisy shared machine: the whole CLI command (a subprocess, warm FMU cache), the closed loop of
the default scenario without observers, and with the MCAP recorder.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from orchestrator import McapRecorder, prepare, simulate


def cli_seconds(workdir: Path) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "-o",
                    str(workdir / "cli.mcap")], check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    system = prepare(None)  # builds the FMUs if the cache lacks them
    steps = round((system.experiment.stop_time - system.experiment.start_time)
                  / system.experiment.step)
    bare, recorded, cli = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmpdir = Path(tmp)
        for _ in range(args.repeat):
            bare.append(simulate(system).loop_seconds)
            recorded.append(simulate(system, [McapRecorder(tmpdir / "r.mcap")]).loop_seconds)
            cli.append(cli_seconds(tmpdir))
    b, r, c = (statistics.median(x) for x in (bare, recorded, cli))
    sim = system.experiment.stop_time - system.experiment.start_time
    print(f"scenario {system.scenario.name}: {steps} steps, median of {args.repeat}")
    print(f"hapticfmu run (CLI, warm cache) : {c:7.3f} s wall")
    print(f"closed loop, no recording      : {b:7.3f} s = {b / steps * 1e6:6.1f} us/step "
          f"= {sim / b:5.1f}x real time")
    print(f"closed loop, MCAP recording    : {r:7.3f} s = {r / steps * 1e6:6.1f} us/step "
          f"= {sim / r:5.1f}x real time")
    print(f"recording overhead             : {r / b - 1:7.1%} of the closed loop")


if __name__ == "__main__":
    main()
