"""Run an SSP archive in ecos (pip ecospy): ``python run_ecos.py SYSTEM.ssp STOP_S STEP_S``.

Prints one line ``RESULT {"component.output": value, ...}`` with every Real output at the end.
Nothing is set by hand: no parameter, no parameter set (``init`` is given none). ecos reads no
step size from the SSD, so it is given one, and it runs ``round(stop / step)`` steps
(``step_until`` sums the time in floating point and stops one step short).
"""

import ctypes
import glob
import json
import os
import sys
import tempfile
import zipfile

# ecospy's library links libtbb.so.12 and ships none; pip's tbb puts it in <prefix>/lib (the
# base interpreter's, when tbb came from a venv's system site-packages).
for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
    for library in glob.glob(os.path.join(prefix, "lib", "libtbb.so.12")):
        ctypes.CDLL(library, mode=ctypes.RTLD_GLOBAL)

from ecospy import EcosLib, EcosSimulation  # noqa: E402
from fmpy import read_model_description  # noqa: E402
from fmpy.ssp.ssd import read_ssd  # noqa: E402


def real_outputs(ssp: str) -> list[str]:
    """Every Real output of the archive, named as ecos names it: "component::variable"."""
    names = []
    with zipfile.ZipFile(ssp) as archive, tempfile.TemporaryDirectory() as tmp:
        for element in read_ssd(ssp).system.elements:
            fmu = os.path.join(tmp, f"{element.name}.fmu")
            with open(fmu, "wb") as file:
                file.write(archive.read(element.source))
            names += [f"{element.name}::{v.name}" for v in read_model_description(fmu)
                      .modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]
    return names


def main() -> None:
    ssp, stop, step = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    EcosLib.set_log_level("warn")  # ecos logs to stdout
    names = real_outputs(ssp)
    simulation = EcosSimulation(step_size=step, ssp_path=ssp)
    if not simulation.init(0.0):
        raise SystemExit(f"ecos: init failed: {EcosLib.get_last_error()}")
    simulation.step(round(stop / step))
    values = {name.replace("::", "."): simulation.get_real(name) for name in names}
    print(f"TIME {simulation.get_time()!r}", flush=True)
    print("RESULT " + json.dumps(values), flush=True)
    simulation.terminate()
    simulation.free()


if __name__ == "__main__":
    main()
