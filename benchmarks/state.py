"""FMU state: the size of each FMU's serialized state, what getting, setting and
(de)serializing one costs, and what a sweep saves by continuing from a saved transient.

Usage: python benchmarks/state.py [--repeat R] [--transient S] [--after S] [--jobs N]

Per FMU, after 300 steps of random inputs: the raw fmi2 calls through ctypes (no fmpy
wrapper), the median of R x 200 calls each: fmi2GetFMUstate + fmi2FreeFMUstate,
fmi2SetFMUstate, fmi2SerializeFMUstate (of a size asked first), fmi2DeSerializeFMUstate +
fmi2FreeFMUstate. Then 16 points of paper-proposed (wall.K x controller.Bc), each run from 0
to TRANSIENT + AFTER seconds, against the same 16 continuing one state saved at TRANSIENT
(``hapticfmu sweep --from-state``), timed in alternating pairs; the figure is the median of
the pairs' ratios.
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestrator import prepare, simulate
from orchestrator.run_io.run_state import save_at
from orchestrator.studies.sweep import SweepJob, grid_points, release_instances, run_sweep
from orchestrator.supply.build import BUILTIN_FMUS, ensure_fmu

AXES = ["wall.K=200:1700:4", "controller.Bc=0,1,2,3"]


def _instance(key: str, where: Path) -> FMU2Slave:
    path = ensure_fmu(key)
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), where),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=key)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    rng = np.random.default_rng(1)
    for k in range(300):
        if inputs:
            fmu.setReal(inputs, list(0.1 * rng.normal(size=len(inputs))))
        fmu.doStep(k * 1e-3, 1e-3)
    return fmu


def _us(call, repeat: int, n: int = 200) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(n):
            call()
        times.append((time.perf_counter() - start) / n * 1e6)
    return statistics.median(times)


def _costs(fmu: FMU2Slave, repeat: int) -> tuple[int, list[float]]:
    """The state's size, and the four calls' costs [us]."""
    c, state = fmu.component, ctypes.c_void_p()
    fmu.fmi2GetFMUstate(c, ctypes.byref(state))
    size = ctypes.c_size_t()
    fmu.fmi2SerializedFMUstateSize(c, state, ctypes.byref(size))
    buffer = (ctypes.c_char * size.value)()
    other = ctypes.c_void_p()

    def get_free():
        s = ctypes.c_void_p()
        fmu.fmi2GetFMUstate(c, ctypes.byref(s))
        fmu.fmi2FreeFMUstate(c, ctypes.byref(s))

    def serialize():
        fmu.fmi2SerializedFMUstateSize(c, state, ctypes.byref(size))
        fmu.fmi2SerializeFMUstate(c, state, buffer, size)

    def deserialize_free():
        fmu.fmi2DeSerializeFMUstate(c, buffer, size, ctypes.byref(other))
        fmu.fmi2FreeFMUstate(c, ctypes.byref(other))

    serialize()
    row = [_us(get_free, repeat), _us(lambda: fmu.fmi2SetFMUstate(c, state), repeat),
           _us(serialize, repeat), _us(deserialize_free, repeat)]
    fmu.fmi2FreeFMUstate(c, ctypes.byref(state))
    return size.value, row


def fmu_costs(repeat: int) -> None:
    print(f"{'FMU':12s} {'bytes':>6s} {'get+free':>9s} {'set':>7s} {'serialize':>10s} "
          f"{'deserialize+free':>17s}  (us per call)")
    with tempfile.TemporaryDirectory() as tmp:
        for key in BUILTIN_FMUS:
            fmu = _instance(key, Path(tmp) / key)
            size, row = _costs(fmu, repeat)
            print(f"{key:12s} {size:6d} " + " ".join(
                f"{v:{w}.1f}" for v, w in zip(row, (9, 7, 10, 17))))
            fmu.terminate()
            fmu.freeInstance()


def sweep_saving(transient: float, after: float, jobs: int, repeat: int) -> None:
    stop = transient + after
    points = grid_points(AXES)
    with tempfile.TemporaryDirectory() as tmp:
        state = Path(tmp) / "transient.hfstate"
        system = prepare("paper-proposed", stop_time=transient)
        simulate(system, save=save_at(system, transient, state))
        full = SweepJob("paper-proposed", stop_time=stop)
        continued = SweepJob("paper-proposed", stop_time=stop, from_state=str(state))
        for job in (full, continued):  # imports, first loads
            run_sweep(job, points[:1])

        def seconds(job: SweepJob) -> float:
            start = time.perf_counter()
            run_sweep(job, points, jobs=jobs)
            return time.perf_counter() - start

        pairs = [(seconds(full), seconds(continued)) for _ in range(repeat)]
    release_instances()
    ratios = [a / b for a, b in pairs]
    print(f"sweep of 16 points to {stop:g} s, -j {jobs}: from the start "
          f"{statistics.median(a for a, _ in pairs):.2f} s, continuing a state saved at "
          f"{transient:g} s {statistics.median(b for _, b in pairs):.2f} s: "
          f"{statistics.median(ratios):.2f}x ({min(ratios):.2f}-{max(ratios):.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--transient", type=float, default=4.0)
    parser.add_argument("--after", type=float, default=1.0)
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args()
    fmu_costs(args.repeat)
    sweep_saving(args.transient, args.after, args.jobs, args.repeat)


if __name__ == "__main__":
    main()
