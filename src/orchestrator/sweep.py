"""Grids of co-simulations, run in worker processes, tabulated by the metrics users compare.

A grid is the Cartesian product of ``NAME=START:STOP:COUNT`` (COUNT values, ends included) and
``NAME=V1,V2,...`` axes over scenario parameters. Each point is one full co-simulation through
the FMUs; the metrics are computed from its recorded signals (and, where the loop is the
paper's linear 1-DOF loop, from the analysis of the same parameters).
"""

from __future__ import annotations

import collections
import functools
import importlib
import itertools
import math
import multiprocessing
import os
import re
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, as_completed, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from .errors import DivergenceError, ScenarioError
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
              stop_time: float | None, mcap_dir: str | None = None,
              analyse: bool | None = True) -> PointResult:
    """One co-simulation and its metrics (runs in a worker process); with ``mcap_dir`` its
    recording too, as ``mcap_dir/<point_file_name(point)>``. ``analyse=False`` leaves the
    linear analysis's metrics to ``analyse_point`` (python-control is not imported); None
    computes them if this process has imported the analysis already."""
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
    _stop_local_workers()  # theirs live in this pool's folder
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
    # One BLAS thread: the analysis's matrices are tiny (two threads made its frequency
    # response 15x slower even alone), and with workers beside this process they would
    # oversubscribe. threadpoolctl limits only the BLAS libraries already loaded.
    if jobs <= 1:
        import hapticfmu.analysis  # noqa: F401 - loads scipy's BLAS, for the limit to see

        with threadpool_limits(1):
            for point in points:
                results[point] = task(scenario, base, point, stop_time)
                if on_done:
                    on_done(results[point])
    else:
        with threadpool_limits(1):
            _run_local(task, scenario, points, base, stop_time, jobs, on_done, results)
    return [results[p] for p in points]


def _run_local(task, scenario, points, base, stop_time, jobs, on_done, results) -> None:
    """``jobs`` points at a time: jobs - 1 worker processes, and this process runs points too.

    A fresh interpreter would take ~1.5 s to import the stack, ~8 points' work: the workers
    fork from this process instead, and this process computes beside them with two points
    queued per worker so none idles. Each process reuses its FMU instances from point to point
    (fmi2Reset); the workers start with copies of this process's free ones, and stay for the
    next sweep (see ``_local_workers``). Workers forked before python-control was imported
    (a fresh process imports it after the fork, while they compute) only simulate; this
    process analyses their points.
    """
    pending = collections.deque(points)
    worker_task = functools.partial(task, analyse=None)
    workers = _local_workers(jobs - 1)
    queued: dict = {}
    unanalysed: list[PointResult] = []

    def record(result: PointResult) -> None:
        analyse_point(result)  # a worker's that only simulated (the others are analysed)
        results[result.point] = result
        if on_done:
            on_done(result)

    def top_up() -> None:
        # Feed the workers while more points remain than wait in their queues: at the end
        # this process keeps as many as they hold, so all finish together.
        while len(queued) < 2 * (jobs - 1) and len(pending) > len(queued) // (jobs - 1):
            point = pending.popleft()
            queued[workers.submit(worker_task, scenario, base, point, stop_time)] = point

    def collect(future) -> PointResult:
        del queued[future]
        return future.result()

    try:
        top_up()  # (the first sweep forks the workers here, before this process runs a point)
        if _ANALYSIS not in sys.modules:
            # A fresh process: ~1 s importing python-control, after the fork (the workers
            # need none of it), in a thread while this one keeps the workers fed.
            importer = threading.Thread(target=importlib.import_module,
                                        args=(_ANALYSIS,), daemon=True)
            importer.start()
            while importer.is_alive() and queued:
                done, _ = wait(queued, timeout=0.05, return_when=FIRST_COMPLETED)
                unanalysed += map(collect, done)
                top_up()
            importer.join()
        with threadpool_limits(1):  # again: scipy's BLAS is loaded now
            for result in unanalysed:
                record(result)
            while pending:
                point = pending.popleft()
                record(task(scenario, base, point, stop_time))
                for future in [f for f in queued if f.done()]:
                    record(collect(future))
                top_up()
            for future in as_completed(list(queued)):
                record(collect(future))
    except BaseException:
        _stop_local_workers()  # a worker that died, or an interrupt: none is left half-busy
        raise


_workers: tuple[tuple, ProcessPoolExecutor] | None = None


def _local_workers(count: int) -> ProcessPoolExecutor:
    """``count`` worker processes forked from this process, kept from sweep to sweep while
    what they inherited still holds (working directory, environment, import path): a later
    sweep pays no fork and no first-touch copying of the parent's memory (~5 % of a
    16-point sweep), and finds each worker's FMU instances where the last one left them."""
    global _workers
    inherited = (count, os.getcwd(), tuple(sorted(os.environ.items())), tuple(sys.path),
                 _ANALYSIS in sys.modules)  # workers with the analysis analyse their points
    # (_broken: set by the executor when a worker died, say killed while idle)
    if _workers is not None and _workers[0] == inherited and not _workers[1]._broken:
        return _workers[1]
    _stop_local_workers()
    _process_pool()  # forked with it: what the workers extract goes into its folder
    context = multiprocessing.get_context("fork")
    executor = ProcessPoolExecutor(max_workers=count, mp_context=context,
                                   initializer=_worker_setup, initargs=(os.getpid(),))
    _workers = (inherited, executor)
    return executor


def _stop_local_workers() -> None:
    global _workers
    if _workers is not None:
        _workers[1].shutdown(wait=True, cancel_futures=True)
        _workers = None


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
    import hapticfmu.analysis  # noqa: F401 - loads every BLAS the points use, to be limited

    threadpool_limits(1)


def _worker_setup(parent: int) -> None:
    """One BLAS thread per worker: points run side by side. (Workers end in os._exit,
    multiprocessing's way: no library teardown at exit, see orchestrator.cli, and their pool's
    files are this process's.)"""
    threadpool_limits(1)
    threading.Thread(target=_exit_with, args=(parent,), daemon=True).start()


def _exit_with(parent: int) -> None:
    """Kept workers outlive a sweep, but not the process they serve: one that ends without
    shutting them down (os._exit, a kill) would leave them waiting on its queue forever,
    holding its stdout open."""
    import time

    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(0)


def rows(results: Sequence[PointResult]) -> Iterator[dict[str, object]]:
    for r in results:
        row: dict[str, object] = dict(r.point.values())
        row.update({m: r.metrics.get(m, math.nan) for m in METRICS})
        if r.error:
            row["error"] = r.error
        yield row
