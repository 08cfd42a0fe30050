"""The master without FMUs (tests/helpers/fake_slave.py), from C and from the Python reference: the
values Gauss-Seidel and Jacobi give, rates, the recorder's tap and its decimation, a saved run
continued, an FMU's failure and divergence, each exact."""

from __future__ import annotations

import ctypes

import pytest

from orchestrator.core import stepper
from orchestrator.core.checkpoint import Resume, SavePoint
from orchestrator.core.master import simulate
from orchestrator.core.observers import ArrayRecorder, RowTap
from orchestrator.errors import DivergenceError, FmuError

from helpers.fake_slave import FakePool, fake_system


@pytest.fixture(params=["native", "python"])
def path(request, monkeypatch):
    if request.param == "native" and stepper.library() is None:
        pytest.skip("no C compiler for the stepper")
    monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", "1" if request.param == "native" else "0")
    return request.param


def _arrays(system, *observers, **faults):
    recorder = ArrayRecorder()
    pool = FakePool(system, **faults)
    result = simulate(system, [recorder, *observers], pool=pool)
    return {key: values.tolist() for key, values in recorder.arrays().items()}, result


def test_gauss_seidel_applies_each_output_within_its_point(path):
    arrays, result = _arrays(fake_system(stop_steps=8))
    ks = range(9)
    assert result.steps == 8 and result.outcome == "completed"
    assert arrays["source.y"] == [float(k) for k in ks]
    assert arrays["source.t"] == [0.0] + [(k - 1) * 0.001 + 0.001 for k in ks][1:]
    assert arrays["gain.y"] == [2.0 * k for k in ks]  # no delay through a feedthrough
    assert arrays["acc.y"] == [float(k * (k - 1)) for k in ks]  # sum of 2j, j < k
    assert result.final == {"source.y": 8.0, "source.t": 0.008, "gain.y": 16.0, "acc.y": 56.0}


def test_jacobi_delays_each_feedthrough_by_one_step(path):
    arrays, _ = _arrays(fake_system(stop_steps=8, master="jacobi"))
    ks = range(9)
    assert arrays["source.y"] == [float(k) for k in ks]
    assert arrays["gain.y"] == [2.0 * max(k - 1, 0) for k in ks]
    assert arrays["acc.y"] == [float(max(k - 1, 0) * max(k - 2, 0)) for k in ks]


def test_a_slower_component_holds_its_outputs_between_its_points(path):
    system = fake_system(stop_steps=8, decimation={"source": 3, "acc": 2})
    arrays, _ = _arrays(system)
    assert arrays["source.y"] == [0, 0, 0, 1, 1, 1, 2, 2, 2]  # steps of 3 h from 0, 3, 6
    assert arrays["source.t"][3] == 0.0 + 3 * 0.001
    assert arrays["gain.y"] == [2.0 * y for y in arrays["source.y"]]
    # acc steps (by 2 h) at 0, 2, 4, 6 with u = gain.y there: 0, 0, 2, 4
    assert arrays["acc.y"] == [0, 0, 0, 0, 0, 0, 2, 2, 6]


class TapObserver:
    """An observer whose rows the master writes into its block every ``every`` points."""

    def __init__(self, every: int, count: int = 4) -> None:
        self.every, self.count = every, count
        self.rows: list[list[float]] = []
        self.handed: list[tuple[int, int, int]] = []  # (rows, last_k, log messages by then)

    def start(self, system, signals) -> None:
        self.width = 1 + len(signals.values)
        self.block = (ctypes.c_double * (self.width * self.count))()
        self.log = signals.log

    def row_tap(self) -> RowTap:
        return RowTap(self.block, self.width, self.count, self.filled, every=self.every)

    def filled(self, rows: int, last_k: int) -> None:
        self.handed.append((rows, last_k, len(self.log)))
        for r in range(rows):
            self.rows.append(list(self.block[r * self.width:(r + 1) * self.width]))

    def record(self, k, time_ns) -> None:
        raise AssertionError("a tapped observer's record is never called")

    def finish(self, result) -> None:
        pass


def test_the_tap_keeps_every_nth_point_and_the_last(path):
    tap = TapObserver(every=3)
    arrays, _ = _arrays(fake_system(stop_steps=10), tap)
    assert [row[0] for row in tap.rows] == [0, 3, 6, 9, 10]
    for row in tap.rows:
        k = int(row[0])
        assert row[1:] == [arrays[key][k] for key in ("source.y", "source.t", "gain.y", "acc.y")]
    assert tap.handed == [(4, 9, 0), (1, 10, 0)]  # a full block, then the last point's


def test_log_messages_go_between_the_rows_they_came_between(path):
    """acc logs while stepping from 4 and 5: seen after points 5 and 6 were resolved, so the
    rows before point 5 (6) are handed over before them, the row of the point after them."""
    tap = TapObserver(every=2, count=8)
    _, result = _arrays(fake_system(stop_steps=10), tap, acc={"log_at": (4, 5)})
    assert [row[0] for row in tap.rows] == [0, 2, 4, 6, 8, 10]
    # point 5 keeps no row: all rows (0, 2, 4) first; point 6 keeps one, handed after its log
    assert tap.handed == [(3, 4, 1), (0, 5, 2), (3, 10, 2)]
    assert [m.message for m in result.log] == ["stepping from k = 4", "stepping from k = 5"]
    assert [m.time_ns for m in result.log] == [4_000_000, 5_000_000]


def test_a_saved_run_continues_bit_for_bit_and_with_its_tunings(path):
    system = fake_system(stop_steps=10)
    whole, _ = _arrays(system)
    saved = []
    recorder = ArrayRecorder()
    simulate(system, [recorder], pool=FakePool(system), save=SavePoint(4, saved.append))
    assert recorder.arrays()["acc.y"].tolist() == whole["acc.y"]
    state = saved[0]
    assert state.k == 4 and state.signals == (4.0, 0.004, 8.0, 12.0)
    continued = ArrayRecorder()
    result = simulate(system, [continued], pool=FakePool(system), resume=Resume(state))
    assert result.start_step == 4 and continued.time_ns[0] == 5_000_000
    for key, values in continued.arrays().items():
        assert values.tolist() == whole[key][5:], key
    tuned = ArrayRecorder()
    simulate(system, [tuned], pool=FakePool(system), resume=Resume(state, {"gain.k": 3.0}))
    arrays = tuned.arrays()
    assert arrays["gain.y"].tolist() == [3.0 * k for k in range(5, 11)]
    # acc steps from 4 with the u set at 4 (8), then with 3 k: 12 + 8, + 15, + 18, ...
    assert arrays["acc.y"].tolist() == [20.0, 35.0, 53.0, 74.0, 98.0, 125.0]


def test_an_fmu_failure_stops_the_run_after_the_points_resolved(path):
    tap = TapObserver(every=1, count=3)
    with pytest.raises(FmuError, match=r"^component 'acc': fmi2DoStep returned 3 at "
                                       r"t = 0.004 s$"):
        _arrays(fake_system(stop_steps=10), tap, acc={"fail_at": 4})
    assert [row[0] for row in tap.rows] == [0, 1, 2, 3, 4]  # no final point appended


def test_divergence_names_the_output_and_its_point(path):
    with pytest.raises(DivergenceError, match=r"component 'acc': output 'y' = 30 exceeds the "
                                              r"divergence bound 25 at t = 0.006 s"):
        _arrays(fake_system(stop_steps=10, bound=25.0))
    with pytest.raises(DivergenceError, match=r"component 'gain': output 'y' = 10 exceeds its "
                                              r"bound 9 at t = 0.005 s"):
        _arrays(fake_system(stop_steps=10, bounds=[("gain", "y", 9.0)]))


def test_a_point_out_of_bound_keeps_no_row(path):
    tap = TapObserver(every=1, count=16)
    with pytest.raises(DivergenceError):
        _arrays(fake_system(stop_steps=10, bound=25.0), tap)
    assert [row[0] for row in tap.rows] == [0, 1, 2, 3, 4, 5]
