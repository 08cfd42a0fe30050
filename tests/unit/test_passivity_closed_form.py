"""The largest passive K and Bc in closed form (hapticfmu.analysis.passivity) against the
bisection on Colgate & Schenkel's margin that it replaced, kept here as the reference: over
loops with delays, filters, either velocity, and K and Bc, the two agree to the bisection's
own resolution."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.bisection import narrow
from hapticfmu.analysis.passivity import (
    _largest_passive,
    colgate_schenkel_margin,
    largest_passive_bc,
    passivity_boundary,
)

POINTS = 2000  # the same claim on a tenth of the default grid: the bisection's 45 margins


def _by_bisection(p: LoopParams, backward_difference: bool, name: str, high: float,
                  points: int = POINTS) -> float:
    """The reference: 60 halvings of [0, high] on the sign of the margin."""
    def passive(x: float) -> bool:
        return colgate_schenkel_margin(replace(p, **{name: x}), backward_difference,
                                       points) >= 0.0

    if not passive(0.0):
        return math.nan
    if passive(high):
        return math.inf
    return narrow(passive, 0.0, high)[0]


LOOPS = [
    LoopParams(),
    LoopParams(B=0.0, delay=1),
    LoopParams(B=0.5, delay=2, Kc=50.0),
    LoopParams(wall_fc=100.0, controller_fc=60.0, Bc=1.0),
    LoopParams(T=2e-3, wall_fc=200.0, controller_fc=200.0, delay=1, B=0.2),
    LoopParams(T=5e-4, K=500.0, Bc=0.3, controller_fc=100.0),
]


@pytest.mark.parametrize("p", LOOPS, ids=range(len(LOOPS)))
@pytest.mark.parametrize("bd", [False, True], ids=["sampled-v", "backward-difference"])
@pytest.mark.parametrize(("name", "high"), [("K", 1e7), ("Bc", 1e4)], ids=["K", "Bc"])
def test_the_largest_passive_value_is_the_bisections(p, bd, name, high):
    expected = _by_bisection(p, bd, name, high)
    got = _largest_passive(p, bd, name, high, POINTS)
    assert got == pytest.approx(expected, rel=1e-12, abs=high * 2.0**-59, nan_ok=True)


@pytest.mark.parametrize("bd", [False, True], ids=["sampled-v", "backward-difference"])
def test_the_public_bounds_on_the_default_grid_are_the_bisections(bd):
    p = LOOPS[4]
    assert passivity_boundary(p, bd) == pytest.approx(
        _by_bisection(p, bd, "K", 1e7, 20000), rel=1e-12, abs=1e7 * 2.0**-59)
    assert largest_passive_bc(p, bd) == pytest.approx(
        _by_bisection(p, bd, "Bc", 1e4, 20000), rel=1e-12, abs=1e4 * 2.0**-59, nan_ok=True)


def test_the_cases_the_bisection_cannot_bracket():
    """Not passive at 0 (nan, K's boundary 0) and passive at any Bc (inf)."""
    active = LoopParams(b=0.1, B=1.0)  # b < |B|: active with the backward difference
    assert math.isnan(largest_passive_bc(active, True))
    assert passivity_boundary(active, True) == 0.0
    # the sampled velocity's damping drops out at Nyquist: every Bc is passive
    assert largest_passive_bc(LoopParams(), False) == math.inf
    assert passivity_boundary(replace(LoopParams(), b=5.0), False) == pytest.approx(
        2 * 5.0 / 1e-3, rel=1e-12)
