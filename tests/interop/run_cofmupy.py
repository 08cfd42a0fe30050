"""Run an SSP archive's FMUs in CoFmuPy (pip cofmupy): ``python run_cofmupy.py SYSTEM.ssp
STOP_S STEP_S [iterative]``.

Prints one line ``RESULT {"time": [...], "component.output": [...], ..., "restores": N}``:
CoFmuPy's rows (its row k is the end of its step k), and how many times it set a state. The
FMUs are the archive's own copies, which start from the scenario's values, so nothing is set
by hand (CoFmuPy's ``initialization`` sets every value with fmi2SetReal, which our Integer
and Boolean parameters refuse). With ``iterative`` CoFmuPy's Jacobi iterates every step
(fmi2GetFMUstate once, fmi2SetFMUstate before each iteration after the first) until the
loop's inputs change by less than 1e-3, at most 10 times.
"""

import json
import os
import sys
import tempfile
import zipfile

from cofmupy import Coordinator
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd

RESTORES = [0]  # fmi2SetFMUstate calls: the iterations that went back to a saved state


def _counted_set_state(fmu, state):
    RESTORES[0] += 1
    fmu.setFMUstate(state)


FMU2Slave.setFMUState = _counted_set_state  # what CoFmuPy calls (fmpy's FMI 3 name)


def config(ssp: str, folder: str, iterative: bool) -> dict:
    system = read_ssd(ssp).system
    fmus = []
    with zipfile.ZipFile(ssp) as archive:
        for element in system.elements:
            path = os.path.join(folder, f"{element.name}.fmu")
            with open(path, "wb") as file:
                file.write(archive.read(element.source))
            fmus.append({"id": element.name, "path": path})
    connections = [{"source": {"id": c.startElement, "variable": c.startConnector},
                    "target": [{"id": c.endElement, "variable": c.endConnector}]}
                   for c in system.connections]
    return {"fmus": fmus, "connections": connections, "cosim_method": "jacobi",
            "iterative": iterative}


def main() -> None:
    ssp, stop, step = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    iterative = sys.argv[4:] == ["iterative"]
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "config.json")
        with open(path, "w") as file:
            json.dump(config(ssp, folder, iterative), file)
        coordinator = Coordinator()
        coordinator.start(path)
        for _ in range(round(stop / step)):
            coordinator.do_step(step)
        results = coordinator.get_results()
    out = {"time": [float(t) for t in results["time"]], "restores": RESTORES[0]}
    for key, values in results.items():
        if key != "time":
            out[f"{key[0]}.{key[1]}"] = [float(v) for v in values]
    print("RESULT " + json.dumps(out))


if __name__ == "__main__":
    main()
