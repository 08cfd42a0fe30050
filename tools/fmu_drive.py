"""Drive every FMU of a folder through fmpy (FMU2Slave or FMU3Slave) with given inputs; record
its outputs.

    python fmu_drive.py FMU_DIR INPUTS.json OUT.json

INPUTS.json: {"step": h [s], "steps": n, "inputs": {"<path>.fmu": {"<input>": [n values]}},
"parameters": {"<file>.fmu": {"<parameter>": value}}} (paths relative to FMU_DIR; parameters
by file name). Each FMU, FMI 2.0 or 3.0 by its model description, is instantiated with its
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

REAL = ("Real", "Float64")


SETTERS = {"Real": "setReal", "Integer": "setInteger", "Boolean": "setBoolean",
           "Float64": "setFloat64", "Int32": "setInt32"}


def _set(slave, md, values: dict) -> None:
    by_name = {v.name: v for v in md.modelVariables}
    for name, value in values.items():
        var = by_name[name]
        getattr(slave, SETTERS[var.type])([var.valueReference], [value])


def _start(fmu: Path, md, where: str, parameters: dict):
    """The instance, initialized at t = 0 with ``parameters``, and its (get, set) of Reals."""
    if md.fmiVersion.startswith("3"):
        from fmpy.fmi3 import FMU3Slave

        # fmpy before 0.3.22 (Debian 11's pip gives 0.3.21) keeps the token as ``guid``
        token = getattr(md, "instantiationToken", None) or md.guid
        slave = FMU3Slave(guid=token, unzipDirectory=where,
                          modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=fmu.stem)
        slave.instantiate()
        _set(slave, md, parameters)
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        return slave, slave.getFloat64, slave.setFloat64
    slave = FMU2Slave(guid=md.guid, unzipDirectory=where,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=fmu.stem)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    _set(slave, md, parameters)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, slave.getReal, slave.setReal


def drive(fmu: Path, inputs: dict, parameters: dict, step: float, steps: int) -> dict:
    md = read_model_description(str(fmu))
    reals = [v for v in md.modelVariables if v.type in REAL]
    ins = [v for v in reals if v.causality == "input"]
    outs = [v for v in reals if v.causality == "output"]
    missing = sorted(set(inputs) ^ {v.name for v in ins})
    if missing:
        return {"error": f"inputs given and declared differ: {', '.join(missing)}"}
    where, cwd = extract(str(fmu)), os.getcwd()
    try:
        slave, get, put = _start(fmu, md, where, parameters)
        in_refs = [v.valueReference for v in ins]
        out_refs = [v.valueReference for v in outs]
        rows = [get(out_refs)]
        for k in range(steps):
            if in_refs:
                put(in_refs, [inputs[v.name][k] for v in ins])
            slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
            rows.append(get(out_refs))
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
            results[name] = drive(folder / name, inputs,
                                  spec["parameters"].get(Path(name).name, {}),
                                  spec["step"], spec["steps"])
        except Exception as exc:  # noqa: BLE001 - any failure is this FMU's result
            last = traceback.format_exception_only(type(exc), exc)[-1].strip()
            results[name] = {"error": " ".join(last.split())}
    out_path.write_text(json.dumps({"host": host(), "fmus": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
