"""The compiled stepper (orchestrator.core.stepper) makes the Python loop's calls: the same run bit
for bit, the same errors, for every master, rate and size of loop."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from orchestrator import prepare, simulate
from orchestrator.core import stepper
from orchestrator.core.master import RunResult, _instances, simulate_to_arrays
from orchestrator.errors import FmuError

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="the stepper needs a C compiler")

MULTI_RATE = """extends = "paper-proposed"
[experiment]
stop_time = 0.3
[components.controller]
step = 0.002
[components.dob]
step = 0.003
"""


def _both(monkeypatch, scenario: str, **kwargs):
    runs = []
    for native in ("1", "0"):
        monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", native)
        runs.append(simulate_to_arrays(prepare(scenario, **kwargs)))
    return runs


@pytest.mark.parametrize("scenario, kwargs", [
    ("paper-proposed", {"stop_time": 0.5}),
    ("paper-typical", {"stop_time": 0.5, "master": "jacobi"}),
    ("paper6-proposed", {"stop_time": 0.2}),
    ("multi-rate", {}),
])
def test_the_stepper_runs_the_python_loop_bit_for_bit(fmus, monkeypatch, tmp_path, scenario,
                                                      kwargs):
    if scenario == "multi-rate":
        scenario = str(tmp_path / "multi.toml")
        Path(scenario).write_text(MULTI_RATE)
    (native, t_native), (python, t_python) = _both(monkeypatch, scenario, **kwargs)
    assert np.array_equal(t_native, t_python)
    assert native.keys() == python.keys()
    for key in native:
        assert np.array_equal(native[key], python[key], equal_nan=True), key
    # the run moved: a stepper making no calls would agree with itself only at zero
    assert np.ptp(native["plant.x" if "plant.x" in native else "plant.x_x"]) > 1e-3


def test_the_loop_uses_the_stepper_where_it_can_be_built(fmus, monkeypatch):
    from orchestrator.core import hot_path

    monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", "1")
    system = prepare("paper-proposed", stop_time=0.01)
    with _instances(system, None, RunResult(0, 0, "")) as (loop, _):
        assert isinstance(hot_path.points(loop, "jacobi", 1e6, []), stepper.CPoints)
    monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", "0")
    with _instances(system, None, RunResult(0, 0, "")) as (loop, _):
        assert isinstance(hot_path.points(loop, "jacobi", 1e6, []), hot_path.ReferencePoints)
    assert stepper.library() is not None


@pytest.mark.parametrize("mode", [2, 5])  # fmi2DoStep fatal; fmi2GetReal fatal
def test_an_fmu_failure_is_the_same_error_from_c(fmus, fault_scenario, monkeypatch, mode):
    messages = []
    for native in ("1", "0"):
        monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", native)
        system = prepare(str(fault_scenario(mode, 0.25)))
        with pytest.raises(FmuError) as caught:
            simulate(system)
        messages.append(str(caught.value))
    assert messages[0] == messages[1]
    assert "component 'fault'" in messages[0] and "t = 0.25" in messages[0]


def _recorded(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        messages = [(ch.topic, m.log_time, bytes(m.data)) for _, ch, m in
                    make_reader(f).iter_messages(log_time_order=False)]
    return messages


@pytest.mark.parametrize("case", ["warnings mid-run", "divergence", "every 3rd point"])
def test_the_recorders_rows_from_c_are_the_file_the_python_loop_writes(
        fmus, fault_scenario, monkeypatch, tmp_path, case):
    """The master fills the recorder's block from C (a RowTap): same messages, in the same
    order, with FMU log messages between the rows they came between, and a partial file."""
    from orchestrator import McapRecorder
    from orchestrator.errors import DivergenceError
    from orchestrator.run_io.recorder import Selection

    mode, every = {"warnings mid-run": (7, 1), "divergence": (3, 1),
                   "every 3rd point": (7, 3)}[case]
    files = []
    for native in ("1", "0"):
        monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", native)
        system = prepare(str(fault_scenario(mode, 0.3001)))
        out = tmp_path / f"{native}.mcap"
        recorder = McapRecorder(out, Selection(every=every), keep_partial=True)
        if mode == 3:
            with pytest.raises(DivergenceError, match="output 'y' = nan at t = 0.302 s"):
                simulate(system, [recorder])
        else:
            simulate(system, [recorder])
        files.append(_recorded(out))
    native, python = files
    data = [m for m in native if m[0] not in ("/log",)]
    assert native == python
    assert len(data) > 300 // every
    logs = [m for m in native if m[0] == "/log"]
    if mode == 7:
        assert len(logs) == 2  # steps from 0.301 and 0.302 s: inside one block of rows
        assert [t for _, t, _ in native] == sorted(t for _, t, _ in native)
