"""``hapticfmu passivity``: Colgate & Schenkel's condition, the largest passive Bc and the
energy test through the FMUs, for a scenario's loop."""

from __future__ import annotations

import math
from typing import Annotated, Optional

import typer

from .app import Assignments, Table, app, out, print_json, reported
from .progress import shown
from .robust import robust_passivity_output, vary_option


@app.command()
def passivity(
    scenario: Annotated[Optional[str], typer.Argument(
        help="A 1-DOF scenario file or built-in name (default: paper-proposed).")] = None,
    assignments: Assignments = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the numbers as one JSON object instead of tables.")] = False,
    vary: Annotated[Optional[list[str]], vary_option()] = None,
) -> None:
    """Is the loop passive? Colgate & Schenkel's condition and the energy test.

    The condition for the velocity the wall and controller use (with its filter), the largest
    passive controller damping Bc, the energy the hand puts in per cycle of a sine motion of
    the handle through the FMUs (and of the motion straight between its samples, the
    condition's worst case), the DOB off; the largest passive Bc for an encoder velocity
    by sample period and velocity filter; and passivity to the hand's force, held over each
    step, with the DOB as the scenario has it (Re Z_h >= 0 up to Nyquist), checked by the
    energy a sine force puts in through the FMUs."""
    from ..studies.passivity import passivity_report

    with reported():
        if vary:  # the guarantee over the ranges instead (orchestrator.studies.robust)
            robust_passivity_output(scenario or "paper-proposed", assignments or [], vary,
                                    as_json)
            return
        with shown():
            report = passivity_report(scenario or "paper-proposed", assignments or [])
        samples_only = report.velocity.startswith("backward")  # the controller sees only x_k
        if as_json:
            print_json(_report_json(report, samples_only))
            return
        verdict = "passive" if report.margin >= 0.0 else "not passive"
        sinusoidal = ("" if math.isnan(report.sinusoidal_margin) else
                      f"; the sinusoidal balance's {report.sinusoidal_margin:.4g} N s/m")
        out.print(f"{report.scenario}: {verdict} ({report.condition}, {report.velocity}): "
                  f"margin {report.margin:.4g} N s/m{sinusoidal}")
        bc = report.largest_passive_bc
        out.print("largest passive controller damping: " + (
            "none (not passive at Bc = 0)" if math.isnan(bc) else "any Bc >= 0" if
            math.isinf(bc) else f"Bc = {bc:.4g} N s/m") + (
            f"; the loop turns unstable at Bc = {report.unstable_bc:.6g} N s/m"
            if math.isfinite(report.unstable_bc) else ""))
        columns = ["omega [rad/s]", "sine [J/cycle]"]
        if samples_only:  # with a measured velocity the straight motion is another input
            columns.append("straight between samples [J/cycle]")
        table = Table(*columns, title="energy the hand puts in through the FMUs (< 0: "
                      "active), DOB off")
        for r in report.energy:
            table.add_row(f"{r.omega:.1f}", f"{r.energy_per_cycle:.4e}",
                          *([f"{r.least_dissipating:.4e}"] if samples_only else []))
        out.print(table)
        cutoffs = next(iter(report.encoder_bc.values()), {})
        table = Table("T [ms]", *(f"f_c {fc:g} Hz" if fc else "no filter" for fc in cutoffs),
                      title="largest passive Bc [N s/m], encoder velocity low-passed at f_c "
                            "in wall and controller")
        for T, row in report.encoder_bc.items():
            table.add_row(f"{T * 1e3:g}", *(f"{bc:.4g}" for bc in row.values()))
        if report.encoder_bc:
            out.print(table)
        _print_hand(report.hand)


def _report_json(report, samples_only: bool) -> dict:
    """The report as ``--json`` prints it."""
    return {
        "scenario": report.scenario, "velocity": report.velocity,
        "condition": report.condition,
        "margin_Ns_per_m": report.margin,
        "sinusoidal_margin_Ns_per_m": report.sinusoidal_margin,
        "passive": report.margin >= 0.0,
        "largest_passive_Bc_Ns_per_m": report.largest_passive_bc,
        "unstable_above_Bc_Ns_per_m": report.unstable_bc,
        "energy_test": [{"omega_rad_per_s": r.omega, "sine_J": r.energy_per_cycle,
                         "least_dissipating_J": (r.least_dissipating if samples_only
                                                 else None)}
                        for r in report.energy],
        "encoder_largest_passive_Bc": [
            {"T_s": T, "velocity_cutoff_Hz": fc, "Bc_Ns_per_m": bc}
            for T, row in report.encoder_bc.items() for fc, bc in row.items()],
        "hand_port": _hand_json(report.hand),
    }


def _hand_json(hand) -> dict:
    return {"dob": hand.dob, "margin_Ns_per_m": hand.margin, "at_omega_rad_per_s": hand.omega,
            "passive": hand.margin >= 0.0,
            "largest_passive_Bc_Ns_per_m": hand.largest_passive_bc,
            "energy_test_not_run": hand.not_run or None,
            "energy_test": [{"omega_rad_per_s": r.omega, "sine_force_J": r.energy_per_cycle}
                            for r in hand.energy]}


def _print_hand(hand) -> None:
    """Passivity to the hand's held force, the DOB as the scenario has it."""
    dob = "DOB on" if hand.dob else "DOB off"
    if not math.isfinite(hand.margin):
        out.print(f"to the hand ({dob}): not passive, the loop is not stable")
        return
    verdict = "passive" if hand.margin >= 0.0 else "not passive"
    bc = hand.largest_passive_bc
    out.print(f"to the hand ({dob}, its force held over each step): {verdict}, min Re Z_h "
              f"{hand.margin:.4g} N s/m at {hand.omega:.1f} rad/s; largest passive Bc: " + (
                  "none (not passive at Bc = 0)" if math.isnan(bc) else "any over the scan"
                  if math.isinf(bc) else f"{bc:.4g} N s/m"))
    if hand.not_run:
        out.print(f"energy test through the FMUs not run: {hand.not_run}")
        return
    table = Table("omega [rad/s]", "sine force, 1 N [J/cycle]",
                  title=f"energy the hand puts in through the FMUs (< 0: active), {dob}")
    for r in hand.energy:
        table.add_row(f"{r.omega:.1f}", f"{r.energy_per_cycle:.4e}")
    out.print(table)
