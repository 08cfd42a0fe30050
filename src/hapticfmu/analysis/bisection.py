"""Where a property of the loop stops holding: one bisection for every boundary and edge."""

from __future__ import annotations

from collections.abc import Iterable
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


def bracket(holds: Callable[[float], bool], start: float,
            values: Iterable[float]) -> Optional[tuple[float, float]]:
    """Walk ``values`` up from ``start``, where the property holds, to the first where it does
    not: the bracket ``narrow`` takes.

    Parameters
    ----------
    holds : callable
        The property, ``float -> bool``.
    start : float
        A value where it holds.
    values : iterable of float
        The scan, in increasing order.

    Returns
    -------
    (float, float) or None
        The last value that holds and the first that does not; None where all hold.
    """
    low = start
    for value in values:
        if not holds(float(value)):
            return low, float(value)
        low = float(value)
    return None
