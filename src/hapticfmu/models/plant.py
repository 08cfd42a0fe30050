"""The 1-DOF haptic device of Eq. 6: m dv/dt + b v = F_a + F_h + load."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param


@dataclass(frozen=True)
class Plant1DOFParams:
    m: float = param(0.6576, "kg", "Moving mass of the device", min=1e-9)
    b: float = param(1.566, "N.s/m", "Viscous friction of the device", min=0.0)
    load: float = param(
        0.0, "N", "Constant equivalent disturbance force on the device (gravity), +x positive"
    )
    x0: float = param(0.0, "m", "Initial position")
    v0: float = param(0.0, "m/s", "Initial velocity")


class Plant1DOF:
    """The device as a mass-damper, integrated exactly over each step for a held force.

    With a = b/m and the total force u = F_a + F_h + load held over a step h, the exact
    solution (the ZOH discretization, i.e. the matrix exponential of the 2-state system) is

        v(h) = v e^{-ah} + (u/b)(1 - e^{-ah})
        x(h) = x + (u/b) h + (v - u/b)(1 - e^{-ah}) / a

    and, for b = 0, the constant-acceleration parabola.
    """

    Params = Plant1DOFParams
    DESCRIPTION = "1-DOF haptic device: mass-damper with a constant load (Eq. 6)"
    INPUTS = (
        Signal("F_a", "input", "N", "Actuator force after the DAC, +x positive"),
        Signal("F_h", "input", "N", "Force the human applies to the handle, +x positive"),
    )
    OUTPUTS = (
        Signal("x", "output", "m", "Handle position along the device axis"),
        Signal("v", "output", "m/s", "Handle velocity along the device axis"),
    )

    def __init__(self, params: Plant1DOFParams) -> None:
        self.p = params
        self._h = -1.0
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self.x = self.p.x0
        self.v = self.p.v0

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return (self.x, self.v)

    def _coefficients(self, h: float) -> None:
        m, b = self.p.m, self.p.b
        self._h = h
        if b > 0.0:
            a = b / m
            one_minus_e = -math.expm1(-a * h)
            # x(h) = x + c_xv v + c_xu u ; v(h) = e v + c_vu u
            self._e = 1.0 - one_minus_e
            self._c_vu = one_minus_e / b
            self._c_xv = one_minus_e / a
            self._c_xu = (h - one_minus_e / a) / b
        else:
            self._e = 1.0
            self._c_vu = h / m
            self._c_xv = h
            self._c_xu = h * h / (2.0 * m)

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        if dt != self._h:
            self._coefficients(dt)
        force = u[0] + u[1] + self.p.load
        x, v = self.x, self.v
        self.x = x + self._c_xv * v + self._c_xu * force
        self.v = self._e * v + self._c_vu * force
