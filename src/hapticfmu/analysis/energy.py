"""The sampled-data energy balance of a force law F_k = -G(e^{jwT}) x_k held over each step:
shared by the wall's law (``passivity``) and a virtual coupling's (``coupling``)."""

from __future__ import annotations

import math

import numpy as np

from .loop import LoopParams


def nyquist_grid(p: LoopParams, points: int) -> np.ndarray:
    """The frequencies the conditions are tried on: ``points`` evenly over (0, pi/T].

    Parameters
    ----------
    p : LoopParams
        The loop (its T).
    points : int
        How many.

    Returns
    -------
    ndarray
        w [rad/s].
    """
    return np.linspace(math.pi / p.T / points, math.pi / p.T, points)


def colgate_schenkel_required(p: LoopParams, theta: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The damping the law asks of the device at each theta = w T: Colgate & Schenkel's
    T/(2(1 - cos wT)) Re{(1 - e^{-jwT}) G}; passive where b is at least this everywhere.

    Parameters
    ----------
    p : LoopParams
        The loop (its T).
    theta : ndarray
        w T over (0, pi].
    g : ndarray of complex
        G at each theta.

    Returns
    -------
    ndarray
        [N s/m].
    """
    scale, lag = colgate_schenkel_factors(p, theta)
    return scale * np.real(lag * g)


def colgate_schenkel_factors(p: LoopParams, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``colgate_schenkel_required``'s factors that do not depend on G, for a caller that
    asks it of several G on one grid.

    Parameters
    ----------
    p : LoopParams
        The loop (its T).
    theta : ndarray
        w T over (0, pi].

    Returns
    -------
    (ndarray, ndarray)
        T/(2(1 - cos wT)) [s] and 1 - e^{-jwT}: the required damping is the first times
        Re{second G}.
    """
    return p.T / (2.0 * (1.0 - np.cos(theta))), 1.0 - np.exp(-1j * theta)


def energy_of_gain(p: LoopParams, g: complex, omega: float, amplitude: float,
                   motion: str = "sine") -> float:
    """The energy the hand puts in per cycle of x = A sin(omega t) against the law G.

    Parameters
    ----------
    p : LoopParams
        The loop (its b and T).
    g : complex
        G(e^{j omega T}).
    omega : float
        Frequency [rad/s].
    amplitude : float
        A [m].
    motion : {"sine", "least-dissipating"}
        The sine itself, or the motion straight between its samples (see
        ``passivity.energy_per_cycle``).

    Returns
    -------
    float
        Energy [J]; < 0: the display is active.
    """
    theta = omega * p.T
    generated = float(np.real(g * (1.0 - np.exp(-1j * theta)))) / (2.0 * p.T)
    if motion == "sine":
        dissipated = p.b * omega**2 / 2.0
    elif motion == "least-dissipating":
        dissipated = p.b * (1.0 - math.cos(theta)) / p.T**2
    else:
        raise ValueError(f"unknown motion '{motion}' (sine or least-dissipating)")
    return (dissipated - generated) * amplitude**2 * 2.0 * math.pi / omega
