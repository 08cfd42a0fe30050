"""Where a property of the loop stops holding: one bisection for every boundary and edge."""

from __future__ import annotations

from typing import Callable, Optional


def narrow(holds: Callable[[float], bool], low: float, high: float, *,
           rtol: Optional[float] = None, halvings: int = 60) -> tuple[float, float]:
    """Halve [low, high], where ``holds(low)`` and not ``holds(high)``, around the change.

    Parameters
    ----------
    holds : callable
        The property, ``float -> bool``.
    low, high : float
        A value where it holds and one where it does not.
    rtol : float, optional
        Halve until ``high - low <= rtol * high``; without it, ``halvings`` times.
    halvings : int
        How many halvings without ``rtol``.

    Returns
    -------
    (float, float)
        The last value found to hold and the first found not to.
    """
    def halve(low: float, high: float) -> tuple[float, float]:
        mid = 0.5 * (low + high)
        return (mid, high) if holds(mid) else (low, mid)

    if rtol is None:
        for _ in range(halvings):
            low, high = halve(low, high)
    else:
        while high - low > rtol * high:
            low, high = halve(low, high)
    return low, high
