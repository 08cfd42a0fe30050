"""The linear model's word on a run's loop, beside what the recording shows.

Where the scenario's loop is one the analysis models exactly (the 1-DOF sampled-data loop, by
role: ``hapticfmu.analysis.loop.LoopParams``), its spectral radius says whether the loop is
stable, however little the run excited its modes: a 52 Hz mode that grows 1.65x every 0.25 s
can stay invisible in 2 s of a step response. numpy alone (``hapticfmu.analysis.matrices``):
the run imports no python-control or scipy. Where an encoder quantizes the position, the
analysis models nothing, but an oscillation that never decays while the true position moves
less than one count is the quantizer's limit cycle ("hunting"), which is said as such.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

from ..core.roles import Role, by_role, is_six_dof, role_parameters, roles
from ..core.system import System
from ..errors import ScenarioError

# What the loop analysis reads by role (orchestrator.studies.analysable takes the same)
LOOP = (Role.PLANT, Role.WALL)
LOOP_OPTIONAL = (Role.CONTROLLER, Role.DOB, Role.ZOH, Role.HAND, Role.COUPLING)
MARGIN = 1e-9  # a radius within this of 1: a pole on the unit circle (marginal)


@dataclass(frozen=True)
class LinearVerdict:
    """The spectral radius of the loop's exact model and its fastest largest pole."""

    radius: float
    pole: complex
    step: float  # [s]

    @property
    def stable(self) -> bool:
        return self.radius < 1.0 - MARGIN

    @property
    def unstable(self) -> bool:
        return self.radius > 1.0 + MARGIN

    def describe(self) -> str:
        """``"spectral radius 1.0020: a 52 Hz mode grows 1.65x every 0.25 s"``."""
        hz = abs(cmath.phase(self.pole)) / (2.0 * math.pi * self.step)
        mode = f"a {hz:.3g} Hz mode" if hz > 0 else "a non-oscillating mode"
        if self.unstable:
            digits = 0.25 / self.step * math.log10(self.radius)  # (of the growth: may be huge)
            factor = f"{10.0 ** digits:.3g}" if digits < 6 else f"10^{digits:.0f}"
            return (f"spectral radius {self.radius:.4f}: {mode} grows {factor}x every 0.25 s")
        if self.stable:
            return (f"spectral radius {self.radius:.4f}: its slowest mode decays to half in "
                    f"{math.log(0.5) / math.log(self.radius) * self.step:.3g} s")
        return f"spectral radius {self.radius:.12g}: a pole on the unit circle (marginal)"


def linear_verdict(system: System) -> LinearVerdict | None:
    """The exact model's verdict, or None where the analysis does not model the loop (a
    6-DOF or multi-rate loop, a quantizer, a hand, a passivity controller, ...)."""
    from hapticfmu.analysis.loop import LoopParams  # numpy only: see the module's docstring
    from hapticfmu.analysis.matrices import dominant_pole

    try:
        components = by_role(system, "the verdict", LOOP, LOOP_OPTIONAL)
    except ScenarioError:
        return None
    if roles(system).get(Role.PASSIVITY_CONTROL):
        return None  # an energy-dependent damper: not a linear loop
    if is_six_dof(system, components[Role.PLANT]) or any(
            system.components[name].decimation > 1 for name in components.values()):
        return None
    exp = system.experiment
    try:
        loop = LoopParams.from_parameters(role_parameters(system, components), exp.step,
                                          exp.master)
        if loop.hand is not None:
            return None  # (the loop a hand closes is built with scipy)
        pole = dominant_pole(loop)
    except (KeyError, NotImplementedError, ValueError, np.linalg.LinAlgError):
        return None
    return LinearVerdict(abs(pole), pole, exp.step)


def combined(recorded: str, model: LinearVerdict | None) -> str:
    """The run's verdict: the recording's, qualified where the model disagrees with it."""
    if model is None or not (recorded == "stable" or recorded.startswith("unstable: ")):
        return recorded
    if recorded == "stable" and model.unstable:
        return (f"unstable by the linear model ({model.describe()}), though the recording "
                "shows no growth yet: the run excites that mode too little to see it grow in "
                "its time. Trust the model: it is this loop's exact sampled-data equations")
    if recorded.startswith("unstable: ") and model.stable and "diverged" not in recorded:
        return (f"stable by the linear model ({model.describe()}), though the recording "
                f"reads {recorded.removeprefix('unstable: ')}. Trust the model: it is this "
                "loop's exact sampled-data equations; what grew is a transient that has not "
                "decayed yet")
    return recorded


def hunting(v: np.ndarray, x_true: np.ndarray | None, resolution: float,
            name: str) -> str | None:
    """"hunting: ..." where the velocity keeps oscillating over the run's last quarter (its
    swing within 10 % from one eighth to the next) while the true position moves less than
    one count of the encoder; else None."""
    n = len(v)
    if resolution <= 0.0 or x_true is None or n < 64:
        return None
    first, second = v[3 * n // 4:7 * n // 8], v[7 * n // 8:]
    swing = float(np.ptp(second)) if len(second) else 0.0
    if not (swing > 0.0 and swing >= 0.9 * float(np.ptp(first))):  # a limit cycle holds
        return None  # at rest, or decaying
    moved = float(np.ptp(x_true[3 * n // 4:]))
    if not moved < resolution:
        return None
    return (f"stable, hunting: {name} keeps oscillating (by {swing:.3g} m/s peak to peak) "
            f"while the true position moves {moved:.3g} m, below one count of the encoder "
            f"({resolution:g} m): the quantizer's limit cycle, not a growing mode")
