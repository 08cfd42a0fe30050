"""The ZOH/DAC: samples the force command at its own period and holds it."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from ..signals import Signal, param
from .latency import extra_latency


@dataclass(frozen=True)
class ZohDacParams:
    Ts: float = param(
        0.0, "s", "Sample period; 0 samples at every communication step", min=0.0
    )
    bits: int = param(0, "1", "DAC resolution over [-range, range]; 0 is no quantization", min=0)
    range: float = param(10.0, "N", "DAC full scale: outputs lie in [-range, range)", min=1e-12)
    limit: float = param(0.0, "N", "Saturation of the force magnitude; 0 is no saturation", min=0.0)
    delay: int = param(0, "1", "Computation delay: samples by which the output lags the "
                       "command it converts", min=0, max=1000)
    jitter: int = param(0, "1", "Largest extra latency of a command, in samples, drawn per "
                        "command; 0 is none", min=0, max=1000)
    jitter_distribution: int = param(0, "1", "Law of the extra latency: 0 uniform over "
                                     "0..jitter, 1 two-point (0, or jitter with probability "
                                     "jitter_late)", min=0, max=1)
    jitter_late: float = param(0.5, "1", "Two-point law: probability that a command is late "
                               "by jitter samples", min=0.0, max=1.0)
    jitter_seed: int = param(0, "1", "Seed of the latency draws (splitmix64)", min=0,
                             max=2**31 - 1)
    command_period: int = param(1, "1", "Samples per controller command: with jitter, the "
                                "DAC takes a command at samples 0, P, 2P, ...", min=1,
                                max=1000)


class ZohDac:
    """Zero-order hold with optional saturation and a mid-tread quantizer.

    At a sample instant t = t0 + n*Ts the output is the converted input at that instant (direct
    feedthrough); between instants it holds the last sample. With Ts = 0 (or Ts equal to the
    step) and no saturation or quantization it is the identity. With ``delay`` = d > 0 the
    output at sample n is the input converted at sample n - d (0 before the first d): the
    computation delay of a controller whose command is ready only d samples later.

    With ``jitter`` = J > 0 the DAC takes a command at every ``command_period`` = P-th sample
    (the controller's, when the DAC runs P times faster) and applies the command taken at
    sample n from sample n + d + j on, j drawn per command (:mod:`.latency`, seeded; the
    draws' count is state). A command never overtakes the one before: one drawn to arrive
    earlier arrives with it, and then the newer is what the DAC holds (a register written
    twice before it is read). Between arrivals the output holds.
    """

    Params = ZohDacParams
    DESCRIPTION = "Zero-order hold / DAC with optional saturation and quantization"
    INPUTS = (Signal("F_in", "input", "N", "Force command to convert"),)
    OUTPUTS = (
        Signal("F", "output", "N", "Held actuator force command", depends_on=("F_in",)),
    )

    STATE = ("_t0", "_n_next", "_held", "_pending", "_arrivals", "_count", "_draws", "_last")

    def __init__(self, params: ZohDacParams) -> None:
        self.p = params
        self._lsb = 2.0 * params.range / 2**params.bits if params.bits > 0 else 0.0
        # The common case, a sample at every step converted as is, without a call per step.
        self._every_step = params.Ts <= 0.0
        self._converts = params.limit > 0.0 or self._lsb > 0.0
        self._jitters = params.jitter > 0
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self._t0 = t0
        self._n_next = 0  # index of the next sample instant t0 + n*Ts
        self._held = 0.0
        self._pending = deque([0.0] * self.p.delay)  # converted, not yet output: oldest first
        # With jitter: (the sample it is applied at, the converted command), oldest first
        self._arrivals: deque[tuple[int, float]] = deque()
        self._count = 0  # samples taken
        self._draws = 0  # the latency generator's counter
        self._last = 0  # the sample the newest command taken is applied at

    def convert(self, value: float) -> float:
        p = self.p
        if p.limit > 0.0:
            value = min(max(value, -p.limit), p.limit)
        if self._lsb > 0.0:
            half = 2 ** (p.bits - 1)
            level = min(max(round(value / self._lsb), -half), half - 1)
            value = level * self._lsb
        return value

    def _is_sample_instant(self, t: float) -> bool:
        if self.p.Ts <= 0.0:
            return True
        return t >= self._t0 + self._n_next * self.p.Ts - 1e-9 * self.p.Ts

    def _sample(self, u: Sequence[float]) -> float:
        if self._jitters:
            return self._jittered(u)
        if self._pending:
            return self._pending[0]
        return self.convert(u[0]) if self._converts else u[0]

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return self.evaluate(t, u)[0]

    def evaluate(self, t: float, u: Sequence[float]) -> tuple[tuple[float, ...], float | None]:
        """The outputs, and the sample ``commit`` takes (None: t is no sample instant)."""
        if self._every_step or self._is_sample_instant(t):
            sample = self._sample(u)
            return (sample,), sample
        return (self._held,), None

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        self.commit(t, dt, u, None)

    def commit(self, t: float, dt: float, u: Sequence[float], memo: float | None) -> None:
        """``advance``, with the memo of ``evaluate`` at these inputs and this state (at any
        time: the sample does not depend on it, only whether t is an instant)."""
        if self._every_step or self._is_sample_instant(t):
            if self._jitters:
                self._take(u)
            else:
                self._held = self._sample(u) if memo is None else memo
                if self._pending:
                    self._pending.popleft()
                    self._pending.append(self.convert(u[0]))
            if self.p.Ts > 0.0:
                self._n_next = math.floor((t - self._t0) / self.p.Ts + 1e-9) + 1

    def _arrival(self) -> tuple[int, int]:
        """When a command taken now is applied (a sample index), and the next draw's index."""
        p = self.p
        extra, draws = extra_latency(p.jitter_distribution, p.jitter, p.jitter_late,
                                     p.jitter_seed, self._draws)
        return max(self._count + p.delay + extra, self._last), draws

    def _jittered(self, u: Sequence[float]) -> float:
        """The output at this sample with jitter (pure): the newest command applied by now."""
        n, value = self._count, self._held
        for at, command in self._arrivals:
            if at > n:
                break
            value = command
        if n % self.p.command_period == 0 and self._arrival()[0] <= n:
            value = self.convert(u[0])  # no latency: the command taken now
        return value

    def _take(self, u: Sequence[float]) -> None:
        n = self._count
        if n % self.p.command_period == 0:
            self._last, self._draws = self._arrival()
            self._arrivals.append((self._last, self.convert(u[0])))
        arrivals = self._arrivals
        while arrivals and arrivals[0][0] <= n:
            self._held = arrivals.popleft()[1]
        self._count = n + 1
