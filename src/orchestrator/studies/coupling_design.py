"""``hapticfmu coupling-design``: a virtual coupling (K_vc, B_vc) for a scenario's wall, and
for a range of hands on its handle.

Objective: the stiffest display, the wall and the coupling in series, K K_vc / (K + K_vc),
over a grid of (K_vc, B_vc), among the admissible couplings; ties go to the lower damping
(less drag felt in free motion). Admissible: (1) the two-port absolutely stable by
Llewellyn's conditions (``hapticfmu.analysis.two_port``: stable with any passive hand and
any passive environment at its held-force ports), unless ``llewellyn`` is off; (2) the
scenario's loop with the wall on the tool stable (its spectral radius, with the scenario's
hand or the operator a force source); (3) with a hand range (``box``), the loop stable for
every hand in it: the least stability margin 1 - radius over the box by the robust method of
``orchestrator.studies.robust.worst_case`` (grid, bounded optimizer from its worst point,
confirming local grid) positive. The grid's choice is then refined: K_vc is bisected, at
its B_vc, towards the grid's next stiffer value (inadmissible by then) to ``RTOL``: the
first coupling found inadmissible is within ``RTOL`` of the choice.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from hapticfmu.analysis import LoopParams

from ..core.changes import Base
from ..errors import ScenarioError
from .robust import WorstCase, loop_setter, worst_case

RTOL = 1e-3  # the refined K_vc's resolution, relative


@dataclass(frozen=True)
class CouplingChoice:
    K_vc: float  # [N/m]
    B_vc: float  # [N s/m]
    displayed_K: float  # [N/m] wall and coupling in series
    llewellyn_cross: float  # the least of Llewellyn's third condition over frequency
    radius: float  # of the loop with the wall
    candidates: int
    admissible: int  # of the grid, by (1) and (2) (the hands of a box are tried in order)
    at_grid_end: bool  # K_vc is the grid's largest: a stiffer one may be admissible too
    refined_from: float = float("nan")  # [N/m] the grid's K_vc the bisection started from
    worst_hand: WorstCase | None = None  # of 1 - radius over the box, at the choice


@dataclass(frozen=True)
class _Check:
    """What decides a coupling's admissibility, on the scenario's loop ``p``."""

    p: LoopParams
    apply: Callable[[LoopParams, Mapping[str, float]], LoopParams]
    box: Mapping[str, tuple[float, float]]
    llewellyn: bool

    def at(self, K_vc: float, B_vc: float) -> LoopParams:
        assert self.p.coupling is not None
        return replace(self.p, coupling=replace(self.p.coupling, K_vc=float(K_vc),
                                                B_vc=float(B_vc)))

    def nominal(self, q: LoopParams) -> tuple[bool, float, float]:
        """(admissible by (1) and (2), Llewellyn's least cross term, the radius)."""
        from hapticfmu.analysis.stability import spectral_radius
        from hapticfmu.analysis.two_port import llewellyn

        radius = spectral_radius(q)
        if not self.llewellyn:
            return radius < 1.0, float("nan"), radius
        test = llewellyn(replace(q, hand=None))
        return test.absolutely_stable and radius < 1.0, test.cross, radius

    def hands(self, q: LoopParams) -> WorstCase | None:
        """The least margin 1 - radius over the box, None without a box."""
        return worst_case(hand_margin(q, self.apply), self.box) if self.box else None

    def admissible(self, K_vc: float, B_vc: float) -> bool:
        q = self.at(K_vc, B_vc)
        if not self.nominal(q)[0]:
            return False
        worst = self.hands(q)
        return worst is None or worst.value > 0.0


def hand_margin(q: LoopParams, apply: Callable[[LoopParams, Mapping[str, float]], LoopParams]
                ) -> Callable[[Mapping[str, float]], float]:
    """1 - the spectral radius of ``apply(q, values)``, the device loop (which does not depend
    on the hand) built once for each loop without its hand."""
    from hapticfmu.analysis.admittance import sampled_data_loop
    from hapticfmu.analysis.hand import close_with_hand
    from hapticfmu.analysis.stability import spectral_radius

    devices: dict[LoopParams, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def margin(values: Mapping[str, float]) -> float:
        loop = apply(q, values)
        if loop.hand is None:
            return 1.0 - spectral_radius(loop)
        key = replace(loop, hand=None)
        if key not in devices:
            d = sampled_data_loop(key)
            devices[key] = (np.asarray(d.A), np.asarray(d.B)[:, 0], np.asarray(d.C))
        A = close_with_hand(*devices[key], loop.hand, loop.T)[0]
        return 1.0 - float(max(abs(np.linalg.eigvals(A))))

    return margin


def design(scenario: str, base: Base = (), stiffnesses: Sequence[float] = (),
           dampings: Sequence[float] = (), box: Mapping[str, tuple[float, float]] | None = None,
           llewellyn: bool = True) -> CouplingChoice:
    """The coupling the objective picks (see the module's docstring); ``box`` a hand range
    as ``robust.parse_vary`` gives it."""
    from threadpoolctl import threadpool_limits

    # thousands of small matrices: a BLAS thread pool costs ~200x here on a busy machine
    # (scipy's expm of the hand's 6 x 6: 7.9 ms of CPU against 39 us on one thread)
    with threadpool_limits(1):
        return _design(scenario, base, stiffnesses, dampings, box, llewellyn)


def _design(scenario: str, base: Base, stiffnesses: Sequence[float], dampings: Sequence[float],
            box: Mapping[str, tuple[float, float]] | None, llewellyn: bool) -> CouplingChoice:
    p, apply = loop_setter(scenario, base, list(box or {}))
    if p.coupling is None:
        raise ScenarioError(f"coupling-design: scenario '{scenario}' has no virtual coupling "
                            "(a component built from the coupling FMU)")
    check = _Check(p, apply, dict(box or {}), llewellyn)
    Ks = sorted(float(k) for k in stiffnesses) or list(np.geomspace(100.0, 10000.0, 25))
    Bs = sorted(float(b) for b in dampings) or list(np.linspace(0.0, 5.0, 11))
    nominal = {(K, B): check.nominal(check.at(K, B)) for K in Ks for B in Bs}
    ranked = sorted((c for c in nominal if nominal[c][0]),
                    key=lambda c: (-_shown(p, c[0]), c[1]))
    for K_vc, B_vc in ranked:
        worst = check.hands(check.at(K_vc, B_vc))
        if worst is None or worst.value > 0.0:
            return _refined(check, Ks, (K_vc, B_vc), len(ranked), len(nominal))
    raise ScenarioError(f"coupling-design: scenario '{scenario}': no coupling of the grid "
                        "is " + ("absolutely stable with " if llewellyn else "") +
                        "its wall stable" + (" for every hand of the box" if box else ""))


def _shown(p: LoopParams, K_vc: float) -> float:
    return p.K * K_vc / (p.K + K_vc) if p.K > 0 else float(K_vc)


def _refined(check: _Check, Ks: list[float], grid_choice: tuple[float, float],
             admissible: int, candidates: int) -> CouplingChoice:
    """The grid's choice with K_vc bisected towards the grid's next stiffer value."""
    from hapticfmu.analysis.bisection import narrow

    K_vc, B_vc = grid_choice
    stiffer = [K for K in Ks if K > K_vc]
    if stiffer:
        K_vc = narrow(lambda K: check.admissible(K, B_vc), K_vc, stiffer[0], rtol=RTOL)[0]
    q = check.at(K_vc, B_vc)
    _, cross, radius = check.nominal(q)
    return CouplingChoice(K_vc, B_vc, _shown(check.p, K_vc), cross, radius, candidates,
                          admissible, at_grid_end=not stiffer, refined_from=grid_choice[0],
                          worst_hand=check.hands(q))
