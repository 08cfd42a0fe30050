"""A sweep: every point of a grid, one co-simulation each, run serially, in local worker
processes (sweep_local) or on a Dask cluster (sweep_dask).

The grid is built by :mod:`.sweep_grid`; a point's run and metrics are :mod:`.sweep_point`'s.
"""

from __future__ import annotations

import importlib
import math
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from threadpoolctl import threadpool_limits

from ..core.master import StopRequest
from ..core.pool import close_pool
from ..errors import FmuError, HapticFmuError, ScenarioError
from .sweep_grid import axis_values, grid_points, parse_axis
from .sweep_point import (
    ANALYSIS_MODULE,
    METRICS,
    Point,
    PointResult,
    SweepControl,
    SweepJob,
    metric_signals,
)

__all__ = ["METRICS", "Point", "PointResult", "SweepControl", "SweepJob", "axis_values",
           "first_error", "grid_points", "metric_signals", "parse_axis", "release_instances",
           "rows", "run_sweep"]


def release_instances() -> None:
    """Stop the sweeps' worker processes and free the FMU instances sweeps keep in this
    process (and their extracted files).

    At interpreter exit the files go anyway; a program that ends with ``os._exit`` (the CLI)
    calls this first."""
    from .sweep_local import stop_workers

    stop_workers()  # theirs live in this pool's folder
    close_pool()


def run_sweep(job: SweepJob, points: Sequence[Point], *, jobs: int = 1,
              executor: str = "processes", scheduler: str | None = None,
              on_done: Callable[[PointResult], None] | None = None,
              stop: StopRequest | None = None,
              stop_reason: Callable[[], HapticFmuError] | None = None) -> list[PointResult]:
    """Every point of ``job``; results in grid order.

    Parameters
    ----------
    job : SweepJob
        The scenario, the changes under the grid, the stop time, where to record.
    points : sequence of Point
        The grid (``sweep_grid.grid_points``).
    jobs : int
        Points at a time: this process and ``jobs - 1`` worker processes (serial when 1), or
        the size of a Dask LocalCluster.
    executor : {"processes", "dask"}
        Local worker processes, or Dask.
    scheduler : str, optional
        With Dask: a distributed cluster's scheduler (``tcp://HOST:PORT``; its workers need
        hapticfmu installed and build the FMUs into their own cache); without, a
        LocalCluster of ``jobs`` workers.
    on_done : callable, optional
        Called with each finished point.
    stop : Event-like, optional
        When set, the sweep stops, raising ``stop_reason()``; ``on_done`` has seen every
        finished point.
    stop_reason : callable, optional
        Makes the error a stopped sweep raises (default: KeyboardInterrupt).

    Returns
    -------
    list of PointResult
        A point that is invalid, whose FMU fails or whose worker process dies is a result
        with an ``error`` (see ``first_error``); the others still run.
    """
    _make_mcap_dir(job)
    control = SweepControl(on_done, stop or threading.Event(), stop_reason or KeyboardInterrupt)
    if executor == "dask":
        from .sweep_dask import run_dask

        return run_dask(job, points, jobs, scheduler, control)
    if executor != "processes":
        raise ScenarioError(f"--executor {executor}: expected 'processes' or 'dask'")
    results: dict[Point, PointResult] = {}
    # One BLAS thread: the analysis's matrices are tiny (two threads made its frequency
    # response 15x slower even alone), and with workers beside this process they would
    # oversubscribe. threadpoolctl limits only the BLAS libraries already loaded.
    if jobs <= 1:
        importlib.import_module(ANALYSIS_MODULE)  # loads scipy's BLAS, for the limit to see

        with threadpool_limits(1):
            _run_serial(job, points, results, control)
    else:
        with threadpool_limits(1):
            from .sweep_local import run_local

            run_local(job, points, jobs, results, control)
    return [results[p] for p in points]


def _make_mcap_dir(job: SweepJob) -> None:
    if job.mcap_dir is not None:
        try:
            Path(job.mcap_dir).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ScenarioError(f"--mcap-dir {job.mcap_dir}: cannot create: {exc.strerror}") \
                from None


def _run_serial(job: SweepJob, points: Sequence[Point], results: dict[Point, PointResult],
                control: SweepControl) -> None:
    """Every point in this process, in order, until the control says stop."""
    for point in points:
        if control.stop.is_set():
            raise control.stopped()
        results[point] = job(point, stop=control.stop, stop_reason=control.stopped)
        control.done(results[point])


def first_error(results: Sequence[PointResult]) -> HapticFmuError | None:
    """The error to exit with when points failed: the first failed point's, with the count."""
    failed = [r for r in results if r.error]
    if not failed:
        return None
    first = failed[0]
    error = (ScenarioError if first.error_code == ScenarioError.exit_code else FmuError)(
        f"{len(failed)} of {len(results)} points failed; the first, "
        f"{', '.join(first.point.assignments)}: {first.error}")
    error.exit_code = first.error_code or FmuError.exit_code
    return error


def rows(results: Sequence[PointResult]) -> Iterator[dict[str, object]]:
    for r in results:
        row: dict[str, object] = dict(r.point.values())
        row.update({m: r.metrics.get(m, math.nan) for m in METRICS})
        if r.error:
            row["error"] = r.error
        yield row
