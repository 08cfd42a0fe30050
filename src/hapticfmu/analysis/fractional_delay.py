"""The Z-width with a computation delay in seconds, not only whole samples.

The force computed at t_k reaches the device tau = (d + alpha) T later, 0 <= alpha < 1: over
[t_k, t_k+1) the device feels u_{k-d-1} until t_k + alpha T and u_{k-d} after it. Exactly
(the modified z-transform of the device's ZOH step),

    s_{k+1} = Phi(T) s_k + Phi(T - alpha T) Gamma(alpha T) u_{k-d-1} + Gamma(T - alpha T) u_{k-d}

with s = (x, v), Phi and Gamma the device's ZOH step over a span, and u_k = -K x_k - B' v^_k
the wall's and controller's force (B' = B + Bc; v^ the sampled velocity or the backward
difference). Modelled without the DOB and velocity filters. Through the FMUs the same delay
is a multi-rate loop: the device and the ZOH/DAC on a step T/N, the wall and controller on T,
the DAC's ``delay`` in those fine steps.
"""

from __future__ import annotations

import math

import numpy as np

from .bisection import narrow
from .loop import LoopParams


def _step(m: float, b: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The device's exact step over h for a held force: Phi (2 x 2), Gamma (2,)."""
    if h <= 0.0:
        return np.eye(2), np.zeros(2)
    a = b / m
    one_minus_e = -math.expm1(-a * h)
    phi = np.array([[1.0, one_minus_e / a], [0.0, 1.0 - one_minus_e]])
    gamma = np.array([(h - one_minus_e / a) / b, one_minus_e / b])
    return phi, gamma


def delayed_loop(p: LoopParams, delay: float) -> np.ndarray:
    """The state matrix over (x, v, x_{k-1}, u_{k-1}, ..., u_{k-d-1}) for ``delay`` [s]."""
    samples = delay / p.T
    d = int(math.floor(samples + 1e-12))
    alpha = max(samples - d, 0.0)
    phi, _ = _step(p.m, p.b, p.T)
    phi_late, gamma_late = _step(p.m, p.b, (1.0 - alpha) * p.T)
    _, gamma_early = _step(p.m, p.b, alpha * p.T)
    old = phi_late @ gamma_early  # what u_{k-d-1} does over [t_k, t_k + alpha T)
    n = 3 + d + 1  # x, v, x_prev, then the commands u_k .. u_{k-d}
    A = np.zeros((n, n))
    gain = np.zeros(n)  # u_k over the state
    gain[0] = -p.K
    damping = p.B + p.Bc
    if p.wall_bd:
        gain[0] -= damping / p.T
        gain[2] = damping / p.T
    else:
        gain[1] = -damping
    # the commands shift: slot 3 + j holds u_{k-1-j} at step k
    A[3] = gain
    for j in range(1, d + 1):
        A[3 + j, 2 + j] = 1.0
    now = gain if d == 0 else np.eye(n)[2 + d]  # u_{k-d}
    before = np.eye(n)[3 + d]  # u_{k-d-1}
    A[:2] = (np.column_stack([phi, np.zeros((2, n - 2))]) + np.outer(gamma_late, now)
             + np.outer(old, before))
    A[2, 0] = 1.0
    return A


def delayed_pole_boundary(p: LoopParams, delay: float, K_high: float = 1e6) -> float:
    """The largest stable K [N/m] with the delay [s], by bisection on the spectral radius
    (stable below it from K = 0 up) to 1e-10 relative."""
    def stable(K: float) -> bool:
        q = LoopParams(**{**p.__dict__, "K": K})
        return bool(max(abs(np.linalg.eigvals(delayed_loop(q, delay)))) < 1.0)

    low, high = 0.0, 1.0
    while stable(high):
        low, high = high, 2.0 * high
        if high > K_high:
            return math.inf
    low, high = narrow(stable, low, high, rtol=1e-10)
    return 0.5 * (low + high)
