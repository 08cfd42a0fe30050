"""Grids of co-simulations, a point's run and its metrics, and the sweep over them (local
worker processes: sweep_local; Dask: sweep_dask).

A grid is the Cartesian product of ``NAME=START:STOP:COUNT`` (COUNT values, ends included) and
``NAME=V1,V2,...`` axes over scenario parameters. Each point is one full co-simulation through
the FMUs; the metrics are computed from its recorded signals (and, where the loop is the
paper's linear 1-DOF loop, from the analysis of the same parameters).
"""

from __future__ import annotations

import functools
import itertools
import math
import re
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from hapticfmu.models.axis_names import one_dof_names

from .errors import DivergenceError, FmuError, HapticFmuError, ScenarioError
from .scenario import parse_value

METRICS = ("stable", "force_error_N", "overshoot", "peak_admittance", "J")
_ANALYSIS = "hapticfmu.analysis"  # python-control: ~1 s to import


@dataclass(frozen=True)
class Point:
    assignments: tuple[str, ...]  # "comp.param=value", the grid's coordinates

    def values(self) -> dict[str, float]:
        return {a.partition("=")[0]: float(parse_value(a.partition("=")[2]))
                for a in self.assignments}


@dataclass
class PointResult:
    point: Point
    metrics: dict[str, float] = field(default_factory=dict)
    error: str = ""
    # What the point's linear analysis reads: (every parameter, step, master algorithm)
    loop: tuple[dict[str, str], float, str] | None = None
    error_code: int = 0  # the CLI's exit code for ``error`` (2 invalid point, 3 FMU failure)


def parse_axis(spec: str) -> list[str]:
    """``wall.K=100:2000:20`` or ``wall.B=0,1,2`` -> ["wall.K=100.0", ...]."""
    name, sep, values = spec.partition("=")
    if not sep or "." not in name:
        raise ScenarioError(f"--set-grid {spec}: expected COMPONENT.PARAMETER=START:STOP:COUNT "
                            f"or COMPONENT.PARAMETER=V1,V2,...")
    try:
        return [f"{name}={v!r}" for v in axis_values(values)]
    except ValueError as exc:
        raise ScenarioError(f"--set-grid {spec}: {exc}") from None


def axis_values(values: str) -> list[float | bool]:
    """``100:2000:20`` (COUNT values, ends included) or ``0,1,2``; ValueError says why not."""
    if ":" not in values:
        grid = [parse_value(v) for v in values.split(",")]
        return [float(v) if not isinstance(v, bool) else v for v in grid]
    parts = values.split(":")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise ValueError("expected START:STOP:COUNT, two numbers and an integer") from None
    if count < 1:
        raise ValueError("COUNT must be at least 1")
    return np.linspace(start, stop, count).tolist()


def grid_points(axes: Sequence[str]) -> list[Point]:
    return [Point(tuple(combo)) for combo in itertools.product(*(parse_axis(a) for a in axes))]


def _growing(v: np.ndarray) -> bool:
    """Unstable if the velocity's oscillation grows without levelling off, or it runs away
    without oscillating.

    Oscillation: the largest swing between successive extrema (peak to trough, whatever the
    mean: windows of whole half-periods, not phase-dependent maxima) in each of the last three
    quarters, A, B, C. Growing if C > B and the growth does not level off, ln(C/B) at least
    half of ln(B/A): exponential growth keeps its rate, a resonance building up to its steady
    amplitude slows down. Running away: over the last quarter |v| rises ever faster, above
    anything before it (a first-order approach to a constant decelerates).
    """
    n = len(v)
    if n < 16:
        return False
    scale = np.abs(v).max()
    if not scale > 1e-12:
        return False
    d = np.diff(v)
    turns = np.flatnonzero(d[1:] * d[:-1] < 0) + 1  # the samples where v turns
    swings, ends = np.abs(np.diff(v[turns])), turns[1:]
    quarters = [swings[(ends >= k * n // 4) & (ends < (k + 1) * n // 4)] for k in (1, 2, 3)]
    if all(len(q) for q in quarters):
        a, b, c = (q.max() + 1e-12 * scale for q in quarters)
        if c > b * (1 + 1e-6) and math.log(c / b) >= 0.5 * math.log(b / a):
            return True
    tail = np.abs(v[3 * n // 4:])
    rise = np.diff(tail)
    return bool(tail[-1] > np.abs(v[:3 * n // 4]).max() and (rise > 0).all()
                and (np.diff(rise) > 0).all())


_SIGNALS = ("plant.x", "plant.v", "wall.F", "operator.F")  # what the metrics read


def metric_signals(system) -> tuple[str, ...]:
    """plant.x, plant.v, wall.F, operator.F, or their ``_x`` names in a 6-DOF system."""
    outputs = {f"{name}.{var.name}" for name, comp in system.components.items()
               for var in comp.model_description.modelVariables if var.causality == "output"}
    for names in zip(*map(one_dof_names, _SIGNALS)):
        if outputs.issuperset(names):
            return names
    raise ScenarioError(f"scenario '{system.scenario.name}': a sweep's metrics read the outputs "
                        f"{', '.join(_SIGNALS)} (or their x axis, plant.x_x, ...), and it has "
                        f"not all of them")


def run_point(scenario: str, base: Sequence[str], point: Point,
              stop_time: float | None, mcap_dir: str | None = None,
              analyse: bool | None = True, stop=None, stop_reason=None) -> PointResult:
    """One co-simulation and its metrics (runs in a worker process); with ``mcap_dir`` its
    recording too, as ``mcap_dir/<point_file_name(point)>``. ``analyse=False`` leaves the
    linear analysis's metrics to ``analyse_point`` (python-control is not imported); None
    computes them if this process has imported the analysis already. ``stop``: as in
    ``master.simulate`` (the point's run raises ``stop_reason()``)."""
    from .master import ArrayRecorder, simulate
    from .recorder import all_parameters
    from .runner import prepare

    result = PointResult(point)
    try:
        system = prepare(scenario, [*base, *point.assignments], stop_time=stop_time)
        x_name, v_name, wall_name, operator_name = metric_signals(system)
    except ScenarioError as exc:
        result.error, result.error_code = str(exc), exc.exit_code
        return result
    rec = ArrayRecorder()
    observers = [rec]
    if mcap_dir is not None:
        from .recorder import McapRecorder

        observers.append(McapRecorder(Path(mcap_dir) / point_file_name(point)))
    try:
        simulate(system, observers, pool=_process_pool(), stop=stop, stop_reason=stop_reason)
        diverged = False
    except DivergenceError:
        diverged = True
    except FmuError as exc:  # this point's: the sweep goes on
        result.error, result.error_code = str(exc), exc.exit_code
        return result
    y = rec.arrays()
    x, v = y[x_name], y[v_name]
    metrics = result.metrics
    metrics["stable"] = float(not diverged and not _growing(v))
    metrics["force_error_N"] = metrics["overshoot"] = math.nan
    if not diverged:
        metrics["force_error_N"] = float(y[wall_name][-1] + y[operator_name][-1])
        if x[-1]:
            metrics["overshoot"] = float((x.max() - x[-1]) / x[-1])
    if x_name != "plant.x":  # 6-DOF: the linear analysis models the 1-DOF loop only
        metrics["peak_admittance"] = metrics["J"] = math.nan
        return result
    exp = system.experiment
    result.loop = (all_parameters(system), exp.step, exp.master)
    if analyse or (analyse is None and _ANALYSIS in sys.modules):
        analyse_point(result)
    return result


def analyse_point(result: PointResult) -> None:
    """peak_admittance and J of the point's sampled-data loop (NaN where the linear analysis
    does not model the point)."""
    from hapticfmu.analysis import LoopParams, index_frequency_domain, sampled_data_admittance

    if result.loop is None or "J" in result.metrics:
        return  # a scenario error, or analysed already
    parameters, step, master = result.loop
    metrics = result.metrics
    try:
        loop = LoopParams.from_parameters(parameters, step, master)
        w = np.geomspace(0.1, math.pi / loop.T, 4000)
        metrics["peak_admittance"] = float(np.abs(sampled_data_admittance(loop, w)).max())
        metrics["J"] = index_frequency_domain(loop)
    except (NotImplementedError, ValueError):
        metrics["peak_admittance"] = metrics["J"] = math.nan


def point_file_name(point: Point) -> str:
    """``wall.K=200.0, controller.Bc=3.0`` -> ``wall.K_200.0-controller.Bc_3.0.mcap``."""
    name = "-".join(a.replace("=", "_") for a in point.assignments)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", name) + ".mcap"


_pool = None


def _process_pool():
    """This process's FMU instances, reused from point to point and from sweep to sweep
    (fmi2Reset: no extraction, no instantiation); workers forked from this process inherit
    the free ones."""
    global _pool
    if _pool is None:
        from .fmu import InstancePool

        _pool = InstancePool()
    return _pool


def release_instances() -> None:
    """Stop the sweeps' worker processes and free the FMU instances sweeps keep in this
    process (and their extracted files).

    At interpreter exit the files go anyway; a program that ends with ``os._exit`` (the CLI)
    calls this first."""
    global _pool
    from .sweep_local import stop_workers

    stop_workers()  # theirs live in this pool's folder
    if _pool is not None:
        _pool.close()
        _pool = None


def run_sweep(scenario: str, points: Sequence[Point], base: Sequence[str] = (),
              stop_time: float | None = None, jobs: int = 1,
              on_done: Callable[[PointResult], None] | None = None,
              executor: str = "processes", scheduler: str | None = None,
              mcap_dir: str | Path | None = None, stop=None,
              stop_reason: Callable[[], HapticFmuError] | None = None) -> list[PointResult]:
    """Every point; results in grid order. ``mcap_dir``: also record each point to MCAP there
    (on the worker's file system, for a remote Dask cluster).

    A point that is invalid, whose FMU fails or whose worker process dies is a result with an
    ``error`` (see ``first_error``); the others still run. When ``stop`` is set (an Event)
    the sweep stops, raising ``stop_reason()``: ``on_done`` has seen every finished point.

    ``executor``: "processes" (``jobs`` points at a time: this process and jobs - 1 worker
    processes; serial when jobs is 1) or
    "dask": a Dask distributed cluster at ``scheduler`` (tcp://HOST:PORT; its workers need
    hapticfmu installed and build the FMUs into their own cache), or a LocalCluster of
    ``jobs`` worker processes when no scheduler is given.
    """
    results: dict[Point, PointResult] = {}
    if mcap_dir is not None:
        try:
            Path(mcap_dir).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ScenarioError(f"--mcap-dir {mcap_dir}: cannot create: {exc.strerror}") \
                from None
        mcap_dir = str(mcap_dir)
    task = functools.partial(run_point, mcap_dir=mcap_dir)
    stop = stop or threading.Event()
    stopped = stop_reason or KeyboardInterrupt
    if executor == "dask":
        from .sweep_dask import run_dask

        return run_dask(task, scenario, points, base, stop_time, jobs, on_done, scheduler,
                        stop, stopped)
    if executor != "processes":
        raise ScenarioError(f"--executor {executor}: expected 'processes' or 'dask'")
    # One BLAS thread: the analysis's matrices are tiny (two threads made its frequency
    # response 15x slower even alone), and with workers beside this process they would
    # oversubscribe. threadpoolctl limits only the BLAS libraries already loaded.
    if jobs <= 1:
        import hapticfmu.analysis  # noqa: F401 - loads scipy's BLAS, for the limit to see

        with threadpool_limits(1):
            for point in points:
                if stop.is_set():
                    raise stopped()
                results[point] = task(scenario, base, point, stop_time, stop=stop,
                                      stop_reason=stopped)
                if on_done:
                    on_done(results[point])
    else:
        with threadpool_limits(1):
            from .sweep_local import run_local

            run_local(task, scenario, points, base, stop_time, jobs, on_done, results,
                      stop, stopped)
    return [results[p] for p in points]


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
