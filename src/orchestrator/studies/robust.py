"""Guarantees over parameter ranges: the worst case of a loop reading (the Z-width's K_max, a
passivity margin) over a box of parameters, each point an exact sampled-loop evaluation.

Method (``worst_case``): the reading on a coarse grid of the box (``COARSE`` values per
parameter, ends included); from its worst point, scipy's bounded Nelder-Mead; then a finer
local grid (``FINE`` values per parameter over one coarse step either side of the
optimizer's point, clipped to the box) confirms it: the worst value of all three is the
answer, and ``confirmed`` says whether the fine grid found nothing worse than the optimizer
(to 1e-9 relative). The guarantee holds for the box as far as these evaluations resolve it:
a worse corner narrower than the fine grid's step could hide.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
from scipy.optimize import minimize

from hapticfmu.analysis import LoopParams

from ..core.changes import Base, as_changes
from ..core.roles import roles
from ..errors import ScenarioError
from ..runner import prepare
from .measure import loop_of

COARSE = 5
FINE = 9

# role key -> (LoopParams field holding a nested dataclass, or "" for LoopParams itself)
_NESTED = {"hand": "hand", "coupling": "coupling"}
_DIRECT = {"plant.m": "m", "plant.b": "b", "wall.K": "K", "wall.B": "B",
           "controller.Bc": "Bc", "controller.Kc": "Kc", "dob.M_n": "M_n", "dob.B_n": "B_n",
           "dob.cutoff": "cutoff"}


@dataclass(frozen=True)
class WorstCase:
    """The worst reading over the box and where it is."""

    value: float
    at: dict[str, float]
    evaluations: int
    confirmed: bool  # the fine grid found nothing worse than the optimizer
    fine_step: dict[str, float]  # the fine grid's step per parameter


def parse_vary(specs: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``["hand.k_g=500:5000", ...]`` as {name: (low, high)}; a ScenarioError names a bad one."""
    box: dict[str, tuple[float, float]] = {}
    for spec in specs:
        name, sep, span = spec.partition("=")
        low, colon, high = span.partition(":")
        try:
            lo, hi = float(low), float(high)
        except ValueError:
            lo = hi = math.nan
        if not sep or not colon or not lo < hi or "." not in name:
            raise ScenarioError(f"--vary {spec}: expected COMPONENT.PARAMETER=LOW:HIGH with "
                                "LOW < HIGH")
        if name in box:
            raise ScenarioError(f"--vary {spec}: {name} is varied twice")
        box[name] = (lo, hi)
    return box


def loop_setter(scenario: str, base: Base, names: Sequence[str]
                ) -> tuple[LoopParams, Callable[[LoopParams, Mapping[str, float]], LoopParams]]:
    """The scenario's loop and a function that sets the named parameters on it, each found by
    its component's role; a ScenarioError names one the loop analysis does not hold."""
    system = prepare(scenario, changes=as_changes(base))
    p = loop_of(system, "--vary")
    key_of = {name: role.key for role, names_ in roles(system).items() for name in names_}
    targets = {}
    for name in names:
        component, _, param = name.partition(".")
        key = key_of.get(component)
        nested = _NESTED.get(key or "")
        if nested is not None and getattr(p, nested) is not None and param in {
                f.name for f in fields(getattr(p, nested))}:
            targets[name] = (nested, param)
        elif f"{key}.{param}" in _DIRECT:
            targets[name] = ("", _DIRECT[f"{key}.{param}"])
        else:
            raise ScenarioError(f"--vary {name}: not a parameter of scenario "
                                f"'{system.scenario.name}''s loop that the analysis models")

    def apply(loop: LoopParams, values: Mapping[str, float]) -> LoopParams:
        for name, value in values.items():
            nested, attr = targets[name]
            if nested:
                loop = replace(loop, **{nested: replace(getattr(loop, nested),
                                                        **{attr: float(value)})})
            else:
                loop = replace(loop, **{attr: float(value)})
        return loop

    return p, apply


def worst_case(reading: Callable[[Mapping[str, float]], float],
               box: Mapping[str, tuple[float, float]]) -> WorstCase:
    """The least ``reading`` over ``box`` (see the module's docstring)."""
    names = list(box)
    low = np.array([box[n][0] for n in names])
    high = np.array([box[n][1] for n in names])
    seen: dict[tuple[float, ...], float] = {}

    def at(point: np.ndarray) -> float:
        key = tuple(float(v) for v in np.clip(point, low, high))
        if key not in seen:
            value = reading(dict(zip(names, key)))
            seen[key] = -math.inf if math.isnan(value) else value  # unknown: the worst
        return seen[key]

    axes = [np.linspace(lo, hi, COARSE) for lo, hi in zip(low, high)]
    for point in itertools.product(*axes):
        at(np.array(point))
    start = np.array(min(seen, key=lambda k: seen[k]), dtype=float)
    scale = high - low
    found = minimize(lambda u: at(low + u * scale), (start - low) / scale, method="Nelder-Mead",
                     bounds=[(0.0, 1.0)] * len(names),
                     options={"xatol": 1e-4, "fatol": 0.0, "maxfev": 200})
    best = np.clip(low + found.x * scale, low, high)
    optimizer_value = at(best)
    coarse_step = scale / (COARSE - 1)
    fine = [np.linspace(max(lo, b - s), min(hi, b + s), FINE)
            for lo, hi, b, s in zip(low, high, best, coarse_step)]
    fine_values = [at(np.array(point)) for point in itertools.product(*fine)]
    worst_key = min(seen, key=lambda k: seen[k])
    confirmed = min(fine_values) >= optimizer_value - 1e-9 * abs(optimizer_value)
    return WorstCase(seen[worst_key], dict(zip(names, worst_key)), len(seen), confirmed,
                     {n: float(2 * s / (FINE - 1)) for n, s in zip(names, coarse_step)})


def robust_zwidth(scenario: str, base: Base, box: Mapping[str, tuple[float, float]],
                  dampings: Sequence[float]) -> dict[float, tuple[float, WorstCase]]:
    """For each wall damping B: (K_max at the nominal parameters, the worst K_max over the
    box): the guaranteed Z-width is stable below the worst."""
    from hapticfmu.analysis.stability import pole_boundary

    p, apply = loop_setter(scenario, base, list(box))

    def at_damping(B: float) -> tuple[float, WorstCase]:
        wall = replace(p, B=B)
        return pole_boundary(wall), worst_case(lambda v: pole_boundary(apply(wall, v)), box)

    return {B: at_damping(B) for B in dampings}


def robust_passivity(scenario: str, base: Base, box: Mapping[str, tuple[float, float]]
                     ) -> tuple[str, float, WorstCase]:
    """(the condition, its margin at the nominal parameters, the worst margin over the box)
    [N s/m]: with a hand, passivity to its held force (min Re Z_h); without, Colgate &
    Schenkel's for the wall's velocity. Passive over the whole box where the worst >= 0."""
    from hapticfmu.analysis.passivity import colgate_schenkel_margin, hand_port_margin

    p, apply = loop_setter(scenario, base, list(box))
    if p.hand is not None or p.dob:
        def margin(loop: LoopParams) -> float:
            return hand_port_margin(loop)[0]
        condition = "to the hand's held force, min Re Z_h"
    else:
        def margin(loop: LoopParams) -> float:
            return colgate_schenkel_margin(loop, loop.wall_bd)
        condition = "Colgate & Schenkel"
    return condition, margin(p), worst_case(lambda v: margin(apply(p, v)), box)
