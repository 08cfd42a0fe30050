"""A stranger's Python host for our FMUs: a process with fmpy and nothing of ours.

``python fmpy_host.py PLAN.json`` runs the plan and prints one JSON line: for each run, the
FMU's name, the SHA-256 of its whole result and its final outputs. A plan is::

    {"fmus": {"name": "path.fmu", ...},
     "mode": "simulate_fmu" | "alive",
     "runs": ["name", ...],          # in this order, in this one process
     "import": ["hapticfmu.models"],  # modules the host imports first (optional)
     "fresh": true}                   # each run alone, in a process of its own (optional)

``simulate_fmu``: each run is ``fmpy.simulate_fmu``, which extracts the FMU into a temporary
folder and deletes it afterwards. ``alive``: every FMU of ``runs`` is instantiated at once,
their extraction folders are deleted once they are initialized, and they are stepped in
lockstep. Every input is driven by a sine of its own, so no output is trivially zero.
``fresh``: each run in a child forked before any FMU is loaded, one after the other (a fresh
process without starting Python and importing fmpy again, ~0.3 s each); the child exits as any
host does, and a status other than 0 fails the plan.
"""

import hashlib
import importlib
import json
import math
import os
import shutil
import sys
import tempfile

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

STOP, STEP = 0.2, 1e-3


def drive(i: int, t: float) -> float:
    return 0.3 + 0.1 * i + 0.05 * math.sin((i + 1) * 7.0 * t)


def inputs_of(md):
    return [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]


def outputs_of(md):
    return [v for v in md.modelVariables if v.causality == "output"]


def summary(name, table):
    data = np.ascontiguousarray(table)
    return {"name": name, "sha256": hashlib.sha256(data.tobytes()).hexdigest(),
            "final": [float(x) for x in data[-1]]}


def simulate(name, path):
    md = read_model_description(path)
    times = np.arange(0.0, STOP + STEP / 2, STEP)
    inputs = inputs_of(md)
    signal = None
    if inputs:
        signal = np.zeros(len(times), dtype=[("time", float)] + [(v.name, float)
                                                                  for v in inputs])
        signal["time"] = times
        for i, v in enumerate(inputs):
            signal[v.name] = [drive(i, t) for t in times]
    result = simulate_fmu(path, stop_time=STOP, output_interval=STEP, input=signal,
                          output=[v.name for v in outputs_of(md)], model_description=md)
    return summary(name, np.array([list(row)[1:] for row in result]))


def alive(plan):
    opened = []
    for name in plan["runs"]:
        path = plan["fmus"][name]
        md = read_model_description(path)
        folder = extract(path, unzipdir=tempfile.mkdtemp(prefix="fmpy-host-"))
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, instanceName=name,
                        modelIdentifier=md.coSimulation.modelIdentifier)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        opened.append((name, fmu, folder, [v.valueReference for v in inputs_of(md)],
                       [v.valueReference for v in outputs_of(md)], []))
    for _, _, folder, *_ in opened:
        shutil.rmtree(folder)  # nothing may be read from disk after initialization
    for k in range(round(STOP / STEP) + 1):
        t = k * STEP
        for _, fmu, _, in_vrs, out_vrs, rows in opened:
            if in_vrs:
                fmu.setReal(in_vrs, [drive(i, t) for i in range(len(in_vrs))])
            rows.append(fmu.getReal(out_vrs))
        for _, fmu, *_ in opened:
            fmu.doStep(t, STEP)
    results = [summary(name, np.array(rows)) for name, _, _, _, _, rows in opened]
    for _, fmu, *_ in opened:
        fmu.terminate()
        fmu.freeInstance()
    return results


def run(plan):
    if plan["mode"] == "alive":
        return alive(plan)
    return [simulate(name, plan["fmus"][name]) for name in plan["runs"]]


def each_in_a_fresh_process(plan):
    results = []
    for name in plan["runs"]:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: its one run, answered through the pipe, then a normal exit
            os.close(read)
            with os.fdopen(write, "w") as answer:
                json.dump(run({**plan, "runs": [name]}), answer)
            sys.exit(0)
        os.close(write)
        with os.fdopen(read) as answer:
            text = answer.read()
        status = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
        if status != 0:
            raise SystemExit(f"{name}: its process ended with status {status}")
        results += json.loads(text)
    return results


def main() -> None:
    with open(sys.argv[1]) as file:
        plan = json.load(file)
    imported = {name: getattr(importlib.import_module(name), "__file__", None)
                for name in plan.get("import", [])}
    results = each_in_a_fresh_process(plan) if plan.get("fresh") else run(plan)
    print(json.dumps({"results": results, "imported": imported}), flush=True)


if __name__ == "__main__":
    main()
