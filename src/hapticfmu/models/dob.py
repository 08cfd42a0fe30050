"""The disturbance observer of Fig. 2: nominal inverse plant M_n s + B_n and a low-pass Q."""

from __future__ import annotations

import math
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
class DobParams:
    M_n: float = param(0.6576, "kg", "Nominal mass of the axis (M-bar)", min=1e-9)
    B_n: float = param(1.566, "N.s/m", "Nominal viscous friction of the axis (B-bar)", min=0.0)
    cutoff: float = param(
        30.0, "Hz", "Corner frequency of each first-order section of Q", min=1e-6,
        tunable=True)
    order: int = param(2, "1", "Order of Q: number of identical first-order sections", min=1, max=8)
    enabled: bool = param(True, "1", "Subtract the estimate from the command (else only observe)")
    velocity_from_position: bool = velocity_option()
    velocity_cutoff: float = velocity_cutoff_option()


class DisturbanceObserver:
    """Discrete-time DOB built on the exact (ZOH) discretization of the nominal plant.

    The plant seen by the DOB is m dv/dt + b v = u + d with u = F_a + F_h the known force and d
    the equivalent disturbance (same sign as the plant's ``load``). The ZOH-exact nominal model
    v_k = a v_{k-1} + (1 - a)/B_n (u_{k-1} + d_{k-1}), a = exp(-B_n T / M_n), inverts to

        d_raw_k = B_n/(1 - a) (v_k - a v_{k-1}) - u_{k-1}        (M_n/T for B_n = 0)

    an exact estimate of the disturbance held over the *previous* interval [t_{k-1}, t_k), with
    u_{k-1} = (this DOB's own previous output) + (F_h measured at t_{k-1}). Q is ``order``
    identical first-order sections 1/(tau s + 1), tau = 1/(2 pi cutoff), each discretized by
    pole matching: y_k = e^{-T/tau} y_{k-1} + (1 - e^{-T/tau}) x_k (unity DC gain, no delay).
    Output: F = F_cmd - d_hat_k, so a constant load is cancelled exactly in steady state. At the
    first sample there is no previous interval and d_hat is 0.
    """

    Params = DobParams
    DESCRIPTION = "Disturbance observer: nominal inverse M_n s + B_n with low-pass Q (Fig. 2)"
    INPUTS = (
        Signal("F_cmd", "input", "N", "Force command from the controller"),
        SAMPLED_VELOCITY,
        SAMPLED_POSITION,
        Signal("F_h", "input", "N", "Operator force measured by the handle's force sensor"),
    )
    OUTPUTS = (
        Signal("F", "output", "N", "Compensated force command F_cmd - d_hat",
               depends_on=("F_cmd", "v", "x")),
        Signal("d_hat", "output", "N", "Estimated disturbance force on the device (as plant.load)",
               depends_on=("v", "x")),
    )

    # Q's and the inverse model's coefficients are kept with the interval they are for (_T).
    STATE = ("_velocity", "_q", "_v_prev", "_u_prev", "_dt_prev", "_T", "_a", "_c", "_aq",
             "_bq")

    def __init__(self, params: DobParams) -> None:
        self.p = params
        self._velocity = VelocityEstimate(params.velocity_from_position, params.velocity_cutoff)
        self._T = -1.0
        self._a = self._c = self._aq = self._bq = 0.0
        self.reset(0.0)

    def retune(self, params: DobParams) -> None:
        """A new cut-off from the next output on: Q's sections keep their state, their
        coefficient is recomputed."""
        self.p = params
        self._T = -1.0

    def reset(self, t0: float) -> None:
        self._velocity.reset()
        self._q = [0.0] * self.p.order
        self._v_prev = 0.0
        self._u_prev = 0.0
        self._dt_prev = 0.0

    def _coefficients(self, T: float) -> None:
        p = self.p
        self._T = T
        if p.B_n > 0.0:
            self._a = math.exp(-p.B_n * T / p.M_n)
            self._c = p.B_n / -math.expm1(-p.B_n * T / p.M_n)
        else:
            self._a = 1.0
            self._c = p.M_n / T
        self._aq = math.exp(-T * 2.0 * math.pi * p.cutoff)
        self._bq = 1.0 - self._aq

    def _estimate(self, u: Sequence[float]) -> tuple[float, list[float], float]:
        v = self._velocity.value(u[2], u[1])
        T = self._dt_prev
        if T <= 0.0:
            return self._q[-1], self._q, v
        if T != self._T:
            self._coefficients(T)
        s = self._c * (v - self._a * self._v_prev) - self._u_prev
        aq, bq = self._aq, self._bq
        q = []
        for q_i in self._q:
            s = aq * q_i + bq * s
            q.append(s)
        return s, q, v

    def outputs(self, t: float, u: Sequence[float]) -> tuple[float, ...]:
        return self.evaluate(t, u)[0]

    def evaluate(self, t: float, u: Sequence[float]
                 ) -> tuple[tuple[float, ...], tuple[float, list[float], float]]:
        """The outputs, and the estimate ``commit`` takes (see :mod:`.base`)."""
        memo = self._estimate(u)
        d_hat = memo[0]
        return (u[0] - d_hat if self.p.enabled else u[0], d_hat), memo

    def advance(self, t: float, dt: float, u: Sequence[float]) -> None:
        self.commit(t, dt, u, self._estimate(u))

    def commit(self, t: float, dt: float, u: Sequence[float],
               memo: tuple[float, list[float], float]) -> None:
        """``advance``, with the memo of ``evaluate`` at these inputs and this state."""
        d_hat, self._q, v = memo
        force = u[0] - d_hat if self.p.enabled else u[0]
        self._u_prev = force + u[3]
        self._v_prev = v
        self._dt_prev = dt
        self._velocity.commit(u[2], u[1], dt, v)
