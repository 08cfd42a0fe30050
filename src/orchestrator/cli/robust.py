"""``--vary`` on ``hapticfmu stability`` and ``passivity``: the guarantee over parameter
ranges and the worst case (orchestrator.studies.robust states the method)."""

from __future__ import annotations

import typer

from .app import Table, out, print_json

VARY_HELP = ("A parameter range COMPONENT.PARAMETER=LOW:HIGH (repeatable): the guarantee over "
             "the box and its worst case, from the exact sampled loop, instead of the default "
             "output.")


def method_of(worst) -> dict:
    """How the worst case was found, for a JSON answer (orchestrator.studies.robust)."""
    from ..studies.robust import COARSE, FINE

    return {"method": f"grid of {COARSE} per parameter, scipy's bounded Nelder-Mead from its "
                      f"worst point, a local grid of {FINE} per parameter over one coarse step "
                      "either side", "evaluations": worst.evaluations,
            "fine_step": worst.fine_step, "confirmed_by_fine_grid": worst.confirmed}


def robust_stability(scenario: str, assignments: list[str], vary: list[str],
                     dampings: list[float], as_json: bool) -> None:
    """The guaranteed Z-width at each B over the box ``vary``."""
    from ..studies.robust import parse_vary, robust_zwidth

    box = parse_vary(vary)
    rows = robust_zwidth(scenario, assignments, box, dampings)
    if as_json:
        print_json({"scenario": scenario, "box": {k: list(v) for k, v in box.items()},
                    "guaranteed": [{"B_Ns_per_m": B, "nominal_K_max_N_per_m": nominal,
                                    "guaranteed_K_max_N_per_m": worst.value,
                                    "worst_at": worst.at, **method_of(worst)}
                                   for B, (nominal, worst) in rows.items()]})
        return
    table = Table("B [N s/m]", "nominal K_max [N/m]", "guaranteed K_max [N/m]", "worst at",
                  "evaluations", "confirmed",
                  title=f"{scenario}: the Z-width for every parameter set in "
                        + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in box.items()))
    for B, (nominal, worst) in rows.items():
        table.add_row(f"{B:g}", f"{nominal:.6g}", f"{worst.value:.6g}",
                      ", ".join(f"{k} = {v:.4g}" for k, v in worst.at.items()),
                      str(worst.evaluations), "yes" if worst.confirmed else "NO")
    out.print(table)


def robust_passivity_output(scenario: str, assignments: list[str], vary: list[str],
                            as_json: bool) -> None:
    """Whether the loop is passive for every parameter set of the box, and the worst."""
    from ..studies.robust import parse_vary, robust_passivity

    box = parse_vary(vary)
    condition, nominal, worst = robust_passivity(scenario, assignments, box)
    if as_json:
        print_json({"scenario": scenario, "box": {k: list(v) for k, v in box.items()},
                    "condition": condition, "nominal_margin_Ns_per_m": nominal,
                    "worst_margin_Ns_per_m": worst.value, "worst_at": worst.at,
                    "passive_over_the_box": worst.value >= 0.0, **method_of(worst)})
        return
    verdict = "passive" if worst.value >= 0.0 else "not passive"
    out.print(f"{scenario}: {verdict} for every parameter set in "
              + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in box.items())
              + f" ({condition}): worst margin {worst.value:.4g} N s/m at "
              + ", ".join(f"{k} = {v:.4g}" for k, v in worst.at.items())
              + f"; nominal {nominal:.4g}; {worst.evaluations} evaluations, "
              + ("confirmed by the fine grid" if worst.confirmed else "NOT confirmed by the "
                 "fine grid"), markup=False)


def vary_option():
    """The ``--vary`` option's declaration, shared by the two commands."""
    return typer.Option("--vary", help=VARY_HELP)
