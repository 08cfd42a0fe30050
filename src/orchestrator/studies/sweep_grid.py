"""A sweep's grid: the Cartesian product of ``NAME=START:STOP:COUNT`` (COUNT values, ends
included) and ``NAME=V1,V2,...`` axes over scenario parameters."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ..core.changes import parse_value
from ..errors import ScenarioError
from .sweep_point import Point


def parse_axis(spec: str) -> list[str]:
    """``wall.K=100:2000:20`` or ``wall.B=0,1,2`` -> ["wall.K=100.0", ...]."""
    name, sep, values = spec.partition("=")
    if not sep or "." not in name:
        raise ScenarioError(f"--set-grid {spec}: expected COMPONENT.PARAMETER=START:STOP:COUNT "
                            f"or COMPONENT.PARAMETER=V1,V2,...")
    try:
        return [f"{name}={v!r}" for v in axis_values(values)]
    except ValueError as exc:
        raise ScenarioError(f"--set-grid {spec}: {exc}") from None


def axis_values(values: str) -> list[float | bool]:
    """``100:2000:20`` (COUNT values, ends included) or ``0,1,2``; ValueError says why not."""
    if ":" not in values:
        grid = [parse_value(v) for v in values.split(",")]
        return [float(v) if not isinstance(v, bool) else v for v in grid]
    parts = values.split(":")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise ValueError("expected START:STOP:COUNT, two numbers and an integer") from None
    if count < 1:
        raise ValueError("COUNT must be at least 1")
    return np.linspace(start, stop, count).tolist()


def grid_points(axes: Sequence[str]) -> list[Point]:
    return [Point(tuple(combo)) for combo in itertools.product(*(parse_axis(a) for a in axes))]
