"""The transparency controller C(s) = Bc + Kc/s of Eq. 13."""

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
class ControllerParams:
    Bc: float = param(0.0, "N.s/m", "Velocity feedback gain", tunable=True)
    Kc: float = param(0.0, "N/m", "Position feedback gain (the paper sets it to 0)")
    velocity_from_position: bool = velocity_option()
    velocity_cutoff: float = velocity_cutoff_option()


class Controller:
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

    STATE = ("_velocity",)

    def __init__(self, params: ControllerParams) -> None:
        self.p = params
        self._velocity = VelocityEstimate(params.velocity_from_position, params.velocity_cutoff)

    def retune(self, params: ControllerParams) -> None:
        """A new Bc from the next output on; the velocity estimate's state is kept."""
        self.p = params

    def reset(self, t0: float) -> None:
        self._velocity.reset()

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return self.evaluate(t, u)[0]

    def evaluate(self, t: float, u: Sequence[float]) -> tuple[tuple[float, ...], float]:
        """The outputs, and the velocity estimate ``commit`` takes (see :mod:`.base`)."""
        x = u[0]
        p = self.p
        v = self._velocity.value(x, u[1])
        f_c = -p.Bc * v - p.Kc * x
        return (u[2] + f_c, f_c), v

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        self._velocity.commit(u[0], u[1], dt)

    def commit(self, t: float, dt: float, u: Sequence[float], memo: float) -> None:
        """``advance``, with the memo of ``evaluate`` at these inputs and this state."""
        self._velocity.commit(u[0], u[1], dt, memo)
