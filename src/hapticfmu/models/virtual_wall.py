"""The virtual wall V(s) = (K + Bs)/s of Eq. 8, acting on the handle's motion."""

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
class VirtualWallParams:
    K: float = param(200.0, "N/m", "Wall stiffness", min=0.0, tunable=True)
    B: float = param(1.0, "N.s/m", "Wall damping", tunable=True)
    x_w: float = param(0.0, "m", "Wall position")
    unilateral: bool = param(False, "1", "Push only while x > x_w (else bilateral spring-damper)")
    velocity_from_position: bool = velocity_option()
    velocity_cutoff: float = velocity_cutoff_option()


class VirtualWall(VelocityFeedback[VirtualWallParams]):
    """F = -K (x - x_w) - B v; with ``unilateral`` only while the handle penetrates (x > x_w)."""

    Params = VirtualWallParams
    DESCRIPTION = "Virtual wall: spring-damper V(s) = (K + B s)/s (Eq. 8)"
    INPUTS = (
        SAMPLED_POSITION,
        SAMPLED_VELOCITY,
    )
    OUTPUTS = (
        Signal("F", "output", "N", "Wall force on the handle", depends_on=("x", "v")),
    )

    def law(self, x: float, v: float, u: Sequence[float]) -> tuple[float, ...]:
        p = self.p
        penetration = x - p.x_w
        if p.unilateral and penetration <= 0.0:
            return (0.0,)
        return (-p.K * penetration - p.B * v,)
