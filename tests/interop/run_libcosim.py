"""Run an SSP archive in libcosim: ``python run_libcosim.py SYSTEM.ssp STOP_S``.

Prints one line ``RESULT {"component.output": value, ...}`` with every Real output at the end,
and ``WALL seconds`` for the simulation alone (libcosim itself logs to stdout).
"""

import json
import sys
import time

from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver

OUTPUT = 2  # libcosim's causality code of an output


def main() -> None:
    ssp, stop = sys.argv[1], float(sys.argv[2])
    start = time.perf_counter()
    execution = CosimExecution.from_ssp_file(ssp)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    if not execution.simulate_until(round(stop * 1e9)):  # libcosim's time is in nanoseconds
        raise SystemExit("libcosim: simulate_until failed")
    wall = time.perf_counter() - start
    values = {}
    for slave in execution.slave_infos():
        reals = [v for v in execution.slave_variables(slave.index)
                 if v.type == CosimVariableType.REAL.value and v.causality == OUTPUT]
        got = observer.last_real_values(slave.index, [v.reference for v in reals])
        values.update({f"{slave.name.decode()}.{v.name.decode()}": x for v, x in zip(reals, got)})
    print("RESULT " + json.dumps(values), flush=True)
    print(f"WALL {wall!r}", flush=True)


if __name__ == "__main__":
    main()
