"""``hapticfmu coupling-design``: the stiffest virtual coupling that stays absolutely stable
(Llewellyn) with the scenario's wall stable."""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from ..errors import ScenarioError
from .app import Assignments, app, out, print_json, reported


@app.command("coupling-design")
def coupling_design(
    scenario: Annotated[Optional[str], typer.Argument(
        help="A 1-DOF scenario with a virtual coupling (default: paper-coupling).")] = None,
    stiffness: Annotated[Optional[str], typer.Option(
        "--K-vc", help="Coupling stiffnesses V1,V2,... or START:STOP:COUNT [N/m] (default: "
        "25 log-spaced from 100 to 10000).")] = None,
    damping: Annotated[Optional[str], typer.Option(
        "--B-vc", help="Coupling dampings [N s/m] (default: 0 to 5 by 0.5).")] = None,
    assignments: Assignments = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object instead.")] = False,
) -> None:
    """Pick (K_vc, B_vc) for the scenario's wall: the stiffest display (wall and coupling in
    series) over the grid whose two-port is absolutely stable by Llewellyn's conditions (stable
    with any passive hand and environment) and whose loop with the wall is stable."""
    from ..studies.coupling_design import design
    from ..studies.sweep import axis_values

    def values(spec: Optional[str], name: str) -> list[float]:
        try:
            return [] if spec is None else [float(v) for v in axis_values(spec)]
        except ValueError as exc:
            raise ScenarioError(f"--{name} {spec}: {exc}") from None

    with reported():
        name = scenario or "paper-coupling"
        c = design(name, assignments or [], values(stiffness, "K-vc"), values(damping, "B-vc"))
        if as_json:
            print_json({"scenario": name, "K_vc_N_per_m": c.K_vc, "B_vc_Ns_per_m": c.B_vc,
                        "displayed_K_N_per_m": c.displayed_K,
                        "llewellyn_least_cross": c.llewellyn_cross, "spectral_radius": c.radius,
                        "candidates": c.candidates, "admissible": c.admissible,
                        "at_grid_end": c.at_grid_end})
            return
        out.print(f"{name}: K_vc = {c.K_vc:.6g} N/m, B_vc = {c.B_vc:.4g} N s/m: the wall "
                  f"displayed as {c.displayed_K:.6g} N/m in series; absolutely stable "
                  f"(Llewellyn's least third condition {c.llewellyn_cross:.3g}), the loop's "
                  f"spectral radius {c.radius:.6f}; {c.admissible} of {c.candidates} "
                  "couplings of the grid admissible" + (
                      "; K_vc is the grid's largest: widen --K-vc" if c.at_grid_end else ""),
                  markup=False)
