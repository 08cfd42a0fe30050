"""Commands of the analysis: sweeps, stability maps, J tuning, the paper's figures."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer

from ..errors import ScenarioError
from .app import Assignments, Table, app, out, print_json, reported
from .optimize_output import print_curves, weight_option
from .paths import picture_kinds, writable_dir, writable_file
from .progress import shown
from .robust import robust_stability, vary_option


def _grid(spec: str, name: str) -> list[float]:
    from ..studies.sweep import axis_values

    try:
        return [float(v) for v in axis_values(spec)]
    except ValueError as exc:
        raise ScenarioError(f"--{name} {spec}: {exc}") from None


@app.command()
def stability(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (default: paper-typical).")] = None,
    stiffness: Annotated[str, typer.Option(
        "--K", help="Wall stiffness grid START:STOP:COUNT or V1,V2,... [N/m].")] = "1000:8000:36",
    damping: Annotated[str, typer.Option(
        "--B", help="Wall damping values [N s/m].")] = "0,0.5,1",
    assignments: Assignments = None,
    stop_time: Annotated[float, typer.Option("--stop-time", help="Each run [s].")] = 2.0,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=0, help="0: one per core.")] = 0,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG of the map.")] = Path(
        "stability.png"),
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the table as one JSON object instead (the map is still drawn).")] =
        False,
    vary: Annotated[Optional[list[str]], vary_option()] = None,
) -> None:
    """The Z-width map: where the co-simulated wall turns unstable.

    Drawn against the exact discrete-pole boundary and Colgate & Schenkel's passivity
    condition for the wall's velocity (b > KT/2 + |B| for the backward difference, K < 2b/T
    for the sampled velocity), with the DAC's delay and the velocity filter."""
    import os

    from ..studies.measure import loop_params
    from ..studies.stability import plot_map, stability_map
    from ..studies.zwidth import zwidth

    with reported():
        writable_file(output, "-o", picture_kinds())
        name = scenario or "paper-typical"
        if vary:  # the guarantee over the ranges instead (orchestrator.studies.robust)
            return robust_stability(name, assignments or [], vary, _grid(damping, "B"),
                                    as_json)
        base = loop_params(name, assignments or [])
        with shown():
            boundaries = stability_map(name, base, _grid(stiffness, "K"), _grid(damping, "B"),
                                       assignments=assignments or [], stop_time=stop_time,
                                       jobs=jobs or os.cpu_count() or 1)
        z = zwidth(base)
        table = Table("B [N s/m]", "co-sim stable K", "co-sim unstable K", "pole boundary K",
                      "passive below K", title=f"{name}: stability boundary over K")
        for b in boundaries:
            table.add_row(f"{b.B:g}", f"{b.cosim_stable_K:.6g}", f"{b.cosim_unstable_K:.6g}",
                          f"{b.pole_K:.6g}", f"{b.passivity_K:.6g}")
        if as_json:
            print_json({"scenario": name, "T_s": base.T, "delay_samples": base.delay,
                        "map": str(output), "boundaries": [
                            {"B_Ns_per_m": b.B, "cosim_stable_K_N_per_m": b.cosim_stable_K,
                             "cosim_unstable_K_N_per_m": b.cosim_unstable_K,
                             "pole_K_N_per_m": b.pole_K, "passive_below_K_N_per_m":
                             b.passivity_K} for b in boundaries],
                        "velocity": z.velocity, "damping_edge_Ns_per_m": z.edge_B,
                        "passive_closure_B_Ns_per_m": z.closure_B,
                        "zwidth": [{"B_Ns_per_m": r.B, "pole_K_N_per_m": r.pole_K,
                                    "condition_K_N_per_m": r.condition_K,
                                    "passive_below_K_N_per_m": r.passive_K}
                                   for r in z.points]})
        else:
            out.print(table)
            out.print(f"Z-width ({z.velocity}): stable for some K > 0 up to B = "
                      f"{z.edge_B:.6g} N s/m (2m/T = {2 * base.m / base.T:.6g}); largest "
                      f"stable K {max(r.pole_K for r in z.points):.6g} N/m, largest passive K "
                      f"{max(r.passive_K for r in z.points):.6g} N/m; a passive K > 0 up to B = "
                      f"{z.closure_B:.6g} N s/m (exact)", markup=False)
        extras = "".join([f", delay {base.delay} samples" if base.delay else "",
                          f", velocity low-passed at {base.wall_fc:g} Hz" if base.wall_fc else ""])
        plot_map(boundaries, output, f"{name}: Z-width (T = {base.T:g} s, b = {base.b:g}"
                 f"{extras})", backward_difference=base.wall_bd, zwidth=z)
        if not as_json:
            out.print(f"map: {output}")


@app.command()
def optimize(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (default: paper-proposed).")] = None,
    param: Annotated[Optional[str], typer.Option(
        "--param", help="The parameter to tune, COMPONENT.PARAMETER (default: the "
        "controller's Bc).")] = None,
    span: Annotated[tuple[float, float], typer.Option("--range", help="LOW HIGH.")] = (0.0, 10.0),
    points: Annotated[int, typer.Option("--points", min=2, help="Curve points.")] = 11,
    reading: Annotated[str, typer.Option(
        "--reading", help="Yv: 'wall' = s/(Bs+K), or 'paper' = s/(Bc s+Kc) as printed.")] =
        "wall",
    weight: Annotated[Optional[str], typer.Option(
        "--weight", help="w1: 'lowpass:HZ' (first order) or 'band:LOW-HIGH' [Hz], 1 inside "
        "the band and 0 outside (the paper's operator: band:12-25). Default lowpass:60.")] =
        None,
    weight_hz: Annotated[Optional[float], typer.Option(
        "--weight-hz", help="Same as --weight lowpass:HZ (paper: 40-80 Hz).")] = None,
    db_band: Annotated[tuple[float, float], typer.Option(
        "--db-band", help="LOW HIGH [rad/s]: the band of the dB mismatch reading.")] =
        (1.0, 100.0),
    db_grid: Annotated[str, typer.Option(
        "--db-grid", help="The dB mismatch's frequencies: 'log' (spaced evenly in log "
        "frequency, as a Bode plot) or 'linear'.")] = "log",
    cosim: Annotated[bool, typer.Option(
        "--cosim/--no-cosim", help="Also measure J through the FMUs.")] = True,
    assignments: Assignments = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the curve and minima as one JSON object instead.")] = False,
) -> None:
    """The transparency index J as a function of one parameter, and its minimizers.

    From theory (Eq. 12, continuous and exact sampled-data Yt; the mean squared dB mismatch of
    |Yt| and |Yv| over --db-band) and from co-simulation (Eq. 11, F_h = the weight's impulse
    response; with a band weight, the band's Eq. 12 of a pulse response), each minimized with
    scipy, with how deep each minimum is: J_min/J(LOW), and the interval where J stays within
    10 % of J_min."""
    from ..core.roles import Role, component
    from ..runner import prepare
    from ..studies.measure import loop_of
    from ..studies.optimize import index_curves

    with reported():
        name = scenario or "paper-proposed"
        system = prepare(name, assignments or [])
        p = loop_of(system, "optimize")  # a 1-DOF loop the analysis models, or a refusal
        if param is None:
            param = f"{component(system, Role.CONTROLLER, 'optimize')}.Bc"
        if not span[0] < span[1]:
            raise ScenarioError(f"--range {span[0]:g} {span[1]:g}: LOW must be below HIGH")
        if reading not in ("wall", "paper"):
            raise ScenarioError(f"--reading {reading}: expected 'wall' or 'paper'")
        if db_grid not in ("log", "linear"):
            raise ScenarioError(f"--db-grid {db_grid}: expected 'log' or 'linear'")
        w1 = weight_option(weight, weight_hz, p.T)
        if not 0.0 < db_band[0] < db_band[1] <= math.pi / p.T:
            raise ScenarioError(f"--db-band {db_band[0]:g} {db_band[1]:g}: expected 0 < LOW < "
                                f"HIGH <= the Nyquist frequency {math.pi / p.T:.6g} rad/s")
        with shown():
            curves = index_curves(name, param, span, points=points, reading=reading,
                                  weight=w1, cosim=cosim, db_band=db_band, db_spacing=db_grid,
                                  base=assignments or [])
        print_curves(curves, name, param, reading, w1, (db_band, db_grid), cosim, as_json)


@app.command()
def reproduce(
    output: Annotated[Path, typer.Option("-o", "--output", help="Directory to write.")] = Path(
        "reproduce"),
) -> None:
    """The paper's Figs. 9-14 as PNG files and report.md with the numbers behind them."""
    from ..studies.reproduce import reproduce as make

    with reported():
        writable_dir(output, "-o")
        with shown():
            report = make(output)
        out.print(f"report: {report}")




@app.command()
def identify(
    scenario: Annotated[Optional[str], typer.Argument(
        help="A 6-DOF scenario file or built-in name.")] = "paper6-typical",
    axis: Annotated[str, typer.Option(
        "--axis", help="The free axis: x, y, z, rx, ry or rz.")] = "x",
    omega_min: Annotated[float, typer.Option(
        "--omega-min", min=0.0, help="Chirp start [rad/s].")] = 1.0,
    omega_max: Annotated[float, typer.Option(
        "--omega-max", min=0.0, help="Chirp end [rad/s].")] = 60.0,
    duration: Annotated[float, typer.Option(
        "--duration", min=0.1, help="Chirp duration [s] (a 2 s quiet tail follows).")] = 6.0,
    assignments: Assignments = None,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="Write a scenario extending SCENARIO with the identified "
        "nominal values as the DOB's M_n, B_n of this axis.")] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the identified values as one JSON object instead.")] = False,
) -> None:
    """Identify an axis's nominal mass and damping (the paper's Sec. 2 procedure).

    Every other axis is locked by a stiff PD in the loop, the DOB only observes, and a chirp
    excites the free axis through the FMUs; F = M x'' + B x' (+ K x, gravity's stiffness) is
    fitted to the measured frequency response from force to velocity."""
    from hapticfmu.models.axis_names import axis_unit

    from ..studies.identify import identify as run_identify
    from ..studies.identify import write_nominal

    with reported():
        writable_file(output, "-o", (".toml",))
        if omega_max <= omega_min:
            raise typer.BadParameter(f"--omega-max {omega_max} must exceed --omega-min "
                                     f"{omega_min}")
        name = scenario or "paper6-typical"
        with shown():
            result = run_identify(name, axis, omega=(omega_min, omega_max),
                                  duration=duration, base=assignments or [])
        unit = {k: axis_unit(k, axis) for k in ("kg", "N.s/m", "N/m")}
        if output is not None:
            write_nominal(result, name, output)
        if as_json:
            print_json({"scenario": name, "axis": axis, "M": result.M, "B": result.B,
                        "K": result.K, "units": {"M": unit["kg"], "B": unit["N.s/m"],
                                                 "K": unit["N/m"]},
                        "fit_error": result.fit_error, "bins": result.points,
                        "omega_rad_per_s": [omega_min, omega_max],
                        "nominal_scenario": str(output) if output is not None else None})
            return
        out.print(f"axis {axis}: M = {result.M:.6g} {unit['kg']}, B = {result.B:.6g} "
                  f"{unit['N.s/m']} (K = {result.K:.3g} {unit['N/m']}); fit error "
                  f"{result.fit_error:.2e} over {result.points} bins, {omega_min:g}.."
                  f"{omega_max:g} rad/s")
        if output is not None:
            out.print(f"nominal values: {output} (use it as a scenario: hapticfmu run "
                      f"{output})")
