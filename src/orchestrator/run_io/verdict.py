"""A run's verdict: is the loop it ran stable? An observer of the handle's velocity.

The velocities are the plant's (found by role; each of its six axes on a 6-DOF loop). When the
run ends the verdict goes into ``RunResult.verdict``, which the MCAP recorder writes into the
run's metadata and the command line reports: ``"stable"``, ``"unstable: <what grew>"``,
``"not judged: <why>"`` (a run that did not complete, too short, or at rest), or ``""`` for a
loop without a plant. A run longer than ``WINDOW`` points is judged over its last ``WINDOW``
(is it growing now?), so an open-ended paced run keeps a bounded trace. Where the analysis
models the loop, the linear model's verdict goes beside it (``RunResult.linear_verdict``) and
qualifies it where the two disagree; an encoder's hunting is said as such (see
:mod:`.linear_verdict`).
"""

from __future__ import annotations

from array import array
from collections.abc import Callable

import numpy as np

from hapticfmu.models.axis_names import AXES
from hapticfmu.results.growth import growth

from ..core.observers import RunResult, Signals
from ..core.roles import Role, is_six_dof, roles
from ..core.system import System
from .linear_verdict import combined, hunting, linear_verdict

MIN_SAMPLES = 16  # fewer cannot show a trend
WINDOW = 600_000  # points judged at most: 10 min at 1 kHz, 4.8 MB an axis (twice, before a trim)


class StabilityWatch:
    """Keeps the handle velocities of every recorded point; says at the end if one grows.
    Lifecycle: as every observer's (start, record..., finish); put it before the recorder."""

    def __init__(self, window: int = WINDOW, tuned: Callable[[], bool] | None = None) -> None:
        """``tuned``: True once parameters changed live (the linear model, of the
        scenario's values, then says nothing)."""
        self.window = window
        self.names: list[str] = []
        self._sources: list[tuple[object, int]] = []
        self._samples: list[array] = []
        self._tuned = tuned
        self._system: System | None = None
        self._position: tuple[object, int] | None = None  # the true position, for hunting
        self._resolution = 0.0

    def start(self, system: System, signals: Signals) -> None:
        plant = roles(system).get(Role.PLANT, [])
        self.names = []
        if len(plant) == 1:
            axes = [f"_{a}" for a in AXES] if is_six_dof(system, plant[0]) else [""]
            self.names = [f"{plant[0]}.v{axis}" for axis in axes]
        self._sources, self.units = [], []
        for name in self.names:
            for channel in signals.channels:
                for j, field in enumerate(channel.port.names):
                    if f"{channel.component}.{field}" == name:
                        self._sources.append((channel.port.values, j))
                        variable = system.components[channel.component].variables[field]
                        self.units.append(variable.unit or "")
        self._samples = [array("d") for _ in self._sources]
        self._system = system
        self._watch_hunting(system, signals, plant)

    def _watch_hunting(self, system: System, signals: Signals, plant: list[str]) -> None:
        """An encoder that quantizes (plant.resolution > 0): its true position is kept too."""
        self._position, self._resolution = None, 0.0
        if len(self.names) != 1:
            return
        resolution = system.parameter_values().get(f"{plant[0]}.resolution")
        try:
            self._resolution = float(resolution) if resolution is not None else 0.0
        except ValueError:
            return
        for channel in signals.channels:
            if channel.component == plant[0] and "x_true" in channel.port.names:
                self._position = (channel.port.values, channel.port.names.index("x_true"))
        if self._position is not None and self._resolution > 0.0:
            self._sources.append(self._position)
            self._samples.append(array("d"))

    def record(self, k: int, time_ns: int) -> None:
        for (values, j), samples in zip(self._sources, self._samples):
            samples.append(values[j])  # type: ignore[index]
        if k and not k % self.window:  # keep the last window (and up to as much again)
            for samples in self._samples:
                del samples[:max(0, len(samples) - self.window)]

    def finish(self, result: RunResult) -> None:
        recorded = self.verdict(result.outcome)
        model = None
        if self._system is not None and recorded and not recorded.startswith("not judged") \
                and not (self._tuned is not None and self._tuned()):
            model = linear_verdict(self._system)
        result.linear_verdict = model.describe() if model is not None else ""
        result.verdict = combined(recorded, model)
        if recorded == "stable" and len(self._samples) == 2:
            v, x = (np.frombuffer(s, dtype=float)[-self.window:] for s in self._samples)
            result.verdict = hunting(v, x, self._resolution, self.names[0]) or result.verdict

    def verdict(self, outcome: str) -> str:
        """``"stable"``, ``"unstable: ..."``, ``"not judged: ..."``, or ``""`` (no plant)."""
        if not self._sources or len(self._sources) < len(self.names):
            return ""
        if outcome.startswith("diverged"):
            return f"unstable: {outcome}"
        if outcome != "completed":
            return "not judged: the run did not complete"
        records = [np.frombuffer(s, dtype=float)[-self.window:]
                   for s in self._samples[:len(self.names)]]
        if len(records[0]) < MIN_SAMPLES:
            return f"not judged: fewer than {MIN_SAMPLES} steps recorded"
        if not any(np.abs(r).max() > 0.0 for r in records):
            return "not judged: the handle did not move"
        growing = [(seen, name, unit) for name, unit, record in
                   zip(self.names, self.units, records) if (seen := growth(record)).growing]
        if not growing:
            return "stable"
        seen, name, unit = max(growing, key=lambda g: g[0].last / max(g[0].first, 1e-300))
        return f"unstable: {seen.describe(name, unit)}"  # the fastest growing
