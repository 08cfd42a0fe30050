"""``hapticfmu tdpa``: a wall behind the passivity observer/controller or energy bounding,
through the FMUs, against the plain loop."""

from __future__ import annotations

import math
from typing import Annotated, Optional

import typer

from ..errors import ScenarioError
from .app import Assignments, Table, app, out, print_json, reported

MODES = {0: "plain (off)", 1: "PO/PC", 2: "energy bounding"}


@app.command()
def tdpa(
    scenario: Annotated[Optional[str], typer.Argument(
        help="A scenario with a tdpa or tdpa6 component (default: paper-tdpa).")] = None,
    stiffness: Annotated[str, typer.Option(
        "--K", help="Wall stiffnesses V1,V2,... or START:STOP:COUNT [N/m] (6-DOF: "
        "the x wall's).")] =
        "5000,15380,20000,50000",
    assignments: Assignments = None,
    stop_time: Annotated[float, typer.Option("--stop-time", help="Each run [s].")] = 5.0,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the rows as one JSON object instead of a table.")] = False,
) -> None:
    """Time-domain passivity: is the wall held, is the port passive, and at what price?

    For each wall stiffness, the 2 N step with the controller off (the plain loop), as a
    passivity observer/controller and as energy bounding: held or not, the observed energy's
    least value, the least true energy of the display's and of the controller's port (the
    held force's work on the plant's own motion), J (Eq. 11 against the wall's Yv), the
    force error of the step over the last second and chatter (RMS of the force above
    50 Hz over the run's second half). On a 6-DOF loop (tdpa6) the same per axis and on
    the 6-D port, the mode set on every axis, --K the x wall's."""
    from ..studies.sweep import axis_values
    from ..studies.tdpa import price
    from ..studies.tdpa6 import is_six_dof_loop

    with reported():
        name = scenario or "paper-tdpa"
        try:
            walls = [float(v) for v in axis_values(stiffness)]
        except ValueError as exc:
            raise ScenarioError(f"--K {stiffness}: {exc}") from None
        if is_six_dof_loop(name, assignments or []):
            _six_dof(name, walls, assignments or [], stop_time, as_json)
            return
        rows = price(name, walls, base=assignments or [], stop_time=stop_time)
        if as_json:
            print_json({"scenario": name, "rows": [
                {"K_N_per_m": r.K, "mode": r.mode, "held": r.held,
                 "observed_energy_min_J": r.observed_min,
                 "display_energy_min_J": r.display_energy_min,
                 "controller_port_energy_min_J": r.controller_energy_min,
                 "J_m2_per_s": r.J, "force_error_N": r.force_error, "chatter_N": r.chatter}
                for r in rows]})
            return
        table = Table("K [N/m]", "mode", "held", "E observed min [J]", "display W min [J]",
                      "controller W min [J]", r"J \[m^2/s]", "force error [N]", "chatter [N]",
                      title=f"{name}: the 2 N step behind time-domain passivity")
        for r in rows:
            held = "yes" if r.held else "no: diverged"
            table.add_row(f"{r.K:g}", MODES.get(r.mode, str(r.mode)), held,
                          *(_number(v) for v in (r.observed_min, r.display_energy_min,
                                                 r.controller_energy_min, r.J,
                                                 r.force_error, r.chatter)))
        out.print(table)


def _number(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{value:.3g}"


def _six_dof(name: str, walls: list[float], assignments: list, stop_time: float,
             as_json: bool) -> None:
    """The 6-DOF loop's rows: the 6-D port's figures, x's, and the worst axis's."""
    from ..studies.tdpa6 import price

    rows = price(name, walls, base=assignments, stop_time=stop_time)
    if as_json:
        print_json({"scenario": name, "rows": [
            {"K_x_N_per_m": r.K, "mode": r.mode, "port": r.port, "held": r.held,
             "observed_port_energy_min_J": r.observed_port_min,
             "controller_port_energy_min_J": r.controller_energy_min,
             "display_energy_min_J": r.display_energy_min, "J_x_m2_per_s": r.J,
             "force_error_x_N": r.force_error, "axes": [
                 {"axis": a.axis, "observed_energy_min_J": a.observed_min,
                  "controller_port_energy_min_J": a.controller_energy_min,
                  "display_energy_min_J": a.display_energy_min, "chatter": a.chatter}
                 for a in r.axes]} for r in rows]})
        return
    table = Table("K_x [N/m]", "mode", "held", "E_port min [J]", "E_axis min [J]",
                  "W_port min [J]", "W_axis min [J]", r"J_x \[m^2/s]", "force error x [N]",
                  "chatter x [N]", "chatter, other axes", title=f"{name}: the 2 N step on x "
                  f"behind time-domain passivity ({'6-D port' if rows[0].port else 'per axis'})")
    for r in rows:
        if not r.axes:
            table.add_row(f"{r.K:g}", MODES.get(r.mode, str(r.mode)), "no: diverged",
                          *("-",) * 8)
            continue
        low_e = min(r.axes, key=lambda a: a.observed_min)
        low_w = min(r.axes, key=lambda a: a.controller_energy_min)
        other = max(r.axes[1:], key=lambda a: a.chatter)
        table.add_row(f"{r.K:g}", MODES.get(r.mode, str(r.mode)),
                      "yes" if r.held else "no: grows",
                      _number(r.observed_port_min), f"{_number(low_e.observed_min)} "
                      f"({low_e.axis})", _number(r.controller_energy_min),
                      f"{_number(low_w.controller_energy_min)} ({low_w.axis})", _number(r.J),
                      _number(r.force_error), _number(r.axes[0].chatter),
                      f"{_number(other.chatter)} ({other.axis})")
    out.print(table)
