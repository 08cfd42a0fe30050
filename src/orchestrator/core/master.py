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
import math
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from ..errors import outcome_of
from . import checkpoint, hot_path
from .fmu import FmuInstance
from .observers import (
    ArrayRecorder,
    Channel,
    LogMessage,
    Observer,
    Pace,
    RunResult,
    Signals,
    StopRequest,
    Tune,
)
from .plans import Loop
from .pool import InstancePool, process_pool
from .stepper import BLOCK_FULL, KEPT
from .system import Component, System

# the names the public API has taken from here
__all__ = ["ArrayRecorder", "LogMessage", "Observer", "Pace", "RunResult", "Signals",
           "StopRequest", "Tune", "simulate", "simulate_to_arrays"]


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
    """Resolve, check, record and step every point t_first .. t_N (time: the step k), through
    the one hot path (``hot_path.points``: C, or its Python reference)."""
    exp = system.experiment
    step_ns, start_ns = round(exp.step * 1e9), round(exp.start_time * 1e9)
    n_steps = math.floor((exp.stop_time - exp.start_time) / exp.step + 1e-9)
    h, now = exp.step, loop.now
    tapped = hot_path.handovers(observers, loop.signals)
    taps = [tap for _, tap in tapped]
    points = hot_path.points(loop, exp.master, exp.divergence_bound, taps)
    resolve, resolve_handle = points.resolve, points.resolve_handle
    step, step_handle = points.step, points.step_handle
    per_point = [obs for obs in observers if all(obs is not o for o, _ in tapped)]
    wait = pace.wait if pace is not None else None
    log, logs_seen = result.log, len(result.log)
    if pace is not None:
        pace.begin(step_ns)
    loop_start = time.perf_counter()
    k, completed = first, False
    try:
        while True:
            if wait is not None:
                _wait(wait, k - first, stop, stop_reason)
            t = exp.start_time + k * h
            now.value = t
            current_ns[0] = time_ns = start_ns + k * step_ns
            code = resolve(resolve_handle, t, k)
            if code != KEPT and code != BLOCK_FULL:
                points.failed(code, t, lambda t: loop.diverged(t, exp.divergence_bound))
            for obs in per_point:
                obs.record(k, time_ns)
            if taps and (len(log) != logs_seen or code == BLOCK_FULL):
                for tap in taps:
                    tap.after(k, len(log) != logs_seen)
                logs_seen = len(log)
            result.steps, result.end_time_ns = k, time_ns
            if k == n_steps:
                completed = True
                break
            if stop is not None and stop.is_set():
                raise stop_reason()
            if tune is not None and tune.pending():  # after t_k is recorded, before its step
                tune.apply(loop.instances, time_ns + step_ns, result.log)
            failed = step(step_handle, t, k)
            if failed >= 0:
                points.step_failed(failed, t)
            k += 1
    finally:
        for tap in taps:
            tap.close(result.steps, completed)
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
    loop.run(loop.steps.at(k))  # (the Python reference: one step)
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


def simulate_to_arrays(system: System) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Run ``system`` keeping every point in memory: ({"comp.var": values}, time [s]).

    The studies' run: on this process's kept FMU instances (``pool.process_pool``), reset
    rather than loaded again, as a study runs the same FMUs tens to hundreds of times."""
    rec = ArrayRecorder()
    simulate(system, [rec], pool=process_pool())
    return rec.arrays(), np.asarray(rec.time_ns) * 1e-9
