"""``hapticfmu coupling-design``: a virtual coupling (K_vc, B_vc) for a scenario's wall.

Objective: the stiffest display, the wall and the coupling in series, K K_vc / (K + K_vc),
over a grid of (K_vc, B_vc), among the couplings that keep (1) the two-port absolutely stable
by Llewellyn's conditions (``hapticfmu.analysis.two_port``: stable with any passive hand and
any passive environment at its held-force ports) and (2) the loop with the scenario's wall on
the tool stable (its spectral radius, the operator a force source). Ties go to the lower
damping (less drag felt in free motion).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..core.changes import Base, as_changes
from ..errors import ScenarioError
from ..runner import prepare
from .measure import loop_of


@dataclass(frozen=True)
class CouplingChoice:
    K_vc: float  # [N/m]
    B_vc: float  # [N s/m]
    displayed_K: float  # [N/m] wall and coupling in series
    llewellyn_cross: float  # the least of Llewellyn's third condition over frequency
    radius: float  # of the loop with the wall
    candidates: int
    admissible: int
    at_grid_end: bool  # K_vc is the grid's largest: a stiffer one may be admissible too


def design(scenario: str, base: Base = (), stiffnesses: Sequence[float] = (),
           dampings: Sequence[float] = ()) -> CouplingChoice:
    """The coupling the objective picks (see the module's docstring)."""
    from hapticfmu.analysis.stability import spectral_radius
    from hapticfmu.analysis.two_port import llewellyn

    p = loop_of(prepare(scenario, changes=as_changes(base)), "coupling-design")
    if p.coupling is None:
        raise ScenarioError(f"coupling-design: scenario '{scenario}' has no virtual coupling "
                            "(a component built from the coupling FMU)")
    Ks = list(stiffnesses) or list(np.geomspace(100.0, 10000.0, 25))
    Bs = list(dampings) or list(np.linspace(0.0, 5.0, 11))
    best: tuple[float, float, float, float, float] | None = None
    admissible = 0
    for K_vc in Ks:
        for B_vc in Bs:
            q = replace(p, coupling=replace(p.coupling, K_vc=float(K_vc), B_vc=float(B_vc)))
            test = llewellyn(q)
            radius = spectral_radius(q)
            if not (test.absolutely_stable and radius < 1.0):
                continue
            admissible += 1
            shown = p.K * K_vc / (p.K + K_vc) if p.K > 0 else float(K_vc)
            if best is None or (shown, -B_vc) > (best[2], -best[1]):
                best = (float(K_vc), float(B_vc), shown, test.cross, radius)
    if best is None:
        raise ScenarioError(f"coupling-design: scenario '{scenario}': no coupling of the grid "
                            "is absolutely stable with its wall stable")
    return CouplingChoice(*best, candidates=len(Ks) * len(Bs), admissible=admissible,
                          at_grid_end=best[0] == max(Ks))
