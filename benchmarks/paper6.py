"""Real-time factor of the 6-DOF loop, and the plant's share of a step.

Usage: python benchmarks/paper6.py [--scenario paper6-proposed]

- real-time factor: `hapticfmu run SCENARIO` with full recording at two stop times, marginal
  ((t2 - t1) / (wall2 - wall1), start-up cancels);
- the plant's share: per step, the Stewart–Gough model's own advance + outputs with the C
  kernel the FMU runs (in-process, no FMI) against the closed loop's step without recording,
  measured side by side; and the numpy reference's step, for scale;
- inside the numpy reference: one evaluation of Eq. 2's terms.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hapticfmu.models import plant6_kernel
from hapticfmu.models.plant6 import Plant6DOF, Plant6DOFParams
from orchestrator import prepare, simulate
from orchestrator.supply.build import compile_kernel


def cli_seconds(*args: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], check=True,
                   capture_output=True)
    return time.perf_counter() - start


def plant_step_us(p: Plant6DOF, steps: int) -> float:
    u = [0.1, 0.0, 5.8, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    start = time.perf_counter()
    for k in range(steps):
        p.advance(k * 1e-3, 1e-3, u)
        p.outputs(k * 1e-3, u)
    return (time.perf_counter() - start) / steps * 1e6


def terms_us(p: Plant6DOF, steps: int) -> float:
    q, qd = np.zeros(6), np.full(6, 0.01)
    start = time.perf_counter()
    for _ in range(steps):
        p.device.terms(q, qd)
    return (time.perf_counter() - start) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper6-proposed")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    prepare(args.scenario)  # builds the FMUs if the cache lacks them
    with tempfile.TemporaryDirectory() as tmp:
        library = compile_kernel(plant6_kernel, Path(tmp) / "kernel.so")
        compiled = Plant6DOF(Plant6DOFParams(), kernel=library)
        reference = Plant6DOF(Plant6DOFParams(), kernel=None)
        loop, plant, numpy_plant, terms = [], [], [], []
        for _ in range(args.repeat):
            system = prepare(args.scenario, stop_time=1.0)
            result = simulate(system, [])
            loop.append(result.loop_seconds / result.steps * 1e6)
            plant.append(plant_step_us(compiled, 5000))
            numpy_plant.append(plant_step_us(reference, 300))
            terms.append(terms_us(reference, 300))
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "r.mcap")
        t1, t2 = 1.0, 11.0
        w1 = statistics.median(cli_seconds("run", args.scenario, "--stop-time", str(t1), "-o",
                                           out) for _ in range(args.repeat))
        w2 = statistics.median(cli_seconds("run", args.scenario, "--stop-time", str(t2), "-o",
                                           out) for _ in range(args.repeat))
    loop_us, plant_us = statistics.median(loop), statistics.median(plant)
    print(f"real-time factor   : {(t2 - t1) / (w2 - w1):.2f}x, {args.scenario} at 1 kHz with "
          f"full recording (marginal, {t1:g} s and {t2:g} s; goal >= 25)")
    print(f"closed-loop step   : {loop_us:.0f} us without recording")
    print(f"plant model step   : {plant_us:.1f} us = {plant_us / loop_us:.0%} of the loop step "
          f"(C kernel, RK4: 4 evaluations of Eq. 2's terms)")
    print(f"numpy reference    : {statistics.median(numpy_plant):.0f} us a step, "
          f"{statistics.median(terms):.0f} us a terms() call")


if __name__ == "__main__":
    main()
