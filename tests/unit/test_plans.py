"""The plans and the hot path without FMUs (tests/helpers/fake_slave.py): which calls a point
makes, in which order, at which rates, from C and from the Python reference; the C mirror's
layout."""

from __future__ import annotations

import ctypes

import pytest

from orchestrator.core import hot_path, plans, stepper
from orchestrator.core.master import simulate
from orchestrator.core.observers import ArrayRecorder
from orchestrator.errors import BuildError

from helpers.fake_slave import FakePool, fake_system

PATHS = ["native", "python"]


@pytest.fixture(params=PATHS)
def path(request, monkeypatch):
    if request.param == "native" and stepper.library() is None:
        pytest.skip("no C compiler for the stepper")
    monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", "1" if request.param == "native" else "0")
    return request.param


def _journal(system, **faults) -> list:
    pool = FakePool(system, **faults)
    simulate(system, [], pool=pool)
    return pool.journal


def _points(journal: list) -> list[list]:
    """The journal cut into points: each point's calls up to and with its steps."""
    cut, current = [], []
    for entry in journal:
        if current and current[-1][1] == "step" and entry[1] != "step":
            cut.append(current)
            current = []
        current.append(entry)
    return [*cut, current]


def test_gauss_seidel_resolves_in_evaluation_order_each_input_before_its_output(path):
    points = _points(_journal(fake_system(stop_steps=2)))
    assert len(points) == 3 and points[1] == points[0][:5] + [
        ("source", "step", 1), ("gain", "step", 1), ("acc", "step", 1)]
    assert points[0] == [
        ("source", "get", ("y", "t")), ("gain", "set", ("u",)), ("gain", "get", ("y",)),
        ("acc", "get", ("y",)), ("acc", "set", ("u",)),  # acc's input: late (no feedthrough)
        ("source", "step", 0), ("gain", "step", 0), ("acc", "step", 0)]
    assert points[2] == points[0][:5]  # the last point is resolved, not stepped from


def test_jacobi_reads_every_output_then_sets_every_input(path):
    points = _points(_journal(fake_system(stop_steps=1, master="jacobi")))
    assert points[0] == [
        ("source", "get", ("y", "t")), ("gain", "get", ("y",)), ("acc", "get", ("y",)),
        ("gain", "set", ("u",)), ("acc", "set", ("u",)),
        ("source", "step", 0), ("gain", "step", 0), ("acc", "step", 0)]


def test_a_decimated_component_is_called_only_at_its_points(path):
    system = fake_system(stop_steps=6, decimation={"source": 3, "acc": 2})
    points = _points(_journal(system))
    names = [[(name, call) for name, call, _ in point] for point in points]
    due = {k: {name for name, n in (("source", 3), ("gain", 1), ("acc", 2)) if k % n == 0}
           for k in range(7)}
    for k, point in enumerate(names):
        assert {name for name, _ in point} == due[k], k
    assert ("acc", "step", 4) in points[4] and ("source", "step", 3) in points[3]
    assert [entry for entry in points[5] if entry[0] != "gain"] == []


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_plans_picked_per_base_step_make_the_calls_of_the_planned_ones(monkeypatch, master):
    """Coprime decimations keep no version per residue in Python: the same calls in the same
    order as the planned plans, and as the C stepper's k % n per call."""
    system = fake_system(stop_steps=30, decimation={"source": 3, "acc": 5}, master=master)
    monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", "0")
    planned = _journal(system)
    monkeypatch.setattr(plans, "PERIOD_CAP", 1)
    per_step = _journal(system)
    assert per_step == planned
    if stepper.library() is not None:
        monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", "1")
        assert _journal(system) == planned


def test_the_c_stepper_and_the_python_reference_give_the_same_arrays(monkeypatch):
    if stepper.library() is None:
        pytest.skip("no C compiler for the stepper")
    runs = []
    for native in ("1", "0"):
        monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", native)
        system = fake_system(stop_steps=40, decimation={"source": 3, "acc": 2})
        recorder = ArrayRecorder()
        simulate(system, [recorder], pool=FakePool(system))
        runs.append(recorder.arrays())
    assert runs[0].keys() == runs[1].keys()
    for key in runs[0]:
        assert runs[0][key].tolist() == runs[1][key].tolist(), key
    assert runs[0]["acc.y"][-1] > 0


def test_the_mirror_matches_the_compiled_stepper():
    lib = stepper.library()
    if lib is None:
        pytest.skip("no C compiler for the stepper")
    stepper.check_layout(lib)  # what loading it did: no error
    assert stepper.mirrored(stepper.MIRROR, {})["Call.every"] == ctypes.sizeof(ctypes.c_void_p) * 13


def test_a_mirror_that_differs_from_the_c_side_is_refused_by_name():
    lib = stepper.library()
    if lib is None:
        pytest.skip("no C compiler for the stepper")

    class Shifted(ctypes.Structure):  # Limit with its fields swapped
        _fields_ = [("limit", ctypes.c_double), ("index", ctypes.c_size_t)]

    with pytest.raises(BuildError, match=r"Limit.index is 0 in C, 8 in the ctypes mirror"):
        stepper.check_layout(lib, {**stepper.MIRROR, "Limit": Shifted})
    with pytest.raises(BuildError, match=r"KEPT is -1 in C, -4 in the ctypes mirror"):
        stepper.check_layout(lib, constants={**stepper.CONSTANTS, "KEPT": -4})
    with pytest.raises(BuildError, match=r"Tap is 56 in C, 48 in the ctypes mirror"):
        class Short(ctypes.Structure):
            _fields_ = stepper.CTap._fields_[:-1]
        stepper.check_layout(lib, {**stepper.MIRROR, "Tap": Short})


def test_a_row_tap_of_the_wrong_width_is_refused():
    from orchestrator.core.observers import RowTap

    signals = (ctypes.c_double * 4)()
    block = (ctypes.c_double * 10)()
    with pytest.raises(ValueError, match="a row tap of 4 values a row"):
        hot_path.Handover(RowTap(block, 4, 2, lambda rows, k: None), signals)
    hot_path.Handover(RowTap(block, 5, 2, lambda rows, k: None), signals)
