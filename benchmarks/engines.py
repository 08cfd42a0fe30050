"""Against another engine: libcosim running our exported SSP vs `hapticfmu run` with recording.

Usage: python benchmarks/engines.py [SCENARIO] [--stop-time S] [--repeat R]

Both sides run the same FMUs from the same SSP archive, side by side in one run, each in its
own process, alternating:

- libcosim (libcosimpy, `CosimExecution.from_ssp_file`, its fixed-step algorithm) with no
  observer but a last-value one, timed from loading the archive to the end of the simulation;
- `hapticfmu run SYSTEM.ssp` with full recording to MCAP, timed as the whole command (process
  start-up, FMU extraction and the finalized file included).

Printed: the median wall times and their ratio (ours / theirs; goal <= 0.5).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RUNNER = Path(__file__).resolve().parents[1] / "tests" / "interop" / "run_libcosim.py"


def libcosim_seconds(ssp: Path, stop: float) -> float:
    proc = subprocess.run([sys.executable, str(RUNNER), str(ssp), str(stop)],
                          capture_output=True, text=True, check=True)
    return float(next(ln for ln in proc.stdout.splitlines() if ln.startswith("WALL "))[5:])


def ours_seconds(ssp: Path, stop: float, out: Path) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(ssp), "--stop-time",
                    str(stop), "-o", str(out)], check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="paper-proposed")
    parser.add_argument("--stop-time", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ssp = Path(tmp) / "system.ssp"
        subprocess.run([sys.executable, "-m", "orchestrator.cli", "export-ssp", args.scenario,
                        "-o", str(ssp)], check=True, capture_output=True)
        theirs, ours = [], []
        for _ in range(args.repeat):
            theirs.append(libcosim_seconds(ssp, args.stop_time))
            ours.append(ours_seconds(ssp, args.stop_time, Path(tmp) / "run.mcap"))
    t, o = statistics.median(theirs), statistics.median(ours)
    print(f"{args.scenario}, {args.stop_time:g} s at the scenario's step:")
    print(f"  libcosim, no recording    : {t:.3f} s (load + simulate)")
    print(f"  hapticfmu run, recording  : {o:.3f} s (whole command)")
    print(f"  ours / theirs             : {o / t:.2f} (goal <= 0.5)")


if __name__ == "__main__":
    main()
