"""Where the sampled-data loop turns unstable: its spectral radius, and the stiffness at
which it reaches 1 (the pole boundary of the Z-width map)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .admittance import sampled_data_loop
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
        < 1: stable.
    """
    return float(max(abs(np.linalg.eigvals(np.asarray(sampled_data_loop(p).A)))))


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


def _free_radius(p: LoopParams) -> float:
    """The spectral radius of the loop with K = Kc = 0 without its translation mode: nothing
    then depends on where the handle is, so z = 1 is an exact pole, neither stable nor not."""
    poles = np.linalg.eigvals(np.asarray(sampled_data_loop(replace(p, K=0.0, Kc=0.0)).A))
    return float(max(abs(np.delete(poles, np.argmin(abs(poles - 1.0))))))


def damping_edge(p: LoopParams, B_high: float = 1e6) -> float:
    """The wall damping B [N s/m] above which large damping alone makes the loop unstable.

    Below it the loop is stable for a small enough K > 0 (the Z-width's right end); above it
    for none. For the sampled velocity with no delay it is b coth(b T / (2 m)) ~ 2 m / T:
    the velocity's pole a - (1 - a)(B + Bc)/b, a = exp(-b T/m), reaches -1.

    Parameters
    ----------
    p : LoopParams
        The loop; its ``K``, ``Kc`` and ``B`` are ignored (its ``Bc`` adds to B).
    B_high : float
        Upper end of the search [N s/m].

    Returns
    -------
    float
        The edge, by bisection on the spectral radius of the loop with K = 0 less its
        translation mode (stable for small B); ``inf`` if still stable at ``B_high``, 0 if
        not stable even at B = 0.
    """
    if _free_radius(replace(p, B=B_high)) < 1.0:
        return math.inf
    low, high = 0.0, B_high
    if _free_radius(replace(p, B=0.0)) >= 1.0:
        return 0.0
    for _ in range(80):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if _free_radius(replace(p, B=mid)) < 1.0 else (low, mid)
    return 0.5 * (low + high)
