"""The master's state at a communication point: what a run needs to continue from it.

A run saved at point t_k = t0 + k h (after t_k is resolved and recorded, and the tunings asked
for during it applied) continues with the step from t_k: the same calls with the same values
as the uninterrupted run, so its points after t_k are the same to the bit. What that takes:

- every FMU's whole state (its own time, parameters, the inputs last set: Jacobi's latched
  values and Gauss-Seidel's late ones, its model's memories), serialized by the FMU;
- every Real output at t_k (``Loop.signals``): the values the next point's connections read
  where their source is not resolved again first (a slower component's held outputs);
- k itself, from which time (t0 + k h, never re-based) and the multi-rate phase (k mod each
  decimation) follow.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import FmuError, ScenarioError
from .plans import Loop
from .system import System


@dataclass(frozen=True)
class MasterState:
    """The state of a run at point ``k``: it continues with the step from t_k."""

    k: int
    signals: tuple[float, ...]  # every Real output at t_k, in Loop.signals' order
    signal_names: tuple[str, ...]  # "component.variable" of each
    fmus: Mapping[str, bytes]  # component -> its FMU's serialized state


@dataclass(frozen=True)
class SavePoint:
    """Take the run's state at point ``k`` and hand it to ``taken`` (which may write it)."""

    k: int
    taken: Callable[[MasterState], None]


@dataclass(frozen=True)
class Resume:
    """Continue a saved run: its ``state``, and ``tunings`` (``"component.parameter"`` ->
    value, tunable ones) applied after the restore, before the step from the saved point."""

    state: MasterState
    tunings: Mapping[str, float] = field(default_factory=dict)


class SavingTune:
    """The master's tuner, which also takes the run's state at the save point: after that
    point's own tunings (it is asked between recording t_k and stepping from it), or at the
    end when the save point is the last."""

    def __init__(self, inner: Any, save: SavePoint, loop: Loop, current_ns: list[int],
                 start_ns: int, step_ns: int) -> None:
        self._inner = inner
        self._save = save
        self._loop = loop
        self._current_ns = current_ns
        self._save_ns = start_ns + save.k * step_ns
        self._done = False

    def pending(self) -> bool:
        return (self._current_ns[0] == self._save_ns and not self._done) or (
            self._inner is not None and self._inner.pending())

    def apply(self, instances: Mapping[str, Any], time_ns: int, log: list) -> None:
        if self._inner is not None and self._inner.pending():
            self._inner.apply(instances, time_ns, log)
        if self._current_ns[0] == self._save_ns and not self._done:
            self._taken()

    def at_end(self, k: int) -> None:
        if k == self._save.k and not self._done:
            self._taken()

    def _taken(self) -> None:
        self._done = True
        self._save.taken(take(self._loop, self._save.k))


def signal_names(loop: Loop) -> tuple[str, ...]:
    return tuple(f"{name}.{n}" for name, port in loop.outputs.items() for n in port.names)


def take(loop: Loop, k: int) -> MasterState:
    """The state of ``loop``'s run at point k (resolved, not yet stepped from)."""
    return MasterState(k, tuple(loop.signals), signal_names(loop),
                       {name: inst.get_state() for name, inst in loop.instances.items()})


def put(loop: Loop, state: MasterState) -> None:
    """Restore ``state`` into a run of the same system, its instances initialized: each FMU
    from its bytes, the outputs into the buffer the plans point into (in place)."""
    names = signal_names(loop)
    if names != state.signal_names:
        raise FmuError(f"the saved outputs ({len(state.signal_names)}) are not this run's "
                       f"({len(names)}): {_first_difference(state.signal_names, names)}")
    if set(state.fmus) != set(loop.instances):
        raise FmuError(f"the saved FMU states are of components {', '.join(sorted(state.fmus))}"
                       f", this run has {', '.join(sorted(loop.instances))}")
    for name, inst in loop.instances.items():
        inst.set_state(state.fmus[name])
    struct.pack_into(f"={len(names)}d", loop.signals, 0, *state.signals)


def _first_difference(saved: tuple[str, ...], ours: tuple[str, ...]) -> str:
    for a, b in zip(saved, ours):
        if a != b:
            return f"saved {a}, here {b}"
    return "saved " + ", ".join(saved[len(ours):]) if len(saved) > len(ours) else \
        "here " + ", ".join(ours[len(saved):])


def check(system: System, save: SavePoint | None, resume: Resume | None) -> None:
    """Raise ScenarioError unless the run can continue from ``resume`` and save at ``save``."""
    exp = system.experiment
    n_steps = math.floor((exp.stop_time - exp.start_time) / exp.step + 1e-9)
    if resume is not None and not resume.state.k < n_steps:
        raise ScenarioError(f"the stop time {exp.stop_time:g} s is not after the saved point "
                            f"(t = {exp.start_time + resume.state.k * exp.step:.9g} s)")
    first = resume.state.k + 1 if resume is not None else 0
    if save is not None and not first <= save.k <= n_steps:
        raise ScenarioError(f"the state can be saved at points {first} to {n_steps} of this "
                            f"run, not at point {save.k}")
