"""The position ISE of a force step from theory: int (x_v - x_h)^2 dt over all time, x_v the
virtual wall's own response (Yv / s) F_h, x_h the handle's.

Sampled: the exact sampled-data loop and the ZOH-discretized Yv / s, both driven by the held
step, side by side as one discrete system; its error decays to 0 (both settle at F/K), and the
infinite sum T sum_k e_k^2 is a discrete Lyapunov equation's. Continuous: Eq. 10's Yt, by
Parseval, (1/pi) int_0^inf |F (Yv - Yt)(jw) / (jw)^2|^2 dw (the step's transform F/s, the
position's another 1/s).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate
from scipy.linalg import expm, solve_discrete_lyapunov

from .admittance import continuous_admittance, virtual_admittance, virtual_coefficients
from .loop import LoopParams
from .matrices import loop_matrices

# the continuous integral's pieces [rad/s]: its integrand falls as w^-4 past the wall's pole
_EDGES = (1e-6, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6)


def position_ise(p: LoopParams, amplitude: float = 2.0, model: str = "sampled",
                 reading: str = "wall") -> float:
    """The ISE [m^2 s] of the handle's position against the wall's for a step of
    ``amplitude`` [N] from rest; ``inf`` where the loop is unstable or Yv / s improper.

    Parameters
    ----------
    p : LoopParams
        The loop.
    amplitude : float
        The step [N].
    model : {"sampled", "continuous"}
        The exact sampled-data loop (Lyapunov), or Eq. 10 (Parseval).
    reading : {"wall", "paper"}
        Which Yv (``virtual_admittance``).
    """
    damping, stiffness = virtual_coefficients(p, reading)
    if damping <= 0.0 or stiffness <= 0.0:
        return math.inf  # Yv / s improper, or x_v never settles
    if model == "continuous":
        return _continuous(p, amplitude, reading)
    if model != "sampled":
        raise ValueError(f"model {model!r}: expected 'sampled' or 'continuous'")
    A, B, C = loop_matrices(p, expm=expm)
    a_v = math.exp(-stiffness / damping * p.T)  # 1/(Bs + K) over a step, the force held
    n = A.shape[0]
    big_a = np.zeros((n + 1, n + 1))
    big_a[:n, :n], big_a[n, n] = A, a_v
    big_b = np.concatenate([B[:, 0], [(1.0 - a_v) / stiffness]]) * amplitude
    if max(abs(np.linalg.eigvals(big_a))) >= 1.0:
        return math.inf
    error = np.concatenate([-C[0], [1.0]])  # x_v - x_h
    settled = np.linalg.solve(np.eye(n + 1) - big_a, big_b)
    gram = solve_discrete_lyapunov(big_a.T, np.outer(error, error))
    return float(p.T * settled @ gram @ settled)  # from rest: the deviation starts at -settled


def _continuous(p: LoopParams, amplitude: float, reading: str) -> float:
    def integrand(w: float) -> float:
        omega = np.array([w])
        gap = virtual_admittance(p, omega, reading) - continuous_admittance(p, omega)
        return float(np.abs(amplitude * gap[0] / (1j * w) ** 2) ** 2)

    return sum(integrate.quad(integrand, lo, hi, limit=500)[0]
               for lo, hi in zip(_EDGES, _EDGES[1:])) / math.pi
