"""The fixed-step co-simulation master: Gauss-Seidel (default) or Jacobi.

At every communication point t_k = t0 + k h the master first *resolves* the outputs, then records
them, then steps every FMU over [t_k, t_k + h):

- Gauss-Seidel: components are resolved in dependency order (``System.evaluation_order``): each
  gets the inputs its outputs depend on directly from components already resolved at t_k, then
  its outputs are read. The force held over [t_k, t_k+1) is therefore computed from the position
  sampled at t_k: a true ZOH with no extra delay, the exact sampled-data loop.
- Jacobi: all outputs are read first, with the inputs as set at t_{k-1}, then all inputs are
  set (what common engines such as libcosim do). Each direct-feedthrough component on a path adds
  exactly one step h of delay: wall -> plant passes wall, controller, dob and zoh, so the wall
  force applied over [t_k, t_k+1) is computed from x_{k-4}; state outputs (plant.x) and
  time-only sources (operator.F) add none.

Time is the integer step index k; floats appear only at the FMI boundary.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from ..errors import outcome_of
from . import checkpoint
from .fmu import FmuInstance, InstancePool, RealPort
from .plans import Loop
from .stepper import BLOCK_FULL, KEPT, OUT_OF_BOUND, handover_for
from .system import Component, System


@dataclass
class LogMessage:
    component: str
    status: int
    category: str
    message: str
    time_ns: int


@dataclass
class RunResult:
    steps: int  # base steps completed: points t_0 .. t_steps were resolved and recorded
    end_time_ns: int  # time of the last recorded point
    outcome: str  # "completed", or "KIND: message" for what stopped the run
    wall_seconds: float = 0.0
    loop_seconds: float = 0.0
    final: dict[str, float] = field(default_factory=dict)
    log: list[LogMessage] = field(default_factory=list)
    verdict: str = ""  # "stable" or "unstable: ..." (orchestrator.run_io.verdict), "" if not judged
    start_step: int = 0  # the point the run started from: 0, or the saved one it continued
    linear_verdict: str = ""  # the loop's linear model, where the analysis models it


@dataclass(frozen=True)
class Channel:
    component: str
    port: RealPort  # the component's Real outputs, refreshed at every communication point
    offset: int  # where they start in Signals.values


@dataclass(frozen=True)
class Signals:
    """Every Real output of every component, in one contiguous array the FMUs write into.

    ``values`` holds the point just resolved; ``channels`` say which slice is whose; ``log``
    grows as FMUs log messages.
    """

    values: ctypes.Array
    channels: tuple[Channel, ...]
    log: list[LogMessage]
    start_ns: int
    step_ns: int


class Observer(Protocol):
    """Sees every resolved communication point. Lifecycle: start, record..., finish."""

    def start(self, system: System, signals: Signals) -> None: ...

    def record(self, k: int, time_ns: int) -> None: ...

    def finish(self, result: RunResult) -> None: ...


class Pace(Protocol):
    """Holds the loop to a clock (``orchestrator.run_io.pacing.Pacer``): ``begin`` before the first
    point, ``wait(k)`` before resolving point k (False: a signal cut its wait short)."""

    def begin(self, step_ns: int) -> None: ...

    def wait(self, k: int) -> bool: ...


class Tune(Protocol):
    """Changes parameters between steps (``orchestrator.run_io.tuning.Tuner``)."""

    def pending(self) -> bool: ...

    def apply(self, instances: dict[str, FmuInstance], time_ns: int,
              log: list[LogMessage]) -> None: ...


class StopRequest(Protocol):
    """What tells a run to stop at the end of the current step (a threading.Event fits)."""

    def is_set(self) -> bool: ...


def simulate(
    system: System,
    observers: Sequence[Observer] = (),
    stop: StopRequest | None = None,
    stop_reason: Callable[[], BaseException] | None = None,
    pool: InstancePool | None = None,
    pace: Pace | None = None,
    tune: Tune | None = None,
    save: checkpoint.SavePoint | None = None,
    resume: checkpoint.Resume | None = None,
) -> RunResult:
    """Run ``system`` to its stop time; observers see every point, and ``finish`` always runs.

    Parameters
    ----------
    system : System
        A validated system (``orchestrator.prepare``).
    observers : sequence of Observer
        Each sees ``start``, every resolved point (``record``) and ``finish``:
        ``orchestrator.McapRecorder``, :class:`ArrayRecorder`.
    stop : Event-like, optional
        When set, the run ends after the current step, raising ``stop_reason()``.
    stop_reason : callable, optional
        Makes the error a stopped run raises (default: KeyboardInterrupt).
    pool : InstancePool, optional
        The FMU instances come from it and go back to it (reset by the next run).
    pace, tune, save, resume : optional
        ``run_io.pacing.Pacer`` releases each point on its wall-clock deadline (default: as
        fast as possible); ``run_io.tuning.Tuner`` changes parameters between steps;
        ``checkpoint.SavePoint`` takes the run's state at a point (``run_state.save_at``);
        ``checkpoint.Resume`` continues a saved run after its point (``run_state.continued``).

    Returns
    -------
    RunResult
        The steps completed, how the run ended, its final outputs and the FMUs' log.

    Raises
    ------
    FmuError, DivergenceError, Interrupted
        What stopped the run, once the observers have finished with every point resolved.
    """
    result = RunResult(steps=0, end_time_ns=round(system.experiment.start_time * 1e9),
                       outcome="completed")
    wall_start = time.perf_counter()
    started: list[Observer] = []
    checkpoint.check(system, save, resume)
    try:
        with _instances(system, pool, result) as (loop, current_ns):
            _observed_run(system, loop, current_ns, observers, started, result, stop=stop,
                          stop_reason=stop_reason or KeyboardInterrupt, pace=pace, tune=tune,
                          save=save, resume=resume)
    except BaseException as exc:
        result.outcome = outcome_of(exc)
        result.wall_seconds = time.perf_counter() - wall_start
        _finish(started, result)
        raise
    result.wall_seconds = time.perf_counter() - wall_start
    _finish(started, result, raise_errors=True)
    return result


def _observed_run(system: System, loop: Loop, current_ns: list[int],
                  observers: Sequence[Observer], started: list[Observer], result: RunResult, *,
                  stop: StopRequest | None, stop_reason: Callable[[], BaseException],
                  pace: Pace | None, tune: Tune | None, save: checkpoint.SavePoint | None,
                  resume: checkpoint.Resume | None) -> None:
    """The run over initialized instances: restored first if it continues, its state
    taken on the way if asked, the observers started (into ``started``) and fed."""
    signals = Signals(loop.signals, _channels(loop), result.log,
                      round(system.experiment.start_time * 1e9),
                      round(system.experiment.step * 1e9))
    first = 0 if resume is None else _resumed(system, loop, resume, result, current_ns)
    saving = None
    if save is not None:
        tune = saving = checkpoint.SavingTune(tune, save, loop, current_ns, signals.start_ns,
                                              signals.step_ns)
    for obs in observers:
        obs.start(system, signals)
        started.append(obs)
    _run_points(system, loop, started, result, current_ns, stop=stop, stop_reason=stop_reason,
                pace=pace, tune=tune, first=first)
    if saving is not None:
        saving.at_end(result.steps)


@contextlib.contextmanager
def _instances(system: System, pool: InstancePool | None,
               result: RunResult) -> Iterator[tuple[Loop, list[int]]]:
    """The run's instances, initialized, and its loop; given back (or freed) afterwards. The
    list holds the current point's time [ns], for the FMUs' log messages."""
    exp = system.experiment
    current_ns = [round(exp.start_time * 1e9)]

    def sink(component: str, status: int, category: str, message: str) -> None:
        result.log.append(LogMessage(component, status, category, message, current_ns[0]))

    instances: dict[str, FmuInstance] = {}
    with contextlib.ExitStack() as scope:
        take: Callable[[Component], FmuInstance]
        give_back: Callable[[FmuInstance], None]
        if pool is None:
            workdir = Path(scope.enter_context(
                tempfile.TemporaryDirectory(prefix="hapticfmu-run-")))
            take, give_back = (lambda c: FmuInstance(c, workdir, sink)), FmuInstance.close
        else:
            take, give_back = (lambda c: pool.take(c, sink)), pool.give_back
        try:
            for name, comp in system.components.items():
                instances[name] = take(comp)
            for inst in instances.values():
                inst.initialize(exp.start_time, exp.stop_time)
            yield Loop(system, instances), current_ns
        finally:
            for inst in instances.values():
                give_back(inst)


def _channels(loop: Loop) -> tuple[Channel, ...]:
    channels, offset = [], 0
    for name, port in loop.outputs.items():
        channels.append(Channel(name, port, offset))
        offset += port.n
    return tuple(channels)


def _run_points(system: System, loop: Loop, observers: Sequence[Observer], result: RunResult,
                current_ns: list[int], *, stop: StopRequest | None,
                stop_reason: Callable[[], BaseException], pace: Pace | None,
                tune: Tune | None, first: int) -> None:
    """Resolve, check, record and step every point t_first .. t_N (time: the step k)."""
    exp = system.experiment
    step_ns, start_ns = round(exp.step * 1e9), round(exp.start_time * 1e9)
    n_steps = math.floor((exp.stop_time - exp.start_time) / exp.step + 1e-9)
    h, bound, now = exp.step, exp.divergence_bound, loop.now
    resolve = loop.jacobi if exp.master == "jacobi" else loop.gauss_seidel
    one_rate = resolve.period == loop.steps.period == 1
    resolve_all, step_all = resolve.at(0), loop.steps.at(0)
    run, check = loop.fast_run, loop.check
    wait = pace.wait if pace is not None else None
    points, tapped, tap = _from_c(system, loop, resolve, observers)
    if points is not None:
        point, address = points.function, points.address
        address_all = address(resolve_all) if one_rate else 0
    per_point = [obs for obs in observers if obs is not tapped]
    log, logs_seen = result.log, len(result.log)
    if pace is not None:
        pace.begin(step_ns)
    loop_start = time.perf_counter()
    k = first
    try:
        while True:
            if wait is not None:
                _wait(wait, k - first, stop, stop_reason)
            t = exp.start_time + k * h
            now.value = t
            current_ns[0] = time_ns = start_ns + k * step_ns
            plan = resolve_all if one_rate else resolve.at(k)
            if points is None:
                run(plan)
                check(t, bound)
            else:
                code = point(address_all if one_rate else address(plan), t, k)
                if code != KEPT and code != BLOCK_FULL:
                    _point_failed(loop, points, plan, code, t, bound)
                if loop.bounds:  # the divergence bound was tested in C
                    loop.check_bounds(t)
            for obs in per_point:
                obs.record(k, time_ns)
            if tap is not None and (len(log) != logs_seen or code == BLOCK_FULL):
                logs_seen = tap.after(k, len(log) != logs_seen, len(log))
            result.steps, result.end_time_ns = k, time_ns
            if k == n_steps:
                break
            if stop is not None and stop.is_set():
                raise stop_reason()
            if tune is not None and tune.pending():  # after t_k is recorded, before its step
                tune.apply(loop.instances, time_ns + step_ns, result.log)
            run(step_all if one_rate else loop.steps.at(k))
            k += 1
    finally:
        if tap is not None:
            tap.close(result.steps)
    result.loop_seconds = time.perf_counter() - loop_start
    result.final = _final_outputs(loop)


def _resumed(system: System, loop: Loop, resume: checkpoint.Resume, result: RunResult,
             current_ns: list[int]) -> int:
    """Restore a saved run, apply the tunings asked for with it, and take the step from its
    point, as the uninterrupted run did; the next point."""
    exp, k = system.experiment, resume.state.k
    step_ns = round(exp.step * 1e9)
    current_ns[0] = round(exp.start_time * 1e9) + k * step_ns
    checkpoint.put(loop, resume.state)
    for target, value in resume.tunings.items():
        component, _, parameter = target.partition(".")
        loop.instances[component].tune({parameter: value})
        result.log.append(LogMessage(component, 0, "tuning", f"{target} = {value!r} from t = "
                                     f"{(current_ns[0] + step_ns) * 1e-9:.9g} s (the saved "
                                     "run continued)", current_ns[0] + step_ns))
    loop.now.value = exp.start_time + k * exp.step
    loop.fast_run(loop.steps.at(k))
    result.start_step = result.steps = k
    result.end_time_ns = current_ns[0]
    return k + 1


def _wait(wait: Callable[[int], bool], k: int, stop: StopRequest | None,
          stop_reason: Callable[[], BaseException]) -> None:
    """Hold until point k's deadline; a signal that asks the run to stop ends it at once."""
    if k == 0 and stop is not None and stop.is_set():  # (asked before the first wait)
        raise stop_reason()
    while not wait(k):  # a signal cut the wait short: is it the stop?
        if stop is not None and stop.is_set():
            raise stop_reason()


def _final_outputs(loop: Loop) -> dict[str, float]:
    return {f"{name}.{n}": v for name, port in loop.outputs.items()
            for n, v in zip(port.names, port.values)}


def _from_c(system: System, loop: Loop, resolve, observers: Sequence[Observer]):
    """(points, the tapped observer, its Handover): points resolved from C, with the
    divergence test and the first observer's row tap in the same call; Nones where the plans
    do not all run from C (the tap also where per-output bounds are checked in Python)."""
    if loop.stepper is None or not resolve.by_residue:
        return None, None, None
    tapped, tap = handover_for(observers, loop.signals) if not system.bounds else (None, None)
    points = loop.stepper.points(system.experiment.divergence_bound,
                                 tap.tap if tap is not None else None)
    return points, tapped, tap


def _point_failed(loop: Loop, points, plan, code: int, t: float, bound: float) -> None:
    """Raise what stopped point t: an output out of bound, or an FMU's failing call."""
    if code == OUT_OF_BOUND:
        loop.blame(t, bound)
    points.raise_failure(plan, code, t)


def _finish(observers: Sequence[Observer], result: RunResult, raise_errors: bool = False) -> None:
    """Finish every observer; an observer's own error surfaces only if the run succeeded."""
    first: BaseException | None = None
    for obs in observers:
        try:
            obs.finish(result)
        except Exception as exc:  # noqa: BLE001 - the others must still finish
            first = first or exc
    if first is not None and raise_errors:
        raise first


class ArrayRecorder:
    """Keeps every resolved point in memory: ``arrays()`` gives ``{"comp.var": ndarray}``."""

    def start(self, system: System, signals: Signals) -> None:
        self._signals = signals
        self._channels = list(signals.channels)
        self._rows: list[tuple[float, ...]] = []
        self.time_ns: list[int] = []

    def record(self, k: int, time_ns: int) -> None:
        self.time_ns.append(time_ns)
        self._rows.append(tuple(self._signals.values))

    def finish(self, result: RunResult) -> None:
        pass

    def arrays(self) -> dict[str, np.ndarray]:
        keys = [f"{ch.component}.{n}" for ch in self._channels for n in ch.port.names]
        table = np.array(self._rows, dtype=float).reshape(len(self._rows), len(keys))
        return {key: table[:, i].copy() for i, key in enumerate(keys)}


def simulate_to_arrays(system: System) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Run ``system`` keeping every point in memory: ({"comp.var": values}, time [s])."""
    rec = ArrayRecorder()
    simulate(system, [rec])
    return rec.arrays(), np.asarray(rec.time_ns) * 1e-9
