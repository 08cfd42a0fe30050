"""The transparency controller C(s) = Bc + Kc/s of Eq. 13."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param
from .base import (
    SAMPLED_POSITION,
    SAMPLED_VELOCITY,
    VelocityFeedback,
    velocity_cutoff_option,
    velocity_option,
)


@dataclass(frozen=True)
class ControllerParams:
    Bc: float = param(0.0, "N.s/m", "Velocity feedback gain", tunable=True)
    Kc: float = param(0.0, "N/m", "Position feedback gain (the paper sets it to 0)")
    velocity_from_position: bool = velocity_option()
    velocity_cutoff: float = velocity_cutoff_option()


class Controller(VelocityFeedback[ControllerParams]):
    """Adds F_c = -(Bc v + Kc x) to the wall's force: F = F_in + F_c (Fig. 7: V(s) + C(s))."""

    Params = ControllerParams
    DESCRIPTION = "Transparency controller C(s) = Bc + Kc/s (Eq. 13), added to the wall force"
    INPUTS = (
        SAMPLED_POSITION,
        SAMPLED_VELOCITY,
        Signal("F_in", "input", "N", "Force from the virtual environment (the wall)"),
    )
    OUTPUTS = (
        Signal("F", "output", "N", "Total force command F_in + F_c", depends_on=("x", "v", "F_in")),
        Signal("F_c", "output", "N", "The controller's own force -(Bc v + Kc x)",
               depends_on=("x", "v")),
    )

    def law(self, x: float, v: float, u: Sequence[float]) -> tuple[float, ...]:
        p = self.p
        f_c = -p.Bc * v - p.Kc * x
        return (u[2] + f_c, f_c)
