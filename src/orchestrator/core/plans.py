"""The master's plans: the FMI calls of one run, planned once, made with one check (the
Python reference of the hot path; ``orchestrator.core.stepper`` makes the same calls from C).

A run is a few plans, each a tuple of :class:`FmiCall`: the raw ctypes function, its arguments
bound once (the instance's handle, the value references and values of a pre-built port), and
the values to copy into its input buffer first. Resolving a point with Gauss-Seidel or Jacobi,
and stepping every FMU, are each ``loop.run(plan)``: the one place where an FMI status is
checked and turned into the FMU's error. Time reaches the step calls through one
``ctypes.c_double`` set once a point. FMI 2 and FMI 3 FMUs run in one plan: each call is its
version's (``FmuInstance.hot``), with its version's arguments.

Multi-rate: a component with decimation n is resolved and stepped (by n h) only at base steps
k with k % n == 0, and its outputs hold in between. The C stepper tests ``k % n`` per call;
in Python each plan has a version for every
residue of k modulo the decimations' least common multiple (``Plans.at(k)``); with one rate
there is one, and the hot path computes no modulo. Coprime decimations make that period huge
(2.9, 3.1, 3.7 and 4.1 ms on a 0.1 ms base: 1.36 M versions), so above ``PERIOD_CAP`` the
calls due are picked per base step (``k % n`` per call) instead: the same calls, in the same
order.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from typing import Any, Callable, NamedTuple

from fmpy.fmi2 import fmi2Real

from ..errors import DivergenceError
from .fmu import FmuInstance, RealPort
from .stepper import WARNING
from .system import System, kind


class Copy(NamedTuple):
    """``destination[i] = source[j]`` before a call: one connection's value."""

    destination: ctypes.Array
    i: int
    source: ctypes.Array
    j: int


class FmiCall(NamedTuple):
    """One raw FMI call of the hot path, bound once per run."""

    copies: tuple[Copy, ...]  # into the call's input buffer, before it
    function: Callable[..., int]  # the ctypes function, returning an FMI status
    args: tuple[Any, ...]
    instance: FmuInstance
    name: str  # "fmi2SetReal", "fmi3DoStep", ... in errors


PERIOD_CAP = 4096  # the most versions a plan is planned in; above, picked per base step


class Plans:
    """A plan in a version for each residue of the base step k modulo ``period``: the calls
    due at that k (a component of decimation n is due when k % n == 0). With a period above
    ``PERIOD_CAP`` no version is kept (``by_residue`` is empty) and ``at(k)`` picks the calls
    due at k from ``calls``, in the same order."""

    def __init__(self, calls: Sequence[tuple[int, FmiCall]]) -> None:
        self.calls = tuple(calls)
        self.period = math.lcm(*(n for n, _ in calls)) if calls else 1
        self.by_residue: tuple[tuple[FmiCall, ...], ...] = ()
        self.at: Callable[[int], tuple[FmiCall, ...]] = self._due
        if self.period <= PERIOD_CAP:
            self.by_residue = tuple(self._due(r) for r in range(self.period))
            self.at = self._planned

    def _planned(self, k: int) -> tuple[FmiCall, ...]:
        return self.by_residue[k % self.period]

    def _due(self, k: int) -> tuple[FmiCall, ...]:
        return tuple(call for n, call in self.calls if not k % n)


class Loop:
    """The plans of one run over ``instances`` (already initialized) of ``system``.

    ``signals`` holds every Real output, component by component (``outputs[name]`` is each
    one's slice as a port); ``gauss_seidel``, ``jacobi`` and ``steps`` are the plans
    (:class:`Plans`; ``loop.run(loop.steps.at(k))`` steps the FMUs due at base step k).
    """

    def __init__(self, system: System, instances: dict[str, FmuInstance]) -> None:
        self.now = fmi2Real(system.experiment.start_time)  # the time of the current point
        self.instances = instances
        names = {name: _reals(system, name) for name in instances}
        self.signals = (fmi2Real * sum(len(n) for n in names.values()))()
        self._signal_memory = memoryview(self.signals).cast("B").cast("d")
        self.outputs: dict[str, RealPort] = {}
        self.offsets: dict[str, int] = {}  # where each one's outputs start in signals
        offset = 0
        for name, inst in instances.items():
            self.outputs[name] = inst.real_port(names[name], self.signals, offset)
            self.offsets[name] = offset
            offset += self.outputs[name].n
        self.gauss_seidel, self.jacobi, self.steps = _plans(system, instances, self)
        self._fmi3 = any(inst.fmi == 3 for inst in instances.values())  # see run
        # checked in evaluation order, so a NaN is blamed on the component that produced it
        self.checked = [(name, self.outputs[name]) for name in system.evaluation_order]
        self.bounds = [
            (comp, var, limit, self.outputs[comp].values, self.outputs[comp].names.index(var))
            for comp, var, limit in system.bounds
        ]
        # the same bounds as indices into signals, for the C side
        self.limits = [(self.offsets[comp] + j, limit) for comp, _, limit, _, j in self.bounds]

    def run(self, plan: Sequence[FmiCall]) -> None:
        """Make the calls of ``plan``, each after its copies; a status worse than a warning,
        or an fmi3DoStep asking to terminate the simulation, raises the FMU's error (the one
        check of the hot path)."""
        for copies, function, args, instance, name in plan:
            if copies:
                for destination, i, source, j in copies:
                    destination[i] = source[j]
            if (status := function(*args)) > WARNING:
                raise instance.failure(name, status, self.now.value)
            if self._fmi3 and name == "fmi3DoStep" and instance.step_outputs[1].value:
                raise instance.failure(name, status, self.now.value)  # terminateSimulation

    def check(self, t: float, bound: float) -> None:
        """Raise DivergenceError if an output is non-finite or beyond ``bound`` or its own
        bound at t: the Python reference of stepper.c's test (NaN fails ``<=``)."""
        if not (all(abs(v) <= bound for v in self._signal_memory)
                and all(not abs(values[j]) > limit for _, _, limit, values, j in self.bounds)):
            self.diverged(t, bound)

    def diverged(self, t: float, bound: float) -> None:
        """Raise the DivergenceError of point t, naming the first output out of its bound."""
        self.blame(t, bound)
        self.check_bounds(t)
        raise DivergenceError(f"an output beyond its bound at t = {t:.9g} s")  # (not reached)

    def check_bounds(self, t: float) -> None:
        """Raise DivergenceError if an output is beyond its own bound (``System.bounds``)."""
        for comp, var, limit, values, j in self.bounds:
            if abs(values[j]) > limit:
                raise DivergenceError(
                    f"component '{comp}': output '{var}' = {values[j]:.6g} exceeds its bound "
                    f"{limit:g} at t = {t:.9g} s")

    def blame(self, t: float, bound: float) -> None:
        """Raise DivergenceError for the first output that is non-finite or beyond ``bound``."""
        for name, port in self.checked:
            for var, v in zip(port.names, port.values):
                if not math.isfinite(v):
                    raise DivergenceError(
                        f"component '{name}': output '{var}' = {v} at t = {t:.9g} s")
                if abs(v) > bound:
                    raise DivergenceError(
                        f"component '{name}': output '{var}' = {v:.6g} exceeds the "
                        f"divergence bound {bound:g} at t = {t:.9g} s")


def _reals(system: System, name: str) -> list[str]:
    comp = system.components[name]
    return [n for n in comp.outputs if kind(comp.variables[n]) == "Real"]


def _plans(system: System, instances: dict[str, FmuInstance], loop: Loop) -> tuple[Plans, ...]:
    """(Gauss-Seidel resolve, Jacobi resolve, steps). Gauss-Seidel: in evaluation order, each
    component gets the inputs its outputs depend on directly from components resolved before
    it, then its outputs are read; the inputs whose sources resolve later are set at the end.
    Jacobi: every output is read, then every input set."""
    position = {name: i for i, name in enumerate(system.evaluation_order)}
    by_destination: dict[str, list] = {name: [] for name in system.evaluation_order}
    for c in system.connections:
        by_destination[c.dst].append(c)
    resolve, late, gets, sets, steps = [], [], [], [], []
    h = system.experiment.step
    for name in system.evaluation_order:
        comp, inst = system.components[name], instances[name]
        n = comp.decimation
        early = [c for c in by_destination[name]
                 if comp.feedthrough and position[c.src] < position[name]]
        rest = [c for c in by_destination[name] if c not in early]
        get = (n, _real_call((), inst, inst.hot.get_reals, loop.outputs[name],
                             inst.hot.names[0]))
        if early:
            resolve.append((n, _set_call(inst, early, loop)))
        resolve.append(get)
        if rest:
            late.append((n, _set_call(inst, rest, loop)))
        gets.append(get)
        if by_destination[name]:
            sets.append((n, _set_call(inst, by_destination[name], loop)))
        steps.append((n, FmiCall((), inst.hot.do_step, inst.step_args(loop.now, n * h), inst,
                                 inst.hot.names[2])))
    return Plans(resolve + late), Plans(gets + sets), Plans(steps)


def _set_call(inst: FmuInstance, connections, loop: Loop) -> FmiCall:
    port = inst.real_port([c.dst_var for c in connections])
    copies = tuple(Copy(port.values, i, loop.outputs[c.src].values,
                        loop.outputs[c.src].names.index(c.src_var))
                   for i, c in enumerate(connections))
    return _real_call(copies, inst, inst.hot.set_reals, port, inst.hot.names[1])


def _real_call(copies: tuple[Copy, ...], inst: FmuInstance, function, port: RealPort,
               name: str) -> FmiCall:
    return FmiCall(copies, function, inst.value_args(port), inst, name)
