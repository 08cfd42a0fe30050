"""The 1-DOF haptic device of Eq. 6: m dv/dt + b v = F_a + F_h + load, with optional Coulomb
friction and a quantizing position encoder."""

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
    f_coulomb: float = param(0.0, "N", "Coulomb friction force: -f_coulomb sign(v) while "
                             "sliding, sticks while the other forces are within it", min=0.0)
    resolution: float = param(0.0, "m", "Encoder resolution: x is the count floor(x_true/"
                              "resolution) times resolution; 0 is an ideal sensor", min=0.0)


def _exact_step(m: float, b: float, h: float) -> tuple[float, float, float, float]:
    """(e, c_vu, c_xv, c_xu): over h with a held force u, x(h) = x + c_xv v + c_xu u and
    v(h) = e v + c_vu u (the exact ZOH discretization)."""
    if b > 0.0:
        a = b / m
        one_minus_e = -math.expm1(-a * h)
        return 1.0 - one_minus_e, one_minus_e / b, one_minus_e / a, (h - one_minus_e / a) / b
    return 1.0, h / m, h, h * h / (2.0 * m)


class Plant1DOF:
    """The device as a mass-damper, integrated exactly over each step for a held force.

    With a = b/m and the total force u = F_a + F_h + load held over a step h, the exact
    solution (the ZOH discretization, i.e. the matrix exponential of the 2-state system) is

        v(h) = v e^{-ah} + (u/b)(1 - e^{-ah})
        x(h) = x + (u/b) h + (v - u/b)(1 - e^{-ah}) / a

    and, for b = 0, the constant-acceleration parabola. Coulomb friction f_c stays exact too:
    while sliding it is the constant -f_c sign(v); the instant the velocity reaches 0 is solved
    for, and from there the handle sticks while |u| <= f_c or slides the way u pushes it.
    The encoder reports x as whole counts of ``resolution`` (what the wall and controller
    see); ``x_true`` is the handle's position.
    """

    Params = Plant1DOFParams
    DESCRIPTION = "1-DOF haptic device: mass-damper with a constant load (Eq. 6)"
    INPUTS = (
        Signal("F_a", "input", "N", "Actuator force after the DAC, +x positive"),
        Signal("F_h", "input", "N", "Force the human applies to the handle, +x positive"),
    )
    OUTPUTS = (
        Signal("x", "output", "m", "Handle position as the encoder reports it"),
        Signal("v", "output", "m/s", "Handle velocity along the device axis"),
        Signal("x_true", "output", "m", "Handle position along the device axis"),
    )

    # The exact step's coefficients are kept with the step they are for (_h).
    STATE = ("x", "v", "_h", "_e", "_c_vu", "_c_xv", "_c_xu")

    def __init__(self, params: Plant1DOFParams) -> None:
        self.p = params
        self._h = -1.0
        self._e = self._c_vu = self._c_xv = self._c_xu = 0.0
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self.x = self.p.x0
        self.v = self.p.v0

    def encoder(self) -> float:
        if self.p.resolution <= 0.0:
            return self.x
        # a billionth of a count: a position at a whole count reads that count despite the
        # round-off of the division (3e-4 / 1e-4 = 2.9999999999999996)
        return math.floor(self.x / self.p.resolution + 1e-9) * self.p.resolution

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return (self.encoder(), self.v, self.x)

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        force = u[0] + u[1] + self.p.load
        if self.p.f_coulomb > 0.0:
            self._advance_with_friction(dt, force)
            return
        if dt != self._h:
            self._h = dt
            self._e, self._c_vu, self._c_xv, self._c_xu = _exact_step(self.p.m, self.p.b, dt)
        x, v = self.x, self.v
        self.x = x + self._c_xv * v + self._c_xu * force
        self.v = self._e * v + self._c_vu * force

    def _advance_with_friction(self, h: float, force: float) -> None:
        f_c = self.p.f_coulomb
        if self.v == 0.0:
            if abs(force) <= f_c:
                return  # stuck
            direction = math.copysign(1.0, force)
        else:
            direction = math.copysign(1.0, self.v)
        sliding = force - f_c * direction
        stop = self._time_to_rest(sliding)
        if stop is None or stop >= h:
            self._drift(h, sliding)
            return
        self._drift(stop, sliding)
        self.v = 0.0
        if abs(force) > f_c:  # pushed off again the way the force points
            self._drift(h - stop, force - f_c * math.copysign(1.0, force))

    def _time_to_rest(self, sliding: float) -> float | None:
        """When v reaches 0 under the held sliding force, or None if it does not."""
        v, m, b = self.v, self.p.m, self.p.b
        if v == 0.0 or sliding == 0.0 or (sliding > 0.0) == (v > 0.0):
            return None
        if b > 0.0:
            w = sliding / b  # the terminal velocity
            return -math.log(w / (w - v)) * m / b
        return -v * m / sliding

    def _drift(self, h: float, force: float) -> None:
        e, c_vu, c_xv, c_xu = _exact_step(self.p.m, self.p.b, h)
        x, v = self.x, self.v
        self.x = x + c_xv * v + c_xu * force
        self.v = e * v + c_vu * force
