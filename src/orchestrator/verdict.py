"""A run's verdict: is the loop it ran stable? An observer of the handle's velocity.

The velocities are the plant's (found by role; each of its six axes on a 6-DOF loop). When the
run ends the verdict goes into ``RunResult.verdict``, which the MCAP recorder writes into the
run's metadata and the command line reports: ``"stable"``, ``"unstable: <what grew>"``,
``"not judged: <why>"`` (a run that did not complete, too short, or at rest), or ``""`` for a
loop without a plant. A run longer than ``WINDOW`` points is judged over its last ``WINDOW``
(is it growing now?), so an open-ended paced run keeps a bounded trace.
"""

from __future__ import annotations

from array import array

import numpy as np

from hapticfmu.models.axis_names import AXES
from hapticfmu.results.growth import growth

from .master import RunResult, Signals
from .roles import Role, is_six_dof, roles
from .system import System

MIN_SAMPLES = 16  # fewer cannot show a trend
WINDOW = 600_000  # points judged at most: 10 min at 1 kHz, 4.8 MB an axis (twice, before a trim)


class StabilityWatch:
    """Keeps the handle velocities of every recorded point; says at the end if one grows.
    Lifecycle: as every observer's (start, record..., finish); put it before the recorder."""

    def __init__(self, window: int = WINDOW) -> None:
        self.window = window
        self.names: list[str] = []
        self._sources: list[tuple[object, int]] = []
        self._samples: list[array] = []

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

    def record(self, k: int, time_ns: int) -> None:
        for (values, j), samples in zip(self._sources, self._samples):
            samples.append(values[j])  # type: ignore[index]
        if k and not k % self.window:  # keep the last window (and up to as much again)
            for samples in self._samples:
                del samples[:max(0, len(samples) - self.window)]

    def finish(self, result: RunResult) -> None:
        result.verdict = self.verdict(result.outcome)

    def verdict(self, outcome: str) -> str:
        """``"stable"``, ``"unstable: ..."``, ``"not judged: ..."``, or ``""`` (no plant)."""
        if not self._sources or len(self._sources) != len(self.names):
            return ""
        if outcome.startswith("diverged"):
            return f"unstable: {outcome}"
        if outcome != "completed":
            return "not judged: the run did not complete"
        records = [np.frombuffer(s, dtype=float)[-self.window:] for s in self._samples]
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
