"""Master overhead: the orchestrator's cost per macro step over the FMI floor.

Usage: python benchmarks/master_overhead.py [SCENARIO] [--steps N] [--repeat R]

The floor is the same FMUs, loaded the same way, driven by a minimal straight-line loop: the
raw fmi2SetReal / fmi2GetReal / fmi2DoStep calls on pre-built ctypes arrays, in the same
Gauss-Seidel order with the same variables, and the same copies between them. Both are timed
back to back on fresh instances; the figure is the median of the paired ratios.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from orchestrator import prepare, simulate
from orchestrator.fmu import FmuInstance
from orchestrator.master import _Loop


def floor_seconds(system, steps: int) -> float:
    exp = system.experiment
    with tempfile.TemporaryDirectory() as work:
        instances = {n: FmuInstance(c, Path(work), lambda *a: None)
                     for n, c in system.components.items()}
        try:
            for inst in instances.values():
                inst.initialize(exp.start_time, exp.stop_time)
            loop = _Loop(system, instances)
            plan = [(inst.fmu.component, inst._set_real, inst._get_real, port, copies, out)
                    for _, inst, port, copies, out in loop.gs_plan]
            late = [(inst.fmu.component, inst._set_real, port, copies)
                    for _, inst, port, copies in loop.late]
            stepping = [(inst.fmu.component, inst._do_step) for _, inst in loop.stepping]
            h = exp.step
            start = time.perf_counter()
            for k in range(steps):
                for c, set_real, get_real, port, copies, out in plan:
                    if port is not None:
                        for dst, i, src, j in copies:
                            dst[i] = src[j]
                        set_real(c, port.vr, port.n, port.values)
                    get_real(c, out.vr, out.n, out.values)
                for c, set_real, port, copies in late:
                    for dst, i, src, j in copies:
                        dst[i] = src[j]
                    set_real(c, port.vr, port.n, port.values)
                t = k * h
                for c, do_step in stepping:
                    do_step(c, t, h, 1)
            return time.perf_counter() - start
        finally:
            for inst in instances.values():
                inst.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="paper-proposed")
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=11)
    args = parser.parse_args()
    system = prepare(args.scenario, stop_time=args.steps * 1e-3)
    ratios, floors, masters = [], [], []
    for _ in range(args.repeat):
        floor = floor_seconds(system, args.steps)
        master = simulate(system).loop_seconds
        floors.append(floor)
        masters.append(master)
        ratios.append(master / floor)
    f, m = statistics.median(floors), statistics.median(masters)
    print(f"scenario {args.scenario}: {args.steps} steps, median of {args.repeat}")
    print(f"FMI floor (raw calls)   : {f / args.steps * 1e6:6.1f} us/step")
    print(f"hapticfmu master        : {m / args.steps * 1e6:6.1f} us/step")
    print(f"master / floor          : {statistics.median(ratios):6.3f}x (median of paired ratios)")


if __name__ == "__main__":
    main()
