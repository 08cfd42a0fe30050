"""What a run shows and takes from outside the step: its signals, result and log, the
observer, pace, tune and stop protocols, a recorder's row tap, and the in-memory recorder."""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .fmu import FmuInstance, RealPort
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
    """Sees every resolved communication point. Lifecycle: start, record..., finish.

    An observer may also offer ``row_tap() -> RowTap | None``: the master then writes its rows
    at the points the tap asks for instead of calling ``record``."""

    def start(self, system: System, signals: Signals) -> None: ...

    def record(self, k: int, time_ns: int) -> None: ...

    def finish(self, result: RunResult) -> None: ...


@dataclass(frozen=True)
class RowTap:
    """Rows the master writes for an observer, in C or in its Python reference.

    ``block`` holds ``count`` rows of ``width`` doubles, each [k, every Real output...
    (``Signals.values``' order), then ``extra``'s values], kept at every point k with
    ``k % every == 0`` and at the last point of a completed run. ``filled(rows, last_k)`` is
    called when its first ``rows`` rows hold the points kept up to ``last_k`` (the block is
    full, an FMU logged, or the run ended; rows may be 0); the block is then refilled from its
    first row.
    """

    block: ctypes.Array
    width: int
    count: int
    filled: Callable[[int, int], None]
    every: int = 1
    extra: ctypes.Array | None = None  # copied after the signals (the pacer's values)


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
