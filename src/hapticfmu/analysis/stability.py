"""Where the sampled-data loop turns unstable: its spectral radius, the stiffness at which it
reaches 1 (the pole boundary of the Z-width map), and how long its slowest mode rings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .admittance import sampled_data_loop
from .hand import hand_loop
from .loop import LoopParams


def spectral_radius(p: LoopParams) -> float:
    """The largest pole magnitude of the exact sampled-data loop.

    Parameters
    ----------
    p : LoopParams
        The loop.

    Returns
    -------
    float
        < 1: stable. With a hand on the handle (``p.hand``), of the loop the hand closes.
    """
    A = hand_loop(p)[0] if p.hand is not None else np.asarray(sampled_data_loop(p).A)
    return float(max(abs(np.linalg.eigvals(A))))


def pole_boundary(p: LoopParams, K_high: float = 1e7) -> float:
    """The wall stiffness K [N/m] at which the loop with ``p``'s other parameters turns
    unstable.

    Parameters
    ----------
    p : LoopParams
        The loop; its ``K`` is ignored.
    K_high : float
        Upper end of the search [N/m].

    Returns
    -------
    float
        The boundary, by bisection on the spectral radius (the loop is assumed stable as
        K -> 0); ``inf`` if the loop is still stable at ``K_high``.
    """
    low, high = 0.0, K_high
    if spectral_radius(replace(p, K=high)) < 1.0:
        return math.inf
    for _ in range(80):
        mid = 0.5 * (low + high)
        if spectral_radius(replace(p, K=mid)) < 1.0:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def settling_time(p: LoopParams, tolerance: float = 1e-7) -> float:
    """Time for the slowest closed-loop mode of the sampled loop to decay by ``tolerance``.

    Parameters
    ----------
    p : LoopParams
        The loop.
    tolerance : float
        The factor the mode decays by.

    Returns
    -------
    float
        Time [s]; ``inf`` for a loop that is not stable.
    """
    radius = spectral_radius(p)
    if radius >= 1.0:
        return math.inf
    return math.log(tolerance) / math.log(radius) * p.T
