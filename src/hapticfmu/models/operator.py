"""The human operator: the force F_h applied to the handle."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import IntEnum

from ..signals import Signal, param

# Half a nanosecond: a step time t0 given in seconds is reached by a float time t_k = k*h.
_TIME_TOLERANCE = 5e-10


class Waveform(IntEnum):
    """The force shapes of the ``waveform`` parameter (its values are these integers)."""

    STEP = 0
    SINE = 1
    EXPONENTIAL = 2
    CHIRP = 3
    BAND = 4


@dataclass(frozen=True)
class OperatorParams:
    amplitude: float = param(2.0, "N", "Force amplitude, along +x")
    t0: float = param(0.0, "s", "Time at which the force starts")
    waveform: int = param(0, "1", "0 step, 1 sine A sin(omega (t - t0)), 2 A exp(-(t - t0)/tau), "
                          "3 linear chirp omega..omega_end over duration, then 0, 4 band: "
                          "a multisine of RMS A over band_low..band_high", min=0, max=4)
    omega: float = param(10.0, "rad/s", "Angular frequency of the sine; chirp start", min=0.0)
    tau: float = param(0.01, "s", "Time constant of the exponential", min=1e-9)
    omega_end: float = param(100.0, "rad/s", "Chirp end frequency", min=0.0)
    duration: float = param(10.0, "s", "Chirp duration", min=1e-9)
    band_low: float = param(12.0, "Hz", "Band waveform: lowest line (the paper: 12 Hz)", min=0.0)
    band_high: float = param(25.0, "Hz", "Band waveform: highest line (the paper: 25 Hz)",
                             min=0.0)
    band_lines: int = param(14, "1", "Band waveform: equally spaced lines", min=1)


class Operator:
    """The force the human applies: a step, a sine, a decaying exponential or a chirp from t0 on.

    A source with no inputs; F_h(t) is 0 before t0. The band is the paper's operator input
    (12-25 Hz after Eq. 12) as a multisine. The sine excites the admittance at one
    frequency (stepped sines), the exponential is the impulse response of a first-order
    low-pass weight w1 (the input of the paper's index J), the chirp sweeps a band at once
    (identification, :mod:`orchestrator.studies.identify`).
    """

    Params = OperatorParams
    DESCRIPTION = "Human operator force on the handle (step, sine, exponential or chirp)"
    INPUTS: tuple[Signal, ...] = ()
    OUTPUTS = (Signal("F", "output", "N", "Force the human applies to the handle, +x positive"),)

    STATE: tuple[str, ...] = ()  # a function of time and its parameters

    def __init__(self, params: OperatorParams) -> None:
        self.p = params
        if (params.waveform == Waveform.BAND and params.band_lines > 1
                and not params.band_high > params.band_low):
            raise ValueError(f"band_high ({params.band_high:g} Hz) must be above band_low "
                             f"({params.band_low:g} Hz) for {params.band_lines} lines")
        # The shape once, not a chain of enum comparisons at every sample.
        self._start = params.t0 - _TIME_TOLERANCE
        shapes: dict[int, Callable[[float], float]] = {
            Waveform.SINE: self._sine, Waveform.CHIRP: self._chirp,
            Waveform.BAND: self._band_from_t0, Waveform.EXPONENTIAL: self._exponential}
        self._shape = shapes.get(params.waveform, self._step)

    def reset(self, t0: float) -> None:
        pass

    def force(self, t: float) -> float:
        if t < self._start:
            return 0.0
        return self._shape(t)

    def _step(self, t: float) -> float:
        return self.p.amplitude

    def _sine(self, t: float) -> float:
        p = self.p
        return p.amplitude * math.sin(p.omega * (t - p.t0))

    def _chirp(self, t: float) -> float:
        p = self.p
        tau = t - p.t0
        if tau > p.duration:
            return 0.0
        rate = (p.omega_end - p.omega) / p.duration
        return p.amplitude * math.sin(p.omega * tau + 0.5 * rate * tau * tau)

    def _band_from_t0(self, t: float) -> float:
        return self._band(t - self.p.t0)

    def _exponential(self, t: float) -> float:
        p = self.p
        return p.amplitude * math.exp(-max(t - p.t0, 0.0) / p.tau)

    def _band(self, tau: float) -> float:
        """The paper's operator force, "frequency limited ... from 12Hz to 25Hz": equal lines
        with Schroeder's phases (a low crest factor), scaled to an RMS of ``amplitude``."""
        p = self.p
        n = p.band_lines
        step = (p.band_high - p.band_low) / (n - 1) if n > 1 else 0.0
        total = sum(math.sin(2.0 * math.pi * (p.band_low + i * step) * tau
                             - math.pi * i * (i + 1) / n) for i in range(n))
        return p.amplitude * math.sqrt(2.0 / n) * total

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return (self.force(t),)

    def evaluate(self, t: float, u: Sequence[float]) -> tuple[tuple[float, ...], None]:
        """The outputs; no memo, there is no state (see :mod:`.base`)."""
        return (self.force(t),), None

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        pass

    def commit(self, t: float, dt: float, u: Sequence[float], memo: None) -> None:
        pass
