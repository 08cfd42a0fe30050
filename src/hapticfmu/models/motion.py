"""A prescribed handle motion: the hand moves the device, whatever the forces.

Replaces the plant in the energy test of passivity: x = A sin(omega t) exactly, and the work
the actuator does over a step with its force held is F_a (x_k+1 - x_k), exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param


@dataclass(frozen=True)
class MotionParams:
    amplitude: float = param(1e-3, "m", "Amplitude of the handle motion")
    omega: float = param(100.0, "rad/s", "Angular frequency of the handle motion", min=0.0)


class PrescribedMotion:
    """x = A sin(omega t), v = A omega cos(omega t). Wires like the plant: it accepts F_a and
    F_h and ignores them (a hand stiff enough to impose the motion)."""

    Params = MotionParams
    DESCRIPTION = "Prescribed handle motion (energy test of passivity)"
    INPUTS = (
        Signal("F_a", "input", "N", "Actuator force after the DAC (ignored)"),
        Signal("F_h", "input", "N", "Force the human applies (ignored)"),
    )
    OUTPUTS = (
        Signal("x", "output", "m", "Handle position A sin(omega t)"),
        Signal("v", "output", "m/s", "Handle velocity A omega cos(omega t)"),
    )

    STATE: tuple[str, ...] = ()  # a function of time and its parameters

    def __init__(self, params: MotionParams) -> None:
        self.p = params

    def reset(self, t0: float) -> None:
        pass

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        a, w = self.p.amplitude, self.p.omega
        return (a * math.sin(w * t), a * w * math.cos(w * t))

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        pass
