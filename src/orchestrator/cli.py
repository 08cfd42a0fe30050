"""The ``hapticfmu`` command line.

Errors the user can fix are reported as one line on stderr, naming the culprit, with the exit
codes of :data:`orchestrator.errors.EXIT_CODES`; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.table import Table

from hapticfmu.results.errors import ResultsFileError

from .errors import EXIT_CODES, HapticFmuError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="FMI 2.0 co-simulation of transparency-optimized haptic control (Kim et al.).\n\n"
    "Exit codes: " + "; ".join(f"{code} {text}" for code, text in EXIT_CODES.items()),
)
out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)
_state = {"debug": False}


class Master(str, Enum):
    gauss_seidel = "gauss-seidel"
    jacobi = "jacobi"


@contextlib.contextmanager
def _reported() -> Iterator[None]:
    """Turn our errors into one line on stderr and their exit code."""
    try:
        yield
    except (HapticFmuError, ResultsFileError) as exc:
        if _state["debug"]:
            raise
        err.print(f"hapticfmu: error: {exc}", markup=False)
        raise typer.Exit(getattr(exc, "exit_code", 2)) from None
    except KeyboardInterrupt:
        err.print("hapticfmu: interrupted", markup=False)
        raise typer.Exit(130) from None


@app.callback()
def _options(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
) -> None:
    _state["debug"] = debug


@app.command()
def run(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (see `hapticfmu scenarios`).")] = None,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="MCAP file to write (default: SCENARIO-NAME.mcap).")] = None,
    assignments: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Override a parameter: COMPONENT.PARAMETER=VALUE (repeatable).")] = None,
    stop_time: Annotated[Optional[float], typer.Option(
        "--stop-time", help="Stop time in seconds (default: the scenario's).")] = None,
    master: Annotated[Optional[Master], typer.Option(
        "--master", help="Master algorithm (default: the scenario's).")] = None,
    record: Annotated[Optional[list[str]], typer.Option(
        "--record", help="Record only these outputs: COMPONENT.VARIABLE patterns, comma "
        "separated or repeated, e.g. 'plant.*,wall.F' (default: every output).")] = None,
    record_every: Annotated[int, typer.Option(
        "--record-every", min=1, help="Record every N-th step (the last point always).")] = 1,
    keep_partial: Annotated[bool, typer.Option(
        "--keep-partial/--no-keep-partial",
        help="On failure or interrupt, still replace the output with the finalized file of the "
             "steps completed (else leave an existing output untouched).")] = True,
) -> None:
    """Run a scenario (default: paper-proposed) and record every signal to MCAP."""
    from .recorder import McapRecorder
    from .runner import prepare, run_system

    with _reported():
        system = prepare(scenario, assignments or [], stop_time=stop_time,
                         master=master.value if master else None)
        _warn(system)
        path = output or Path(f"{system.scenario.name}.mcap")
        with _stop_on_signals() as (stop, reason):
            recorder = McapRecorder(path, keep_partial=keep_partial, record=record,
                                    every=record_every)
            result = run_system(system, [recorder], stop=stop, stop_reason=reason)
        exp = system.experiment
        rate = (result.end_time_ns * 1e-9 - exp.start_time) / max(result.loop_seconds, 1e-12)
        out.print(
            f"{system.scenario.name}: {result.steps} steps of {exp.step * 1e3:g} ms "
            f"({exp.master}) in {result.wall_seconds:.2f} s; closed loop "
            f"{result.loop_seconds:.2f} s = {rate:.1f}x real time"
        )
        shown = ("operator.F", "wall.F", "dob.d_hat", "plant.x", "plant.v")
        finals = ", ".join(f"{k} = {result.final[k]:.6g}" for k in shown if k in result.final)
        if finals:
            out.print(f"final: {finals}")
        out.print(f"results: {path}")


@app.command()
def check(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name.")] = None,
    assignments: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Override a parameter: COMPONENT.PARAMETER=VALUE (repeatable).")] = None,
) -> None:
    """Validate a scenario against its FMUs without running it."""
    from .runner import prepare

    with _reported():
        system = prepare(scenario, assignments or [])
        _warn(system)
        exp = system.experiment
        out.print(f"{system.scenario.source}: ok: {len(system.components)} components, "
                  f"{len(system.connections)} connections, {exp.master}, step "
                  f"{exp.step:g} s, {exp.start_time:g} to {exp.stop_time:g} s; "
                  f"evaluation order {' -> '.join(system.evaluation_order)}")


@app.command()
def build(
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="Also copy the FMUs into this directory.")] = None,
) -> None:
    """Build every component FMU (cached: unchanged sources are not rebuilt)."""
    from .build import build_all

    with _reported():
        for key, path in build_all(out_dir=output).items():
            out.print(f"{key:11s} {path}")


@app.command()
def scenarios() -> None:
    """List the built-in scenarios."""
    from .scenario import builtin_names, load_scenario

    with _reported():
        for name in builtin_names():
            out.print(f"{name:16s} {load_scenario(name).spec.description}")


@app.command()
def inspect(
    file: Annotated[Path, typer.Argument(help="An MCAP file written by `hapticfmu run`.")],
) -> None:
    """Show the channels, counts, time range and metadata of a results file."""
    from hapticfmu.results import summarize

    with _reported():
        info = summarize(file)
        span = (info["end_ns"] - info["start_ns"]) * 1e-9
        table = Table("topic", "schema", "messages", "rate [Hz]", title=str(file))
        for ch in info["channels"]:
            rate = f"{(ch['messages'] - 1) / span:.6g}" if span > 0 and ch["messages"] > 1 else "-"
            table.add_row(ch["topic"], ch["schema"], str(ch["messages"]), rate)
        out.print(table)
        run = info["metadata"].get("hapticfmu.run", {})
        if run:
            out.print(f"outcome: {run.get('outcome', '?')}", markup=False)
        out.print(f"time: {info['start_ns'] * 1e-9:g} s to {info['end_ns'] * 1e-9:g} s "
                  f"({span:g} s), {info['messages']} messages")
        for name, data in info["metadata"].items():
            out.print(f"[bold]{name}[/bold]")
            for key, value in data.items():
                out.print(f"  {key} = {value}", markup=False)
        if info["attachments"]:
            out.print("attachments: " + ", ".join(info["attachments"]))


@app.command()
def sweep(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name.")] = None,
    grid: Annotated[list[str], typer.Option(
        "--set-grid", help="An axis: COMPONENT.PARAMETER=START:STOP:COUNT or =V1,V2,... "
        "(repeatable; the grid is their product).")] = ...,  # type: ignore[assignment]
    assignments: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Fixed override for every point: COMPONENT.PARAMETER=VALUE.")] = None,
    stop_time: Annotated[Optional[float], typer.Option(
        "--stop-time", help="Stop time in seconds (default: the scenario's).")] = None,
    jobs: Annotated[int, typer.Option(
        "--jobs", "-j", min=0, help="Worker processes (0: one per core).")] = 0,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="Also write the table as CSV.")] = None,
    executor: Annotated[str, typer.Option(
        "--executor", help="'processes' (local workers) or 'dask' (a Dask cluster).")] =
        "processes",
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", help="Dask scheduler tcp://HOST:PORT (default: a LocalCluster).")] = None,
) -> None:
    """Run a grid of co-simulations in parallel and tabulate their metrics.

    Metrics: stable (no divergence, no growing oscillation), force_error_N (wall.F + F_h at the
    end), overshoot of x, peak_admittance (peak |Yt| of the sampled-data loop, m/(N s)) and J
    (Eq. 12, Yv = s/(Bs+K), 60 Hz weight)."""
    import csv
    import os

    from rich.progress import Progress

    from .runner import prepare
    from .sweep import METRICS, grid_points, rows, run_sweep

    with _reported():
        points = grid_points(grid)
        prepare(scenario, [*(assignments or []), *points[0].assignments], stop_time=stop_time)
        workers = jobs or os.cpu_count() or 1
        with Progress(console=err, transient=True) as progress:
            task = progress.add_task(f"{len(points)} co-simulations", total=len(points))
            results = run_sweep(scenario or "paper-proposed", points, assignments or [],
                                stop_time, min(workers, len(points)),
                                on_done=lambda r: progress.advance(task), executor=executor,
                                scheduler=scheduler)
        table_rows = list(rows(results))
        columns = [*points[0].values(), *METRICS]
        table = Table(*columns, title=f"{len(points)} points")
        for row in table_rows:
            table.add_row(*(f"{row[c]:.6g}" if isinstance(row[c], float) else str(row[c])
                            for c in columns))
        out.print(table)
        if output:
            with open(output, "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=[*columns, "error"], restval="")
                writer.writeheader()
                writer.writerows(table_rows)
            out.print(f"table: {output}")


def _grid(spec: str, name: str) -> list[float]:
    from .sweep import parse_axis

    return [float(a.partition("=")[2]) for a in parse_axis(f"wall.{name}={spec}")]


@app.command()
def stability(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (default: paper-typical).")] = None,
    stiffness: Annotated[str, typer.Option(
        "--K", help="Wall stiffness grid START:STOP:COUNT or V1,V2,... [N/m].")] = "1000:8000:36",
    damping: Annotated[str, typer.Option(
        "--B", help="Wall damping values [N s/m].")] = "0,0.5,1",
    assignments: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Fixed override: COMPONENT.PARAMETER=VALUE.")] = None,
    stop_time: Annotated[float, typer.Option("--stop-time", help="Each run [s].")] = 2.0,
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=0, help="0: one per core.")] = 0,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG of the map.")] = Path(
        "stability.png"),
) -> None:
    """The Z-width map: where the co-simulated wall turns unstable, against the exact
    discrete poles and Colgate & Schenkel's passivity condition b > KT/2 + |B|."""
    import os

    from .measure import loop_params
    from .stability import plot_map, stability_map

    with _reported():
        name = scenario or "paper-typical"
        base = loop_params(name, assignments or [])
        boundaries = stability_map(name, base, _grid(stiffness, "K"), _grid(damping, "B"),
                                   assignments or [], stop_time, jobs or os.cpu_count() or 1)
        table = Table("B [N s/m]", "co-sim stable K", "co-sim unstable K", "pole boundary K",
                      "passive below K", title=f"{name}: stability boundary over K")
        for b in boundaries:
            table.add_row(f"{b.B:g}", f"{b.cosim_stable_K:.6g}", f"{b.cosim_unstable_K:.6g}",
                          f"{b.pole_K:.6g}", f"{b.passivity_K:.6g}")
        out.print(table)
        plot_map(boundaries, output, f"{name}: Z-width (T = {base.T:g} s, b = {base.b:g})")
        out.print(f"map: {output}")


@app.command()
def optimize(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (default: paper-proposed).")] = None,
    param: Annotated[str, typer.Option("--param", help="The parameter to tune.")] =
        "controller.Bc",
    span: Annotated[tuple[float, float], typer.Option("--range", help="LOW HIGH.")] = (0.0, 10.0),
    points: Annotated[int, typer.Option("--points", min=2, help="Curve points.")] = 11,
    reading: Annotated[str, typer.Option(
        "--reading", help="Yv: 'wall' = s/(Bs+K), or 'paper' = s/(Bc s+Kc) as printed.")] =
        "wall",
    weight_hz: Annotated[float, typer.Option(
        "--weight-hz", help="w1: first-order low-pass corner [Hz] (paper: 40-80 Hz).")] = 60.0,
    cosim: Annotated[bool, typer.Option(
        "--cosim/--no-cosim", help="Also measure J (Eq. 11) through the FMUs.")] = True,
    assignments: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Fixed override: COMPONENT.PARAMETER=VALUE.")] = None,
) -> None:
    """J(param) from theory (Eq. 12: continuous and exact sampled-data) and from co-simulation
    (Eq. 11, F_h = the weight's impulse response), and the minimizer of each (scipy)."""
    from .optimize import index_curves

    with _reported():
        curves = index_curves(scenario or "paper-proposed", param, span, points, reading,
                              weight_hz, cosim, assignments or [])
        columns = ["value", "J Eq.12 continuous", "J Eq.12 sampled", "J Eq.11 co-sim",
                   "J Eq.12 on that input"]
        table = Table(param, *columns[1:], title=f"J({param}), Yv reading '{reading}', "
                      f"w1 {weight_hz:g} Hz")
        for row in curves.rows:
            table.add_row(*(f"{row.get(c, float('nan')):.6g}" for c in columns))
        out.print(table)
        for label, (x, j) in curves.minima.items():
            edge = " (an end of the range: no interior minimum)" if x in span or \
                abs(x - span[0]) < 1e-3 * (span[1] - span[0]) or \
                abs(x - span[1]) < 1e-3 * (span[1] - span[0]) else ""
            out.print(f"minimum of {label}: {param} = {x:.6g}, J = {j:.6g}{edge}")


@app.command()
def reproduce(
    output: Annotated[Path, typer.Option("-o", "--output", help="Directory to write.")] = Path(
        "reproduce"),
) -> None:
    """The paper's Figs. 9-14 as PNG files and report.md with the numbers behind them."""
    from .reproduce import reproduce as make

    with _reported():
        out.print(f"report: {make(output)}")


def _warn(system) -> None:
    for warning in system.warnings:
        err.print(f"hapticfmu: warning: {warning}", markup=False)


@contextlib.contextmanager
def _stop_on_signals():
    """SIGINT/SIGTERM ask the run to stop at the end of the current step."""
    import signal
    import threading

    from .errors import Interrupted

    stop = threading.Event()
    received = {"name": "SIGINT", "code": 130}
    codes = {signal.SIGINT: ("SIGINT", 130), signal.SIGTERM: ("SIGTERM", 143)}

    def handler(signum, frame):
        if not stop.is_set():
            received["name"], received["code"] = codes[signum]
            stop.set()

    previous = {sig: signal.signal(sig, handler) for sig in codes}
    try:
        yield stop, lambda: Interrupted(received["name"], received["code"])
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@app.command()
def export(
    file: Annotated[Path, typer.Argument(help="An MCAP file written by `hapticfmu run`.")],
    csv_dir: Annotated[Path, typer.Option("--csv", help="Write one CSV per component here.")],
) -> None:
    """Export a results file as CSV tables (one per component, plus log.csv)."""
    from hapticfmu.results import read
    from hapticfmu.results.export import to_csv

    with _reported():
        for path in to_csv(read(file), csv_dir):
            out.print(str(path))


@app.command()
def plot(
    file: Annotated[Path, typer.Argument(help="An MCAP file written by `hapticfmu run`.")],
    signals: Annotated[Optional[list[str]], typer.Argument(
        help="COMPONENT.VARIABLE patterns (default: plant.x and the forces).")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG to write.")] = Path(
        "plot.png"),
) -> None:
    """Plot recorded signals against time, one axis per unit."""
    from hapticfmu.results import read
    from hapticfmu.results.export import plot as plot_signals
    from hapticfmu.results.export import select

    with _reported():
        rec = read(file)
        patterns = signals or ["plant.x", "operator.F", "wall.F", "zoh.F", "dob.d_hat"]
        if not signals:
            patterns = [p for p in patterns if p in rec]
        keys = select(rec, patterns)
        title = rec.metadata.get("hapticfmu.run", {}).get("scenario", file.stem)
        out.print(str(plot_signals(rec, keys, output, title)))


def main() -> None:
    try:
        app(prog_name="hapticfmu")
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    # pythonfmu 0.7.0's libraries sometimes corrupt the heap in their teardown at process exit
    # (an abort after all work is done: seen here, and PITFALLS.md). Everything of ours is
    # closed by now (results finalized, FMUs freed, recorder waited for), so skip the teardown.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    sys.exit(main())
