"""Drive every FMU of a folder through fmpy's FMU2Slave with given inputs; record its outputs.

    python fmu_drive.py FMU_DIR INPUTS.json OUT.json

INPUTS.json: {"step": h [s], "steps": n, "inputs": {"<file>.fmu": {"<input>": [n values]}},
"parameters": {"<file>.fmu": {"<parameter>": value}}}. Each FMU is instantiated with its
start values and those parameters, initialized at t = 0, and stepped n times;
before step k every Real input is set to its k-th value, after it every Real output is read.
OUT.json: {"host": {...}, "fmus": {"<file>.fmu": {"outputs": [names], "rows": [[values]]}
or {"error": "..."}}}. Floats go through JSON by repr, so they arrive bit for bit.

tools/old_linux.py runs this same file on this machine and inside a Debian 11 root. It needs
only fmpy and the standard library, and runs on Python 3.9 (no 3.10+ syntax).
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import traceback
from pathlib import Path

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def _set(slave: FMU2Slave, md, values: dict) -> None:
    by_name = {v.name: v for v in md.modelVariables}
    for name, value in values.items():
        var = by_name[name]
        setter = {"Real": slave.setReal, "Integer": slave.setInteger,
                  "Boolean": slave.setBoolean}[var.type]
        setter([var.valueReference], [value])


def drive(fmu: Path, inputs: dict, parameters: dict, step: float, steps: int) -> dict:
    md = read_model_description(str(fmu))
    reals = [v for v in md.modelVariables if v.type == "Real"]
    ins = [v for v in reals if v.causality == "input"]
    outs = [v for v in reals if v.causality == "output"]
    missing = sorted(set(inputs) ^ {v.name for v in ins})
    if missing:
        return {"error": f"inputs given and declared differ: {', '.join(missing)}"}
    where, cwd = extract(str(fmu)), os.getcwd()
    try:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=where,
                          modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=fmu.stem)
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        _set(slave, md, parameters)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        in_refs = [v.valueReference for v in ins]
        out_refs = [v.valueReference for v in outs]
        rows = [slave.getReal(out_refs)]
        for k in range(steps):
            if in_refs:
                slave.setReal(in_refs, [inputs[v.name][k] for v in ins])
            slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            rows.append(slave.getReal(out_refs))
        slave.terminate()
        slave.freeInstance()
        return {"outputs": [v.name for v in outs], "rows": rows}
    finally:  # fmpy may leave the cwd in the extraction when loading fails
        os.chdir(cwd)
        shutil.rmtree(where, ignore_errors=True)


def host() -> dict:
    libc, version = platform.libc_ver()
    return {"python": platform.python_version(), "fmpy": fmpy.__version__,
            "libc": f"{libc} {version}", "system": platform.platform()}


def main(argv: list) -> int:
    folder, spec_path, out_path = Path(argv[0]), Path(argv[1]), Path(argv[2])
    spec = json.loads(spec_path.read_text())
    results = {}
    for name, inputs in sorted(spec["inputs"].items()):
        try:
            results[name] = drive(folder / name, inputs, spec["parameters"].get(name, {}),
                                  spec["step"], spec["steps"])
        except Exception as exc:  # noqa: BLE001 - any failure is this FMU's result
            last = traceback.format_exception_only(type(exc), exc)[-1].strip()
            results[name] = {"error": " ".join(last.split())}
    out_path.write_text(json.dumps({"host": host(), "fmus": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
