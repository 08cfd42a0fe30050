"""Independent engines run our exported SSP as exported, with nothing set by hand.

libcosim (libcosimpy), ecos (ecospy) and fmpy's ``simulate_ssp`` each run the archive of
``paper-proposed`` and ``paper6-proposed`` for 0.3 s and end where our Jacobi master does. Each
engine reads its values in its own way, which is pinned here:

- libcosim: a Jacobi master; every output equals ours.
- ecos: Jacobi stepping, but it reads the outputs after setting the next inputs. States and
  sources (outputs that depend on no input) equal ours; the stateless direct-feedthrough
  components (wall, controller, ZOH) show the values ours has one step later. The DOB's
  outputs, which depend on its state and its inputs at once, match neither reading.
- fmpy's ``simulate_ssp``: Jacobi with every connector starting at 0, so the loop's outputs at
  t0 reach no input in the first step. Where they are all 0 it equals ours bit for bit; with
  the paper's force step at t0 = 0 it equals ours with the step one sample later.

ecos also reads FMI 3.0: the archive of our FMI 3 FMUs (``export-ssp --fmi 3``) reads the same
there. libcosim and fmpy's SSP runner read FMI 1 and 2 only.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

from orchestrator import prepare, simulate
from orchestrator.core.master import ArrayRecorder

from helpers import INTEROP
from helpers.cli import in_process

SCENARIOS = ["paper-proposed", "paper6-proposed"]
# 0.3 s: the push, the wall's contact and the overshoot (plant.x peaks near 14.7 mm at 0.2 s and
# is back at 9.5 mm), every component's output moving; a reading off by a step shows at its end.
STOP, STEP = 0.3, 1e-3
# The operator's force step one sample after t0, per scenario (1-DOF and 6-DOF names).
STEP_LATER = {"paper-proposed": "operator.t0=0.001", "paper6-proposed": "operator.t0_x=0.001"}
STATELESS_FEEDTHROUGH = ("wall", "controller", "zoh")


@pytest.fixture(scope="module")
def exported(fmus, tmp_path_factory):
    archives: dict[tuple, Path] = {}  # each archive exported once, read by every engine

    def export(scenario: str, *assignments: str, fmi: int = 2) -> Path:
        key = (scenario, assignments, fmi)
        if key not in archives:
            out = tmp_path_factory.mktemp("ssp") / f"{scenario}.ssp"
            sets = [arg for a in assignments for arg in ("--set", a)]
            # the command's function in this process (test_ssp runs the real command line)
            proc = in_process("export-ssp", scenario, *sets, "--fmi", str(fmi), "-o", str(out))
            assert proc.returncode == 0, proc.stderr
            archives[key] = out
        return archives[key]

    return export


def ours(scenario: str, *assignments: str, fmi: int = 2) -> dict[str, float]:
    """Every output of our Jacobi run at STOP."""
    return _ours_to_one_step_later(scenario, *assignments, fmi=fmi)[0]


@functools.cache  # (the engines' tests ask for the same runs)
def _ours_to_one_step_later(scenario: str, *assignments: str,
                            fmi: int = 2) -> tuple[dict[str, float], dict[str, float]]:
    """Every output of our Jacobi run at STOP and one step later: one run, recorded."""
    recorder = ArrayRecorder()
    result = simulate(prepare(scenario, list(assignments), stop_time=STOP + STEP,
                              master="jacobi", fmi=fmi), [recorder])
    at_stop = recorder.time_ns.index(round(STOP * 1e9))
    return {name: float(recorder.arrays()[name][at_stop]) for name in result.final}, \
        result.final


def run_engine(script: str, ssp: Path, tmp_path: Path, *args: str) -> dict[str, float]:
    # Its own process: these engines run FMUs on worker threads and log to stdout; ecos
    # leaves its extraction folders in TMPDIR.
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    proc = subprocess.run([sys.executable, str(INTEROP / script), str(ssp), repr(STOP), *args],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line.removeprefix("RESULT "))


@functools.cache
def _state_outputs(scenario: str) -> set[str]:
    """component.output of every output that depends on no input (states, sources), as fmpy
    reads each component's FMU."""
    found = set()
    for name, comp in prepare(scenario).components.items():
        independent = {u.variable.name for u in read_model_description(str(comp.fmu_path))
                       .outputs if not u.dependencies}
        found |= {f"{name}.{out}" for out in comp.outputs if out in independent}
    return found


def _moved(values: dict[str, float]) -> float:
    return abs(values.get("plant.x", values.get("plant.x_x")))


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_libcosim_ends_where_our_jacobi_master_does(exported, tmp_path, scenario):
    pytest.importorskip("libcosimpy")
    theirs = run_engine("run_libcosim.py", exported(scenario), tmp_path)
    expected = ours(scenario)
    assert set(theirs) == set(expected) and _moved(expected) > 1e-3
    for name, value in expected.items():
        assert theirs[name] == pytest.approx(value, rel=1e-9, abs=1e-9), name


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_ecos_ends_where_our_jacobi_master_does(exported, tmp_path, scenario, fmi):
    if importlib.util.find_spec("ecospy") is None:  # importing it needs libtbb: its process
        pytest.skip("ecospy is not installed")
    theirs = run_engine("run_ecos.py", exported(scenario, fmi=fmi), tmp_path, repr(STEP))
    now, next_step = _ours_to_one_step_later(scenario, fmi=fmi)
    assert set(theirs) == set(now) and _moved(now) > 1e-3
    states = _state_outputs(scenario)
    compared = 0
    for name, value in now.items():
        if name in states:
            expected = value
        elif name.split(".")[0] in STATELESS_FEEDTHROUGH:
            expected = next_step[name]
        else:
            continue  # the DOB: see the module docstring
        assert theirs[name] == pytest.approx(expected, rel=1e-9, abs=1e-9), name
        compared += 1
    assert compared >= len(now) - (2 if scenario == "paper-proposed" else 12)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_fmpy_simulate_ssp_runs_the_exported_ssp(exported, scenario):
    from fmpy.ssp.simulation import simulate_ssp

    def final(ssp: Path) -> dict[str, float]:
        rows = simulate_ssp(str(ssp), stop_time=STOP, step_size=STEP)
        assert rows["time"][-1] + STEP == pytest.approx(STOP)  # its last row is at t = stop
        return {name: float(rows[name][-1]) for name in rows.dtype.names if name != "time"}

    later = STEP_LATER[scenario]
    expected = ours(scenario, later)
    assert _moved(expected) > 1e-3
    for theirs in (final(exported(scenario, later)), final(exported(scenario))):
        for name, value in expected.items():
            assert theirs[name] == pytest.approx(value, rel=1e-9, abs=1e-9), name
    differs = ours(scenario)  # the step at t0 itself, as the other engines see it
    assert abs(_moved(differs) - _moved(expected)) > 1e-7
