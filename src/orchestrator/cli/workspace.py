"""``hapticfmu workspace``: the 6-DOF device's per-axis Z-width and passivity bound over a grid
of poses (orchestrator.studies.workspace), identification through the FMUs at home and at the
worst pose."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import ScenarioError
from .app import Assignments, Table, app, out, print_json, reported
from .paths import picture_kinds, writable_file
from .progress import shown


@app.command()
def workspace(
    scenario: Annotated[Optional[str], typer.Argument(
        help="A 6-DOF scenario file or built-in name.")] = "paper6-typical",
    translation: Annotated[float, typer.Option(
        "--translation", min=0.0, help="Half-width of the translations x, y, z [m].")] = 0.02,
    rotation: Annotated[float, typer.Option(
        "--rotation", min=0.0, help="Half-width of the rotations rx, ry, rz [rad].")] = 0.15,
    levels: Annotated[int, typer.Option(
        "--levels", min=1, help="Poses on each axis line either side of home.")] = 2,
    corners: Annotated[bool, typer.Option(
        "--corners/--no-corners", help="Also the corners of the translation cube (at the "
        "half-width) and of the rotation cube (at half of it).")] = True,
    stroke: Annotated[float, typer.Option(
        "--stroke", min=1e-6, help="Each leg's travel either side of its home length [m].")] =
        0.02,
    axis: Annotated[Optional[list[str]], typer.Option(
        "--axis", help="An axis to analyse (repeatable; default all six).")] = None,
    identify: Annotated[bool, typer.Option(
        "--identify/--no-identify", help="Identify each axis through the FMUs at home and at "
        "the worst pose, against the analytic mass and damping.")] = True,
    duration: Annotated[float, typer.Option(
        "--duration", min=0.1, help="The identification's chirp [s].")] = 6.0,
    confirm: Annotated[bool, typer.Option(
        "--confirm/--no-confirm", help="At the worst pose and axis, the wall 5 % below and "
        "above the map's stable K through the FMUs, the other axes locked: its mode's growth "
        "rate.")] = True,
    assignments: Assignments = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="The figure.")] = Path(
        "workspace.png"),
    table: Annotated[Optional[Path], typer.Option(
        "--table", help="Write the table, one row per pose and axis (.csv or .md).")] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the map as one JSON object instead (the figure is still "
        "drawn).")] = False,
) -> None:
    """The 6-DOF device's Z-width and passivity bound per axis over a grid of poses.

    At each pose the legs reach (within --stroke, forward kinematics converging, the leg
    Jacobian well conditioned), each axis is the scenario's 1-DOF loop of that axis with the
    pose's own mass and damping: the diagonal of M(q) and B(q) (the other axes locked, what
    identification measures), and beside it the other axes free."""
    from hapticfmu.analysis.poses import pose_grid

    from ..studies.workspace import identify_at, workspace_map
    from ..studies.workspace_figure import plot_workspace

    with reported():
        writable_file(output, "-o", picture_kinds())
        writable_file(table, "--table", (".csv", ".md"))
        name = scenario or "paper6-typical"
        grid = pose_grid((translation,) * 3 + (rotation,) * 3, levels, corners)
        chosen = tuple(axis or ("x", "y", "z", "rx", "ry", "rz"))
        with shown():
            result = workspace_map(name, grid, axes=chosen, base=assignments or [],
                                   stroke=stroke)
            worst = result.worst_overall()
            poses = [result.poses[0].pose] + ([worst[0].pose] if any(worst[0].pose.q) else [])
            found = identify_at(name, poses, chosen, base=assignments or [],
                                duration=duration) if identify else []
            rates = _confirmed(name, result, assignments or []) if confirm else None
        plot_workspace(result, output)
        if table is not None:
            _write_table(result, table)
        if as_json:
            print_json({**_as_json(result, found, output), "confirmed": rates})
        else:
            _print(result, found, output, rates)


def _confirmed(scenario: str, result, base: list[str]) -> dict:
    """The growth rates 5 % below and above the stable K at the worst pose and axis."""
    from ..studies.progress import each
    from ..studies.workspace_cosim import decay_rate

    pose, axis, _ = result.worst_overall()
    K = pose.axes[axis]["locked"].K_stable
    below, above = (decay_rate(scenario, pose.pose.q, axis, f * K, base=base)
                    for f in each(f"{scenario}: the worst pose through the FMUs", (0.95, 1.05)))
    return {"pose": pose.pose.name, "axis": axis, "K_stable": K,
            "rate_below_per_s": below, "rate_above_per_s": above}


def _as_json(result, found, figure: Path) -> dict:
    from ..studies.workspace import rows

    pose, axis, ratio = result.worst_overall()
    passive, passive_axis, passive_ratio = result.worst_overall("K_passive")
    return {"scenario": result.scenario, "stroke_m": result.stroke,
            "max_condition": result.max_condition, "figure": str(figure),
            "poses": rows(result),
            "unreachable": [{"pose": p.name, "q": list(p.q), "why": r.why}
                            for p, r in result.unreachable],
            "worst": {a: result.worst(a).pose.name for a in result.poses[0].axes},
            "worst_overall": {"pose": pose.pose.name, "q": list(pose.pose.q), "axis": axis,
                              "K_stable_vs_home": ratio},
            "worst_passive": {a: result.worst(a, "K_passive").pose.name
                              for a in result.poses[0].axes},
            "worst_overall_passive": {"pose": passive.pose.name, "q": list(passive.pose.q),
                                      "axis": passive_axis, "K_passive_vs_home": passive_ratio},
            "identified": [{"pose": i.pose.name, "axis": i.axis, "M": i.M, "B": i.B,
                            "m_analytic": i.m_analytic, "b_analytic": i.b_analytic,
                            "fit_error": i.fit_error} for i in found]}


def _print(result, found, figure: Path, rates: dict | None) -> None:
    chosen = list(result.poses[0].axes)
    grid = Table("pose", *(f"{a}: K stable (vs home)" for a in chosen),
                 title=f"{result.scenario}: the stable K at the wall's B per axis, locked "
                       "reduction")
    for p in result.poses:
        grid.add_row(p.pose.name, *(f"{p.axes[a]['locked'].K_stable:.5g} "
                                    f"({result.loss(p, a) - 1:+.1%})" for a in chosen))
    out.print(grid)
    for p, r in result.unreachable:
        out.print(f"unreachable: {p.name}: {r.why}", markup=False)
    for a in chosen:
        w = result.worst(a)
        b = w.axes[a]["locked"]
        p = result.worst(a, "K_passive")
        out.print(f"worst pose for {a}: {w.pose.name}: K stable {b.K_stable:.5g} "
                  f"({result.loss(w, a) - 1:+.1%} of home), m = {b.m:.6g}, b = {b.b:.6g}; "
                  f"least passive K {p.axes[a]['locked'].K_passive:.5g} at {p.pose.name} "
                  f"({result.loss(p, a, 'K_passive') - 1:+.1%})", markup=False)
    pose, axis, ratio = result.worst_overall()
    passive, passive_axis, passive_ratio = result.worst_overall("K_passive")
    out.print(f"worst pose overall: {pose.pose.name} ({axis}'s stable K {ratio - 1:+.1%} of "
              f"home); by the passivity bound {passive.pose.name} ({passive_axis}: "
              f"{passive_ratio - 1:+.1%})", markup=False)
    for i in found:
        out.print(f"identified at {i.pose.name}, {i.axis}: M = {i.M:.6g} "
                  f"({i.M / i.m_analytic - 1:+.2%} of M(q)'s {i.m_analytic:.6g}), B = "
                  f"{i.B:.6g} ({i.B / i.b_analytic - 1:+.2%} of {i.b_analytic:.6g}), fit error "
                  f"{i.fit_error:.1e}", markup=False)
    if rates is not None:
        out.print(f"through the FMUs at {rates['pose']}, {rates['axis']}, the other axes locked: "
                  f"the wall 5 % below the stable K {rates['K_stable']:.5g} "
                  f"{'rings down' if rates['rate_below_per_s'] < 0 else 'GROWS'} (rate "
                  f"{rates['rate_below_per_s']:+.3g} 1/s), 5 % above "
                  f"{'grows' if rates['rate_above_per_s'] > 0 else 'RINGS DOWN'} "
                  f"({rates['rate_above_per_s']:+.3g} 1/s)", markup=False)
    out.print(f"figure: {figure}", markup=False)


def _write_table(result, path: Path) -> None:
    from ..studies.workspace import rows

    table = rows(result)
    if not table:
        raise ScenarioError("workspace: no reachable pose to tabulate")
    keys = [k for k in table[0] if k != "q"]
    with open(path, "w", newline="", encoding="utf-8") as handle:
        if path.suffix.lower() == ".csv":
            writer = csv.DictWriter(handle, keys, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(table)
            return
        handle.write("| " + " | ".join(keys) + " |\n|" + "---|" * len(keys) + "\n")
        for row in table:
            handle.write("| " + " | ".join(f"{row[k]:.6g}" if isinstance(row[k], float)
                                            else str(row[k]) for k in keys) + " |\n")
