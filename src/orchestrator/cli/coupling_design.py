"""``hapticfmu coupling-design``: the stiffest virtual coupling that stays absolutely stable
(Llewellyn) with the scenario's wall stable, and stable for every hand of a range."""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from ..errors import ScenarioError
from .app import Assignments, app, out, print_json, reported
from .robust import vary_option


@app.command("coupling-design")
def coupling_design(
    scenario: Annotated[Optional[str], typer.Argument(
        help="A 1-DOF scenario with a virtual coupling (default: paper-coupling; with a "
        "hand: paper-coupling-hand).")] = None,
    stiffness: Annotated[Optional[str], typer.Option(
        "--K-vc", help="Coupling stiffnesses V1,V2,... or START:STOP:COUNT [N/m] (default: "
        "25 log-spaced from 100 to 10000).")] = None,
    damping: Annotated[Optional[str], typer.Option(
        "--B-vc", help="Coupling dampings [N s/m] (default: 0 to 5 by 0.5).")] = None,
    assignments: Assignments = None,
    vary: Annotated[Optional[list[str]], vary_option()] = None,
    llewellyn: Annotated[bool, typer.Option(
        "--llewellyn/--no-llewellyn", help="Require Llewellyn's absolute stability of the "
        "two-port (default), or only the loop's stability (for every hand of --vary).")] = True,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object instead.")] = False,
) -> None:
    """Pick (K_vc, B_vc) for the scenario's wall: the stiffest display (wall and coupling in
    series) over the grid whose two-port is absolutely stable by Llewellyn's conditions (stable
    with any passive hand and environment), whose loop with the wall is stable and, with
    --vary hand.PARAMETER=LOW:HIGH, stable for every hand of that box (its worst case by
    stability --vary's method); K_vc then bisected towards the grid's next stiffer value."""
    from ..studies.coupling_design import design
    from ..studies.robust import parse_vary
    from ..studies.sweep import axis_values

    def values(spec: Optional[str], name: str) -> list[float]:
        try:
            return [] if spec is None else [float(v) for v in axis_values(spec)]
        except ValueError as exc:
            raise ScenarioError(f"--{name} {spec}: {exc}") from None

    with reported():
        name = scenario or "paper-coupling"
        box = parse_vary(vary or [])
        c = design(name, assignments or [], values(stiffness, "K-vc"), values(damping, "B-vc"),
                   box, llewellyn)
        if as_json:
            print_json(_as_json(name, box, llewellyn, c))
            return
        out.print(_as_text(name, c), markup=False)


def _as_json(name: str, box: dict, llewellyn: bool, c) -> dict:
    from .robust import method_of

    worst = c.worst_hand
    return {"scenario": name, "K_vc_N_per_m": c.K_vc, "B_vc_Ns_per_m": c.B_vc,
            "displayed_K_N_per_m": c.displayed_K, "llewellyn": llewellyn,
            "llewellyn_least_cross": c.llewellyn_cross, "spectral_radius": c.radius,
            "candidates": c.candidates, "admissible": c.admissible,
            "at_grid_end": c.at_grid_end, "refined_from_K_vc_N_per_m": c.refined_from,
            "box": {k: list(v) for k, v in box.items()},
            "worst_hand": None if worst is None else {
                "at": worst.at, "stability_margin": worst.value,
                "spectral_radius": 1.0 - worst.value, **method_of(worst)}}


def _as_text(name: str, c) -> str:
    from ..studies.coupling_design import RTOL

    text = (f"{name}: K_vc = {c.K_vc:.6g} N/m, B_vc = {c.B_vc:.4g} N s/m: the wall displayed "
            f"as {c.displayed_K:.6g} N/m in series; " + (
                f"absolutely stable (Llewellyn's least third condition {c.llewellyn_cross:.3g})"
                if c.llewellyn_cross == c.llewellyn_cross else "Llewellyn not required") +
            f", the loop's spectral radius {c.radius:.6f}; {c.admissible} of {c.candidates} "
            "couplings of the grid admissible")
    if c.at_grid_end:
        text += "; K_vc is the grid's largest: widen --K-vc"
    elif c.K_vc != c.refined_from:
        text += f"; K_vc bisected from the grid's {c.refined_from:.6g} to {RTOL:g} relative"
    w = c.worst_hand
    if w is not None:
        text += ("\nworst hand: " + ", ".join(f"{k} = {v:.4g}" for k, v in w.at.items()) +
                 f", spectral radius {1.0 - w.value:.7f}; {w.evaluations} evaluations, " +
                 ("confirmed by the fine grid" if w.confirmed else "NOT confirmed by the fine "
                  "grid") + " (steps " + ", ".join(f"{k} {v:.3g}" for k, v in
                                                    w.fine_step.items()) + ")")
    return text
