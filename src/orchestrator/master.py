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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from .errors import DivergenceError, FmuError, HapticFmuError, outcome_of
from fmpy.fmi2 import fmi2Real

from .fmu import FmuInstance, InstancePool, RealPort
from .system import System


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


class _Loop:
    """The resolved plan of one run: instances, ports and the copies between them.

    Plan entries carry the component's decimation n: it is resolved and stepped (by n*h) only
    at base steps k with k % n == 0, and holds its outputs in between (multi-rate).
    """

    def __init__(self, system: System, instances: dict[str, FmuInstance]) -> None:
        self.instances = instances
        names = {name: self._real(system, name, system.components[name].outputs)
                 for name in instances}
        self.signals = (fmi2Real * sum(len(n) for n in names.values()))()
        self._signal_view = np.frombuffer(self.signals, dtype=float)
        self._signal_memory = self._signal_view.data
        self._few_signals = len(self.signals) < 50
        self.outputs = {}
        self.channels = []
        offset = 0
        for name, inst in instances.items():
            port = inst.real_port(names[name], self.signals, offset)
            self.outputs[name] = port
            self.channels.append(Channel(name, port, offset))
            offset += port.n
        order = system.evaluation_order
        position = {name: i for i, name in enumerate(order)}
        by_dst: dict[str, list] = {name: [] for name in order}
        for c in system.connections:
            by_dst[c.dst].append(c)
        self.gs_plan = []  # (n, instance, input port, copies, output port) in evaluation order
        self.late = []  # (n, instance, port, copies): inputs whose sources resolve later
        self.jacobi_inputs = []
        self.stepping = []  # (n, instance)
        for name in order:
            comp = system.components[name]
            n = comp.decimation
            early = [c for c in by_dst[name]
                     if comp.feedthrough and position[c.src] < position[name]]
            late = [c for c in by_dst[name] if c not in early]
            inst = instances[name]
            self.gs_plan.append((n, inst, *self._port(inst, early), self.outputs[name]))
            if late:
                self.late.append((n, inst, *self._port(inst, late)))
            if by_dst[name]:
                self.jacobi_inputs.append((n, inst, *self._port(inst, by_dst[name])))
            self.stepping.append((n, inst))
        # checked in evaluation order, so a NaN is blamed on the component that produced it
        self.checked = [(name, self.outputs[name]) for name in order]
        self._calls()
        self.bounds = [
            (comp, var, limit, self.outputs[comp].values, self.outputs[comp].names.index(var))
            for comp, var, limit in system.bounds
        ]

    @staticmethod
    def _real(system: System, name: str, names: Sequence[str]) -> list[str]:
        variables = system.components[name].variables
        return [n for n in names if variables[n].type == "Real"]

    def _port(self, inst: FmuInstance, connections) -> tuple[RealPort | None, list]:
        if not connections:
            return None, []
        port = inst.real_port([c.dst_var for c in connections])
        copies = []
        for i, c in enumerate(connections):
            src = self.outputs[c.src]
            copies.append((port.values, i, src.values, src.names.index(c.src_var)))
        return port, copies

    # The hot path: every FMI call is the raw ctypes function on pre-built arrays, its
    # arguments bound once per run in these plans (no attribute lookups per step).
    def _calls(self) -> None:
        def raw(inst: FmuInstance, port: RealPort | None):
            return () if port is None else (inst.fmu.component, port.vr, port.n, port.values)

        self._gs = [(n, inst, copies, inst._set_real, raw(inst, port), inst._get_real,
                     raw(inst, out)) for n, inst, port, copies, out in self.gs_plan]
        self._late = [(n, inst, copies, inst._set_real, raw(inst, port))
                      for n, inst, port, copies in self.late]
        self._jacobi = [(n, inst, copies, inst._set_real, raw(inst, port))
                        for n, inst, port, copies in self.jacobi_inputs]
        self._steps = [(n, inst, inst._do_step, inst.fmu.component) for n, inst in self.stepping]

    @staticmethod
    def _failed(inst: FmuInstance, call: str, status: int, t: float) -> FmuError:
        inst.time = t
        return inst._fail(call, status)

    def resolve_gauss_seidel(self, k: int, t: float) -> None:
        for n, inst, copies, set_real, set_args, get_real, get_args in self._gs:
            if k % n:
                continue
            if copies:
                for dst, i, src, j in copies:
                    dst[i] = src[j]
                status = set_real(*set_args)
                if status > 1:
                    raise self._failed(inst, "fmi2SetReal", status, t)
            status = get_real(*get_args)
            if status > 1:
                raise self._failed(inst, "fmi2GetReal", status, t)
        for n, inst, copies, set_real, set_args in self._late:
            if k % n:
                continue
            for dst, i, src, j in copies:
                dst[i] = src[j]
            status = set_real(*set_args)
            if status > 1:
                raise self._failed(inst, "fmi2SetReal", status, t)

    def resolve_jacobi(self, k: int, t: float) -> None:
        for n, inst, _, _, _, get_real, get_args in self._gs:
            if not k % n:
                status = get_real(*get_args)
                if status > 1:
                    raise self._failed(inst, "fmi2GetReal", status, t)
        for n, inst, copies, set_real, set_args in self._jacobi:
            if k % n:
                continue
            for dst, i, src, j in copies:
                dst[i] = src[j]
            status = set_real(*set_args)
            if status > 1:
                raise self._failed(inst, "fmi2SetReal", status, t)

    def step(self, k: int, t: float, h: float) -> None:
        for n, inst, do_step, component in self._steps:
            if not k % n:
                status = do_step(component, t, n * h, 1)
                if status > 1:
                    raise self._failed(inst, "fmi2DoStep", status, t)

    def check(self, t: float, bound: float) -> None:
        """Raise DivergenceError if an output is non-finite or beyond its bound at t."""
        # One test over every output, NaN failing <=; the culprit is named in _blame. Below
        # ~50 signals a sum of |values| (<= bound implies each is) beats numpy's call overhead.
        if self._few_signals:
            ok = sum(map(abs, self._signal_memory)) <= bound
        else:
            ok = np.abs(self._signal_view).max(initial=0.0) <= bound
        if not ok:
            self._blame(t, bound)
        for comp, var, limit, values, j in self.bounds:
            if abs(values[j]) > limit:
                raise DivergenceError(
                    f"component '{comp}': output '{var}' = {values[j]:.6g} exceeds its bound "
                    f"{limit:g} at t = {t:.9g} s")

    def _blame(self, t: float, bound: float) -> None:
        for name, port in self.checked:
            for var, v in zip(port.names, port.values):
                if not math.isfinite(v):
                    raise DivergenceError(
                        f"component '{name}': output '{var}' = {v} at t = {t:.9g} s")
                if abs(v) > bound:
                    raise DivergenceError(
                        f"component '{name}': output '{var}' = {v:.6g} exceeds the "
                        f"divergence bound {bound:g} at t = {t:.9g} s")


class StopRequest(Protocol):
    """What tells a run to stop at the end of the current step (a threading.Event fits)."""

    def is_set(self) -> bool: ...


def simulate(
    system: System,
    observers: Sequence[Observer] = (),
    stop: StopRequest | None = None,
    stop_reason: Callable[[], HapticFmuError] | None = None,
    pool: InstancePool | None = None,
) -> RunResult:
    """Run ``system`` to its stop time; observers see every point, and ``finish`` always runs.

    With ``pool`` the FMU instances come from it and go back to it (reset by the next run)
    instead of being extracted for this run and freed after it.

    When ``stop`` is set the run ends after the current step, raising ``stop_reason()``.
    Raises the error that stopped the run (FmuError, DivergenceError, Interrupted) after the
    observers have finished with every point resolved so far.
    """
    exp = system.experiment
    step_ns = round(exp.step * 1e9)
    start_ns = round(exp.start_time * 1e9)
    n_steps = math.floor((exp.stop_time - exp.start_time) / exp.step + 1e-9)
    h = exp.step
    log: list[LogMessage] = []
    result = RunResult(steps=0, end_time_ns=start_ns, outcome="completed", log=log)
    wall_start = time.perf_counter()
    instances: dict[str, FmuInstance] = {}
    started: list[Observer] = []
    current_ns = [start_ns]

    def sink(component: str, status: int, category: str, message: str) -> None:
        log.append(LogMessage(component, status, category, message, current_ns[0]))

    try:
        with contextlib.ExitStack() as scope:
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
                loop = _Loop(system, instances)
                resolve = (loop.resolve_jacobi if exp.master == "jacobi"
                           else loop.resolve_gauss_seidel)
                signals = Signals(loop.signals, tuple(loop.channels), log, start_ns, step_ns)
                for obs in observers:
                    obs.start(system, signals)
                    started.append(obs)
                bound = exp.divergence_bound
                loop_start = time.perf_counter()
                k = 0
                while True:
                    t = exp.start_time + k * h
                    current_ns[0] = start_ns + k * step_ns
                    resolve(k, t)
                    loop.check(t, bound)
                    for obs in started:
                        obs.record(k, current_ns[0])
                    result.steps = k
                    result.end_time_ns = current_ns[0]
                    if k == n_steps:
                        break
                    if stop is not None and stop.is_set():
                        raise stop_reason() if stop_reason else KeyboardInterrupt()
                    loop.step(k, t, h)
                    k += 1
                result.loop_seconds = time.perf_counter() - loop_start
                result.final = {
                    f"{name}.{n}": v for name, port in loop.outputs.items()
                    for n, v in zip(port.names, port.values)
                }
            finally:
                for inst in instances.values():
                    give_back(inst)
    except BaseException as exc:
        result.outcome = outcome_of(exc)
        result.wall_seconds = time.perf_counter() - wall_start
        _finish(started, result)
        raise
    result.wall_seconds = time.perf_counter() - wall_start
    _finish(started, result, raise_errors=True)
    return result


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
