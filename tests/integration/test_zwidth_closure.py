"""The Z-width's exact closure: the largest B with a passive K > 0, bisected between the curve's
points, against the closed forms (b for the backward difference, the damping edge
b coth(bT/2m) for the sampled velocity, whose condition K < 2b/T holds up to it)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from hapticfmu.analysis import LoopParams
from orchestrator.studies.zwidth import zwidth


@pytest.mark.slow  # seconds of exact loops over a grid or an optimizer
@pytest.mark.parametrize("delay", [0, 1])
def test_the_backward_differences_region_closes_at_b_not_at_a_grid_point(delay):
    # 10 points: the grid's last passive B is further from b, the exact closure the same
    z = zwidth(replace(LoopParams(), wall_bd=True, delay=delay), points=10)
    grid = max(r.B for r in z.points if r.passive_K > 0)
    assert grid < 1.4 and z.closure_B == pytest.approx(1.566, rel=1e-8)


@pytest.mark.slow  # seconds of exact loops over a grid or an optimizer
def test_the_sampled_velocitys_region_reaches_the_damping_edge():
    p = LoopParams()
    edge = p.b / math.tanh(p.b * p.T / (2 * p.m))
    assert zwidth(p, points=10).closure_B == pytest.approx(edge, rel=1e-8)

