"""What a live client may change while a run goes on, and why a request is refused.

One table for both sides of the live view: the recording process answers a client's
``setParameters`` at once with it (the validated value, or a refusal), and the run process
checks it again before applying a change between two steps (``orchestrator.run_io.tuning``). Ranges
are physical, not stability limits: a stiffness or a damping below 0 adds energy (an active
element), which a run allows only when started with ``--allow-active``; the FMU's declared
range always holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

# Units of passive elements: a live value below 0 makes them active (they add energy).
STIFFNESS_UNITS = ("N/m", "N.m/rad")
DAMPING_UNITS = ("N.s/m", "N.m.s/rad")


@dataclass(frozen=True)
class Range:
    """A tunable's allowed values [its unit], and where the limit comes from."""

    low: float = -math.inf
    high: float = math.inf
    why: str = ""

    def holds(self, value: float) -> bool:
        return self.low <= value <= self.high


@dataclass(frozen=True)
class Tunables:
    """``values``: each tunable's current value; ``ranges``: its limits; ``fixed``: the
    parameters that exist but take no change while running (``plant.m``)."""

    values: dict[str, float]
    ranges: dict[str, Range] = field(default_factory=dict)
    fixed: frozenset[str] = frozenset()

    def refusal(self, name: str, value: object) -> str:
        """Why ``name = value`` is refused, or "" if it may be applied."""
        if name not in self.values:
            if name in self.fixed:
                return (f"{name}: not tunable while the run goes on (it is set before: "
                        f"--set {name}=VALUE)")
            return (f"{name}: no such tunable parameter (tunable: "
                    f"{', '.join(self.values) or 'none'})")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"{name} = {value!r}: not a number"
        if not math.isfinite(value):
            return f"{name} = {value!r}: not a finite number"
        limits = self.ranges.get(name, Range())
        if not limits.holds(float(value)):
            return (f"{name} = {float(value)!r}: outside [{limits.low:g}, "
                    f"{limits.high:g}]{f' ({limits.why})' if limits.why else ''}")
        return ""

    def to_json(self) -> dict:
        return {"values": self.values, "fixed": sorted(self.fixed),
                "ranges": {n: [r.low if math.isfinite(r.low) else None,
                               r.high if math.isfinite(r.high) else None, r.why]
                           for n, r in self.ranges.items()}}

    @classmethod
    def from_json(cls, data: dict) -> Tunables:
        ranges = {n: Range(-math.inf if low is None else low, math.inf if high is None else high,
                           why) for n, (low, high, why) in data.get("ranges", {}).items()}
        return cls(dict(data.get("values", {})), ranges, frozenset(data.get("fixed", ())))


def physical_range(unit: str, low: float | None, high: float | None,
                   allow_active: bool = False) -> Range:
    """The live range of a tunable of ``unit`` whose FMU declares [low, high]."""
    declared = Range(-math.inf if low is None else low, math.inf if high is None else high,
                     "the FMU's declared range")
    passive = "a stiffness" if unit in STIFFNESS_UNITS else \
        "a damping" if unit in DAMPING_UNITS else None
    if passive is None or allow_active or declared.low >= 0.0:
        return declared
    return Range(0.0, declared.high, f"{passive} below 0 adds energy: run with "
                                     "--allow-active to allow it")
