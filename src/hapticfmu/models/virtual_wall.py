"""The virtual wall V(s) = (K + Bs)/s of Eq. 8, acting on the handle's motion."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param
from .base import (
    SAMPLED_POSITION,
    SAMPLED_VELOCITY,
    VelocityEstimate,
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


class VirtualWall:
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

    STATE = ("_velocity",)

    def __init__(self, params: VirtualWallParams) -> None:
        self.p = params
        self._velocity = VelocityEstimate(params.velocity_from_position, params.velocity_cutoff)

    def reset(self, t0: float) -> None:
        self._velocity.reset()

    def retune(self, params: VirtualWallParams) -> None:
        """New K and B from the next output on; the velocity estimate's state is kept."""
        self.p = params

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return self.evaluate(t, u)[0]

    def evaluate(self, t: float, u: Sequence[float]) -> tuple[tuple[float, ...], float]:
        """The outputs, and the velocity estimate ``commit`` takes (see :mod:`.base`)."""
        x = u[0]
        p = self.p
        v = self._velocity.value(x, u[1])
        penetration = x - p.x_w
        if p.unilateral and penetration <= 0.0:
            return (0.0,), v
        return (-p.K * penetration - p.B * v,), v

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        self._velocity.commit(u[0], u[1], dt)

    def commit(self, t: float, dt: float, u: Sequence[float], memo: float) -> None:
        """``advance``, with the memo of ``evaluate`` at these inputs and this state."""
        self._velocity.commit(u[0], u[1], dt, memo)
