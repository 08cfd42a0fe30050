"""The human operator: the force F_h applied to the handle."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param

# Half a nanosecond: a step time t0 given in seconds is reached by a float time t_k = k*h.
_TIME_TOLERANCE = 5e-10


@dataclass(frozen=True)
class OperatorParams:
    amplitude: float = param(2.0, "N", "Force step height, along +x")
    t0: float = param(0.0, "s", "Time at which the force step is applied")


class Operator:
    """A force step: F_h(t) = amplitude for t >= t0, else 0. A source: no inputs."""

    Params = OperatorParams
    DESCRIPTION = "Human operator force on the handle (step)"
    INPUTS: tuple[Signal, ...] = ()
    OUTPUTS = (Signal("F", "output", "N", "Force the human applies to the handle, +x positive"),)

    def __init__(self, params: OperatorParams) -> None:
        self.p = params

    def reset(self, t0: float) -> None:
        pass

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return (self.p.amplitude if t >= self.p.t0 - _TIME_TOLERANCE else 0.0,)

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        pass
