"""Grids of co-simulations, run in worker processes, tabulated by the metrics users compare.

A grid is the Cartesian product of ``NAME=START:STOP:COUNT`` (COUNT values, ends included) and
``NAME=V1,V2,...`` axes over scenario parameters. Each point is one full co-simulation through
the FMUs; the metrics are computed from its recorded signals (and, where the loop is the
paper's linear 1-DOF loop, from the analysis of the same parameters).
"""

from __future__ import annotations

import collections
import functools
import itertools
import math
import multiprocessing
import re
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from .errors import DivergenceError, ScenarioError
from .scenario import parse_value

METRICS = ("stable", "force_error_N", "overshoot", "peak_admittance", "J")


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


def parse_axis(spec: str) -> list[str]:
    """``wall.K=100:2000:20`` or ``wall.B=0,1,2`` -> ["wall.K=100.0", ...]."""
    name, sep, values = spec.partition("=")
    if not sep or "." not in name:
        raise ScenarioError(f"--set-grid {spec}: expected COMPONENT.PARAMETER=START:STOP:COUNT "
                            f"or COMPONENT.PARAMETER=V1,V2,...")
    try:
        if ":" in values:
            start, stop, count = values.split(":")
            grid = np.linspace(float(start), float(stop), int(count)).tolist()
            if int(count) < 1:
                raise ValueError("COUNT must be at least 1")
        else:
            grid = [parse_value(v) for v in values.split(",")]
            grid = [float(v) if not isinstance(v, bool) else v for v in grid]
    except ValueError as exc:
        raise ScenarioError(f"--set-grid {spec}: {exc}") from None
    return [f"{name}={v!r}" for v in grid]


def grid_points(axes: Sequence[str]) -> list[Point]:
    return [Point(tuple(combo)) for combo in itertools.product(*(parse_axis(a) for a in axes))]


def _growing(v: np.ndarray) -> bool:
    """Unstable if the oscillation's envelope grows: the last quarter peaks above the second."""
    n = len(v)
    if n < 16:
        return False
    centred = v - v[-n // 8:].mean()
    second, last = np.abs(centred[n // 4:n // 2]).max(), np.abs(centred[3 * n // 4:]).max()
    return bool(last > second and last > 1e-12)


def run_point(scenario: str, base: Sequence[str], point: Point,
              stop_time: float | None, mcap_dir: str | None = None) -> PointResult:
    """One co-simulation and its metrics (runs in a worker process); with ``mcap_dir`` its
    recording too, as ``mcap_dir/<point_file_name(point)>``."""
    from hapticfmu.analysis import LoopParams, index_frequency_domain, sampled_data_admittance

    from .master import ArrayRecorder, simulate
    from .recorder import all_parameters
    from .runner import prepare

    result = PointResult(point)
    try:
        system = prepare(scenario, [*base, *point.assignments], stop_time=stop_time)
    except ScenarioError as exc:
        result.error = str(exc)
        return result
    rec = ArrayRecorder()
    observers = [rec]
    if mcap_dir is not None:
        from .recorder import McapRecorder

        observers.append(McapRecorder(Path(mcap_dir) / point_file_name(point)))
    try:
        simulate(system, observers, pool=_process_pool())
        diverged = False
    except DivergenceError:
        diverged = True
    y = rec.arrays()
    x, v = y["plant.x"], y["plant.v"]
    metrics = result.metrics
    metrics["stable"] = float(not diverged and not _growing(v))
    metrics["force_error_N"] = float(y["wall.F"][-1] + y["operator.F"][-1]) if not diverged \
        else math.nan
    final = x[-1]
    metrics["overshoot"] = float((x.max() - final) / final) if not diverged and final else math.nan
    try:
        loop = LoopParams.from_parameters(all_parameters(system), system.experiment.step)
        w = np.geomspace(0.1, math.pi / loop.T, 4000)
        metrics["peak_admittance"] = float(np.abs(sampled_data_admittance(loop, w)).max())
        metrics["J"] = index_frequency_domain(loop)
    except (NotImplementedError, ValueError):
        metrics["peak_admittance"] = metrics["J"] = math.nan
    return result


def point_file_name(point: Point) -> str:
    """``wall.K=200.0, controller.Bc=3.0`` -> ``wall.K_200.0-controller.Bc_3.0.mcap``."""
    name = "-".join(a.replace("=", "_") for a in point.assignments)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", name) + ".mcap"


_pool = None


def _process_pool():
    """This process's FMU instances, reused from point to point (fmi2Reset, no extraction)."""
    global _pool
    if _pool is None:
        from .fmu import InstancePool

        _pool = InstancePool()
    return _pool


def _close_process_pool() -> None:
    global _pool
    if _pool is not None:
        _pool.close()
        _pool = None


def run_sweep(scenario: str, points: Sequence[Point], base: Sequence[str] = (),
              stop_time: float | None = None, jobs: int = 1,
              on_done: Callable[[PointResult], None] | None = None,
              executor: str = "processes", scheduler: str | None = None,
              mcap_dir: str | Path | None = None) -> list[PointResult]:
    """Every point; results in grid order. ``mcap_dir``: also record each point to MCAP there
    (on the worker's file system, for a remote Dask cluster).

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
    if executor == "dask":
        return _run_dask(task, scenario, points, base, stop_time, jobs, on_done, scheduler)
    if executor != "processes":
        raise ScenarioError(f"--executor {executor}: expected 'processes' or 'dask'")
    # One BLAS thread: the analysis's matrices are tiny (two threads made each point 25 %
    # slower even alone), and with workers beside this process they would oversubscribe.
    with threadpool_limits(1):
        try:
            if jobs <= 1:
                for point in points:
                    results[point] = task(scenario, base, point, stop_time)
                    if on_done:
                        on_done(results[point])
            else:
                _run_local(task, scenario, points, base, stop_time, jobs, on_done, results)
        finally:
            _close_process_pool()
    return [results[p] for p in points]


def _run_local(task, scenario, points, base, stop_time, jobs, on_done, results) -> None:
    """``jobs`` points at a time: jobs - 1 worker processes, and this process runs points too.

    A fresh interpreter would take ~1.5 s to import the stack, ~8 points' work: the workers
    fork from this process instead, at the start, and this process computes beside them with
    two points queued per worker so none idles. Each process reuses its FMU instances from
    point to point (fmi2Reset).
    """
    # Workers fork from this process before it loads any FMU of this sweep: they start warm
    # (the stack imported, no ~1.5 s start of a fresh interpreter) and hold no instance.
    import hapticfmu.analysis  # noqa: F401 - imported once here, inherited by the workers

    context = multiprocessing.get_context("fork")
    pending = collections.deque(points)

    def record(point: Point, result: PointResult) -> None:
        results[point] = result
        if on_done:
            on_done(result)

    with ProcessPoolExecutor(max_workers=jobs - 1, mp_context=context,
                             initializer=_worker_setup) as pool:
        queued: dict = {}

        def top_up() -> None:
            # Feed the workers while more points remain than wait in their queues: at the end
            # this process keeps as many as they hold, so all finish together.
            while len(queued) < 2 * (jobs - 1) and len(pending) > len(queued) // (jobs - 1):
                point = pending.popleft()
                queued[pool.submit(task, scenario, base, point, stop_time)] = point

        top_up()  # forks the workers, here, before this process runs a point
        while pending:
            point = pending.popleft()
            record(point, task(scenario, base, point, stop_time))
            for done in [f for f in queued if f.done()]:
                record(queued.pop(done), done.result())
            top_up()
        for future in as_completed(list(queued)):
            record(queued.pop(future), future.result())


def _run_dask(task, scenario, points, base, stop_time, jobs, on_done, scheduler):
    try:
        from distributed import Client, LocalCluster, as_completed as dask_completed
    except ImportError:
        raise ScenarioError("--executor dask needs dask.distributed: pip install "
                            "'hapticfmu[dask]'") from None
    cluster = None
    try:
        if scheduler:
            client = Client(scheduler, timeout="30s")
        else:
            cluster = LocalCluster(n_workers=max(jobs, 1), threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
    except OSError as exc:
        raise ScenarioError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    try:
        client.run(_one_blas_thread)
        futures = {client.submit(task, scenario, list(base), p, stop_time, pure=False): p
                   for p in points}
        results = {}
        for future in dask_completed(list(futures)):
            results[futures[future]] = future.result()
            if on_done:
                on_done(results[futures[future]])
        return [results[p] for p in points]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _one_blas_thread() -> None:
    threadpool_limits(1)


def _worker_setup() -> None:
    """One BLAS thread per worker (points run side by side; the analysis's small matrices gain
    nothing from more), and no library teardown at exit (see orchestrator.cli)."""
    import atexit
    import os

    _one_blas_thread()
    atexit.register(os._exit, 0)
    atexit.register(_close_process_pool)  # runs first (atexit is last in, first out)


def rows(results: Sequence[PointResult]) -> Iterator[dict[str, object]]:
    for r in results:
        row: dict[str, object] = dict(r.point.values())
        row.update({m: r.metrics.get(m, math.nan) for m in METRICS})
        if r.error:
            row["error"] = r.error
        yield row
