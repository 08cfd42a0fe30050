"""Real-time factor, memory, start-up, and where a step's microseconds go.

Usage: python benchmarks/scale.py [--long 1000]

- real-time factor: `hapticfmu run paper-proposed` with full recording at two stop times;
  (t2 - t1) / (wall2 - wall1) cancels the start-up;
- memory: peak RSS of the run process and of its recording process, 10 s vs ``--long`` s;
- start-up: `hapticfmu run --stop-time 0.001` with a warm FMU cache, and that no FMU is rebuilt;
- per call: the cost of one fmi2DoStep / fmi2GetReal / fmi2SetReal through pythonfmu, and of
  the same Python methods of our slave called directly, which names the floor.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def cli(*args: str) -> tuple[float, float]:
    """Wall seconds and peak RSS [MB] of one CLI run (GNU time: the run process and the
    recording process it waits for, the larger of the two)."""
    start = time.perf_counter()
    proc = subprocess.run(["/usr/bin/time", "-f", "%M", sys.executable, "-m", "orchestrator.cli",
                           *args], check=True, capture_output=True, text=True)
    wall = time.perf_counter() - start
    return wall, int(proc.stderr.strip().splitlines()[-1]) / 1024


def per_call() -> dict[str, float]:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

    from orchestrator.supply.build import ensure_fmu

    path = str(ensure_fmu("wall"))
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    with tempfile.TemporaryDirectory() as tmp:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, tmp),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="w")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        c, dll = fmu.component, fmu.dll
        ins = (fmi2ValueReference * 2)(vr["x"], vr["v"])
        outs = (fmi2ValueReference * 1)(vr["F"])
        values, out = (fmi2Real * 2)(0.001, 0.01), (fmi2Real * 1)()
        n = 20000
        timings = {}
        for name, call in (("fmi2SetReal (2 values)", lambda: dll.fmi2SetReal(c, ins, 2, values)),
                           ("fmi2GetReal (1 value)", lambda: dll.fmi2GetReal(c, outs, 1, out)),
                           ("fmi2DoStep", None)):
            start = time.perf_counter()
            if call is None:
                for k in range(n):
                    dll.fmi2DoStep(c, k * 1e-3, 1e-3, 1)
            else:
                for _ in range(n):
                    call()
            timings[name] = (time.perf_counter() - start) / n * 1e6
        fmu.terminate()
        fmu.freeInstance()
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fmus"))
    from hapticfmu_wall import HapticWall

    slave = HapticWall(instance_name="direct")
    slave.exit_initialization_mode()
    in_vrs, out_vrs = list(ins), list(outs)
    start = time.perf_counter()
    for k in range(n):
        slave.set_real(in_vrs, [0.001, 0.01])
        slave.get_real(out_vrs)
        slave.do_step(k * 1e-3, 1e-3)
    timings["the slave's set_real + get_real + do_step in Python"] = \
        (time.perf_counter() - start) / n * 1e6
    return timings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--long", type=float, default=1000.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "r.mcap")
        cli("build")
        startup = [cli("run", "--stop-time", "0.001", "-o", out)[0] for _ in range(5)]
        print(f"start-up, warm cache     : {statistics.median(startup):.3f} s "
              f"(median of 5; goal < 1.5 s)")
        t1, t2 = 5.0, 20.0
        w1 = statistics.median(cli("run", "--stop-time", str(t1), "-o", out)[0] for _ in range(3))
        w2 = statistics.median(cli("run", "--stop-time", str(t2), "-o", out)[0] for _ in range(3))
        print(f"real-time factor         : {(t2 - t1) / (w2 - w1):.1f}x, paper-proposed at 1 kHz "
              f"with full recording (marginal, {t1:g} s and {t2:g} s; goal >= 35)")
    for label, stop in (("10 s", 10.0), (f"{args.long:g} s", args.long)):
        with tempfile.TemporaryDirectory() as tmp:
            wall, rss = cli("run", "--stop-time", str(stop), "-o", str(Path(tmp) / "m.mcap"))
            print(f"peak RSS, {label:8s}       : {rss:.1f} MB ({wall:.1f} s wall)")
    print("note: peak RSS is the largest of the run process and its recording process; each "
          "measurement is a fresh process pair")
    for name, us in per_call().items():
        print(f"per call, {name:48s}: {us:5.2f} us")


if __name__ == "__main__":
    main()
