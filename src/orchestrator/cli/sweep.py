"""``hapticfmu sweep``: a grid of co-simulations in parallel, their metrics tabulated."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .app import Assignments, Table, app, out, print_json, reported, stop_on_signals
from .paths import writable_dir, writable_file
from .progress import shown


@app.command()
def sweep(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name.")] = None,
    grid: Annotated[list[str], typer.Option(
        "--set-grid", help="An axis: COMPONENT.PARAMETER=START:STOP:COUNT or =V1,V2,... "
        "(repeatable; the grid is their product).")] = ...,  # type: ignore[assignment]
    assignments: Assignments = None,
    stop_time: Annotated[Optional[float], typer.Option(
        "--stop-time", help="Stop time in seconds (default: the scenario's).")] = None,
    jobs: Annotated[int, typer.Option(
        "--jobs", "-j", min=0,
        help="Points computed at a time: this process and JOBS - 1 workers (0: one per "
        "core).")] = 0,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="Also write the table as CSV.")] = None,
    executor: Annotated[str, typer.Option(
        "--executor", help="'processes' (local workers) or 'dask' (a Dask cluster).")] =
        "processes",
    scheduler: Annotated[Optional[str], typer.Option(
        "--scheduler", help="Dask scheduler tcp://HOST:PORT (default: a LocalCluster).")] = None,
    mcap_dir: Annotated[Optional[Path], typer.Option(
        "--mcap-dir", help="Also record every point to DIR/<its assignments>.mcap.")] = None,
    from_state: Annotated[Optional[Path], typer.Option(
        "--from-state", help="Every point continues the run saved in FILE (hapticfmu run "
        "--save-state) instead of running its transient again; the grid and --set may then "
        "set tunable parameters only, and the metrics are of the points after the save.")] =
        None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the table as one JSON object instead (the CSV is still "
        "written).")] = False,
) -> None:
    """Run a grid of co-simulations in parallel and tabulate their metrics.

    Metrics: stable (no divergence, no growing oscillation or runaway velocity),
    force_error_N (the wall's force + F_h at the end), overshoot of x, peak_admittance (peak
    |Yt| of the sampled-data loop, m/(N s)) and J (Eq. 12, Yv = s/(Bs+K), 60 Hz weight)."""
    from ..studies.sweep import SweepJob, first_error, grid_points
    from .sweep_table import SweepTable

    with reported():
        writable_file(output, "-o", what="the table")
        writable_dir(mcap_dir, "--mcap-dir")
        points = grid_points(grid)
        scenario = _check_sweep(scenario, [*(assignments or []), *points[0].assignments],
                                stop_time, from_state)
        done: dict = {}
        csv_table = SweepTable(points, output)
        job = SweepJob(scenario or "paper-proposed", tuple(assignments or ()), stop_time,
                       str(mcap_dir) if mcap_dir is not None else None,
                       str(from_state) if from_state is not None else None)
        try:
            _run_grid(job, points, jobs, (executor, scheduler), done, csv_table)
        except BaseException as exc:
            _report_unfinished(points, done, csv_table, exc, as_json)
            raise
        results = [done[p] for p in points]
        _report_sweep(results, csv_table, as_json)
        failed = first_error(results)
        if failed:
            raise failed


def _check_sweep(scenario, first, stop_time, from_state):
    """The grid's first point prepared (a bad scenario or override is refused before any
    point runs); the scenario, that of the saved run with --from-state and none given."""
    from ..runner import prepare
    from ..studies.sweep import metric_signals

    if from_state is None:
        metric_signals(prepare(scenario, first, stop_time=stop_time))
        return scenario
    from ..run_io.run_state import continued, read

    saved = read(from_state)
    metric_signals(continued(saved, scenario, first, stop_time=stop_time,
                             origin="--set-grid")[0])
    return scenario or saved.manifest["scenario"]["reference"]


def _run_grid(job, points, jobs, executor_and_scheduler, done, csv_table) -> None:
    """Every point run, each one's result in ``done`` and the table as it finishes, a
    progress bar on a terminal's stderr."""
    import os

    from ..studies.progress import task
    from ..studies.sweep import PointResult, run_sweep

    executor, scheduler = executor_and_scheduler
    workers = jobs or os.cpu_count() or 1
    with stop_on_signals() as (stop, reason), shown():
        advance = task(f"{len(points)} co-simulations", len(points))

        def finished(result: PointResult) -> None:
            done[result.point] = result
            csv_table.add(result)
            advance()

        run_sweep(job, points, jobs=min(workers, len(points)), on_done=finished,
                  executor=executor, scheduler=scheduler, stop=stop, stop_reason=reason)


def _report_unfinished(points, done, csv_table, exc: BaseException, as_json: bool) -> None:
    """What finished is kept: the table has every point, those not run say why (with none
    finished, an existing table is left as it was)."""
    from ..studies.sweep import PointResult

    if not done:
        csv_table.abandon()
        return
    from ..studies.sweep_point import analyse_point

    for result in done.values():  # finished before the analysis was loaded
        analyse_point(result)
    why = f"not run: {exc or type(exc).__name__}"
    _report_sweep([done.get(p) or PointResult(p, error=why) for p in points], csv_table,
                  as_json)


def _report_sweep(results, csv_table, as_json: bool = False) -> None:
    """The table on stdout (or one JSON object), the failed points under it, and the CSV in
    place."""
    from ..studies.sweep import rows

    csv_table.finish(results)
    if as_json:
        print_json({"points": len(results), "columns": csv_table.fields,
                    "rows": [{**row, "error": row.get("error", ""), "unsettled": r.unsettled}
                             for row, r in zip(rows(results), results)],
                    "table": str(csv_table.output) if csv_table.output else None})
        return
    columns = csv_table.fields[:-1]  # (the errors are printed under the table)
    table = Table(*columns, title=f"{len(results)} points")
    for row in rows(results):
        table.add_row(*(f"{row[c]:.6g}" if isinstance(row[c], float) else str(row[c])
                        for c in columns))
    out.print(table)
    unsettled = sum(r.unsettled for r in results)
    if unsettled:
        out.print(f"note: overshoot of {unsettled} of {len(results)} points read from an x "
                  "that had not settled (it moved over 2 % in the run's last fifth): a longer "
                  "--stop-time settles it", markup=False)
    not_run: dict[str, int] = {}
    for result in results:
        if result.error.startswith("not run: "):
            not_run[result.error] = not_run.get(result.error, 0) + 1
        elif result.error:
            out.print(f"{', '.join(result.point.assignments)}: {result.error}", markup=False)
    for why, count in not_run.items():
        out.print(f"{count} of {len(results)} points {why}", markup=False)
    if csv_table.output:
        out.print(f"table: {csv_table.output}")
