"""Where the sampled-data loop turns unstable: its spectral radius, the stiffness at which it
reaches 1 (the pole boundary of the Z-width map), and how long its slowest mode rings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .admittance import sampled_data_arrays
from .bisection import bracket, narrow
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
    return _radius(state_matrix(p))


def state_matrix(p: LoopParams) -> np.ndarray:
    """The state matrix of the exact sampled-data loop.

    Parameters
    ----------
    p : LoopParams
        The loop.

    Returns
    -------
    ndarray
        A; with a hand on the handle (``p.hand``), of the loop the hand closes.
    """
    return hand_loop(p)[0] if p.hand is not None else sampled_data_arrays(p)[0]


def affine_in(p: LoopParams, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(A0, dA) with the loop's state matrix A = A0 + x dA as a function of ``p.<name>``.

    The wall's K and B enter the force law linearly, and the force enters A linearly, so A is
    affine in each: two builds of the loop stand for every value (building one costs a matrix
    exponential).

    Parameters
    ----------
    p : LoopParams
        The loop.
    name : {"K", "B"}
        The parameter.

    Returns
    -------
    (ndarray, ndarray)
        A at 0, and its change per unit of the parameter.

    Raises
    ------
    ValueError
        Another parameter.
    """
    if name not in ("K", "B"):
        raise ValueError(f"the loop is affine in K and in B, not in '{name}'")

    def at(x: float) -> np.ndarray:
        return state_matrix(replace(p, K=x) if name == "K" else replace(p, B=x))

    a0 = at(0.0)
    return a0, at(1.0) - a0


def _radius(a: np.ndarray) -> float:
    return float(max(abs(np.linalg.eigvals(a))))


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
        K -> 0) to 1e-12 relative; ``inf`` if the loop is still stable at ``K_high``.
    """
    a0, da = affine_in(p, "K")
    low, high = 0.0, K_high
    if _radius(a0 + high * da) < 1.0:
        return math.inf
    low, high = narrow(lambda K: _radius(a0 + K * da) < 1.0, low, high,
                       rtol=1e-12)  # ~50 halvings from K_high
    return 0.5 * (low + high)


def _free_radius(a: np.ndarray) -> float:
    """The spectral radius of a loop with K = Kc = 0 without its translation mode: nothing
    then depends on where the handle is, so z = 1 is an exact pole, neither stable nor not."""
    poles = np.linalg.eigvals(a)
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
        translation mode (stable for small B) to 1e-12 relative; ``inf`` if still stable at
        ``B_high``, 0 if not stable even at B = 0.
    """
    a0, da = affine_in(replace(p, K=0.0, Kc=0.0), "B")
    if _free_radius(a0 + B_high * da) < 1.0:
        return math.inf
    if _free_radius(a0) >= 1.0:
        return 0.0
    low, high = narrow(lambda B: _free_radius(a0 + B * da) < 1.0, 0.0, B_high, rtol=1e-12)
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


def bc_stability_edge(p: LoopParams, Bc_high: float = 1e6) -> float:
    """The least controller damping Bc >= 0 [N s/m] at which the loop is not stable.

    The spectral radius on 241 log-spaced Bc from 1e-3 N s/m to ``Bc_high`` (and Bc = 0),
    then bisection between the last stable and the first unstable to 1e-12 relative.

    Parameters
    ----------
    p : LoopParams
        The loop; its ``Bc`` is replaced.
    Bc_high : float
        Upper end of the scan [N s/m].

    Returns
    -------
    float
        The edge; 0 where the loop is not stable at Bc = 0, ``inf`` where it is stable over
        the whole scan.
    """
    def stable(bc: float) -> bool:
        return spectral_radius(replace(p, Bc=bc)) < 1.0

    if not stable(0.0):
        return 0.0
    found = bracket(stable, 0.0, np.geomspace(1e-3, Bc_high, 241))
    if found is None:
        return math.inf
    low, high = narrow(stable, *found, rtol=1e-12)
    return 0.5 * (low + high)
