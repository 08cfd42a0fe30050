"""Virtual coupling (Adams & Hannaford, "Stable haptic interaction with virtual environments",
IEEE Trans. Robotics and Automation 15(3), 1999): a spring-damper between the device and a
virtual tool (the proxy) on which the virtual environment acts.

The device feels only the coupling, F = -K_vc (x - x_e) - B_vc (v - v_e): with any passive
environment behind it, the display is passive when the coupling alone is (b > K_vc T/2 +
|B_vc| for the backward-difference velocity), and the wall's stiffness is felt in series with
the coupling's. A wall sampled once a step on the tool is itself passive only below about
2 (B_vc + B) / T.
The proxy (mass m_e) is integrated exactly over each step with the device's sample and the
environment's force held.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param
from .base import SAMPLED_POSITION, SAMPLED_VELOCITY, VelocityEstimate, velocity_option
from .linear import zoh


@dataclass(frozen=True)
class CouplingParams:
    K_vc: float = param(1000.0, "N/m", "Coupling stiffness", min=0.0)
    B_vc: float = param(1.0, "N.s/m", "Coupling damping")
    m_e: float = param(0.05, "kg", "Mass of the virtual tool the environment acts on",
                       min=1e-9)
    velocity_from_position: bool = velocity_option()


class VirtualCoupling:
    """Inputs: the device's sampled motion and the environment's force on the proxy; outputs:
    the force on the device and the proxy's motion (for the environment)."""

    Params = CouplingParams
    DESCRIPTION = "Virtual coupling: spring-damper between device and a virtual tool"
    INPUTS = (
        SAMPLED_POSITION,
        SAMPLED_VELOCITY,
        Signal("F_env", "input", "N", "Force of the virtual environment on the virtual tool"),
    )
    OUTPUTS = (
        Signal("F", "output", "N", "Coupling force on the device", depends_on=("x", "v")),
        Signal("x_e", "output", "m", "Position of the virtual tool"),
        Signal("v_e", "output", "m/s", "Velocity of the virtual tool"),
    )

    # _phi, _gamma: the proxy's exact step for the step size _h
    STATE = ("_velocity", "x_e", "v_e", "_h", "_phi", "_gamma")

    def __init__(self, params: CouplingParams) -> None:
        self.p = params
        self._velocity = VelocityEstimate(params.velocity_from_position)
        self._h = -1.0
        self._phi: list[list[float]] = []
        self._gamma: list[list[float]] = []
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self.x_e = 0.0
        self.v_e = 0.0
        self._velocity.reset()

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        v = self._velocity.value(u[0], u[1])
        force = -self.p.K_vc * (u[0] - self.x_e) - self.p.B_vc * (v - self.v_e)
        return (force, self.x_e, self.v_e)

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        if dt != self._h:
            p = self.p
            a = [[0.0, 1.0], [-p.K_vc / p.m_e, -p.B_vc / p.m_e]]
            b = [[0.0, 0.0, 0.0], [p.K_vc / p.m_e, p.B_vc / p.m_e, 1.0 / p.m_e]]
            self._phi, self._gamma = zoh(a, b, dt)
            self._h = dt
        held = (u[0], self._velocity.value(u[0], u[1]), u[2])
        state = (self.x_e, self.v_e)
        self.x_e, self.v_e = (
            sum(f * s for f, s in zip(self._phi[i], state))
            + sum(g * w for g, w in zip(self._gamma[i], held)) for i in (0, 1))
        self._velocity.commit(u[0], u[1], dt)
