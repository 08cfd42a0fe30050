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
import logging
import math
import multiprocessing
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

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


# The signals the metrics read: a 1-DOF loop's, or the x axis of a 6-DOF one (the paper's step)
_AXES = ("", "_x")
_SIGNALS = ("plant.x", "plant.v", "wall.F", "operator.F")


def metric_signals(system) -> tuple[str, ...]:
    """plant.x, plant.v, wall.F, operator.F, or their ``_x`` names in a 6-DOF system."""
    outputs = {f"{name}.{var.name}" for name, comp in system.components.items()
               for var in comp.model_description.modelVariables if var.causality == "output"}
    for suffix in _AXES:
        names = tuple(signal + suffix for signal in _SIGNALS)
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
    _stop_local_workers()  # theirs live in this pool's folder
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
        return _run_dask(task, scenario, points, base, stop_time, jobs, on_done, scheduler,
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
            _run_local(task, scenario, points, base, stop_time, jobs, on_done, results,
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


def _run_local(task, scenario, points, base, stop_time, jobs, on_done, results,
               stop, stopped) -> None:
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
    own_task = functools.partial(task, stop=stop, stop_reason=stopped)
    workers = [_local_workers(jobs - 1)]
    queued: dict = {}
    unanalysed: list[PointResult] = []
    importer: threading.Thread | None = None

    def record(result: PointResult, analyse: bool = True) -> None:
        if analyse:
            analyse_point(result)  # a worker's that only simulated (the others are analysed)
        results[result.point] = result
        if on_done:
            on_done(result)

    def deliver(result: PointResult) -> None:
        if importer is not None and importer.is_alive():
            unanalysed.append(result)  # analysed once python-control is imported
        else:
            record(result)

    def top_up() -> None:
        # Feed the workers while more points remain than wait in their queues: at the end
        # this process keeps as many as they hold, so all finish together.
        while len(queued) < 2 * (jobs - 1) and len(pending) > len(queued) // (jobs - 1):
            point = pending.popleft()
            try:
                queued[workers[0].submit(worker_task, scenario, base, point, stop_time)] = point
            except BrokenProcessPool:  # a worker died before its futures said so
                pending.appendleft(point)
                replace_workers()

    def harvest(timeout: float | None = 0.0) -> None:
        """Deliver the workers' finished points (waiting up to ``timeout`` for one)."""
        done, _ = wait(queued, timeout=timeout, return_when=FIRST_COMPLETED)
        broken = [f for f in done if isinstance(f.exception(), BrokenProcessPool)]
        for future in done:
            if future not in broken:
                del queued[future]
                deliver(future.result())
        if broken:
            replace_workers()
        if stop.is_set():
            raise stopped()

    def replace_workers() -> None:
        """A worker died (an FMU that crashes its process), and every point queued to the
        workers failed with it: each runs again in a process of its own, which names the one
        that kills its process, and new workers take the rest."""
        orphans = sorted(queued.values(), key=points.index)
        queued.clear()
        if importer is not None:
            importer.join()  # a fork while it holds the import lock would deadlock
        _stop_local_workers()
        for point in orphans:
            if stop.is_set():
                raise stopped()
            deliver(_run_isolated(worker_task, scenario, base, point, stop_time, stop,
                                  stopped))
        workers[0] = _local_workers(jobs - 1)

    try:
        top_up()  # (the first sweep forks the workers here, before this process runs a point)
        if _ANALYSIS not in sys.modules:
            # A fresh process: ~1 s importing python-control, after the fork (the workers
            # need none of it), in a thread while this one keeps the workers fed.
            importer = threading.Thread(target=importlib.import_module,
                                        args=(_ANALYSIS,), daemon=True)
            importer.start()
            while importer.is_alive() and queued:
                harvest(timeout=0.05)
                top_up()
            importer.join()
        with threadpool_limits(1):  # again: scipy's BLAS is loaded now
            for result in unanalysed:
                deliver(result)
            while pending:
                point = pending.popleft()
                deliver(own_task(scenario, base, point, stop_time))
                harvest()
                top_up()
            while queued:
                harvest(timeout=0.1)
    except BaseException:
        # An interrupt, or a bug: no worker is left running a point nobody waits for, and the
        # points finished before it are kept (those simulated while python-control was
        # importing unanalysed: no J)
        finished = [f.result() for f in queued if f.done() and f.exception() is None]
        _stop_local_workers(kill=True)
        for result in [*unanalysed, *finished]:
            if result.point not in results:
                record(result, analyse=importer is None or not importer.is_alive())
        raise


def _run_isolated(task, scenario, base, point, stop_time, stop, stopped) -> PointResult:
    """``point`` in a process of its own: its result, or the error of a process that died."""
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_isolated, daemon=True,
                            args=(sender, os.getpid(), task, scenario, base, point, stop_time))
    child.start()
    sender.close()
    try:
        while not receiver.poll(0.1):  # (ready at the result, or at EOF when the child died)
            if stop.is_set():
                child.kill()
                child.join()
                raise stopped()
        result = receiver.recv()
    except EOFError:
        child.join()
        code = child.exitcode
        how = (f"killed by {signal.Signals(-code).name}" if code is not None and code < 0
               else f"exit code {code}")
        result = PointResult(point, error=f"the process running it died ({how})",
                             error_code=FmuError.exit_code)
    finally:
        receiver.close()
    child.join()
    return result


def _isolated(sender, parent, task, scenario, base, point, stop_time) -> None:
    _worker_setup(parent)
    sender.send(task(scenario, base, point, stop_time))
    sender.close()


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


def _stop_local_workers(kill: bool = False) -> None:
    """Shut the kept workers down; ``kill``: without letting them finish their points."""
    global _workers
    if _workers is not None:
        executor = _workers[1]
        if kill:
            for process in list((getattr(executor, "_processes", None) or {}).values()):
                process.kill()
        executor.shutdown(wait=True, cancel_futures=True)
        _workers = None


def _run_dask(task, scenario, points, base, stop_time, jobs, on_done, scheduler, stop,
              stopped):
    try:
        from distributed import Client, KilledWorker, LocalCluster, as_completed as dask_completed
    except ImportError:
        raise ScenarioError("--executor dask needs dask.distributed: pip install "
                            "'hapticfmu[dask]'") from None
    cluster = None
    try:
        if scheduler:
            _reachable(scheduler)
            client = Client(scheduler, timeout="30s")
        else:
            # (silence_logs: its workers' restarts are Dask's business; its errors still show)
            cluster = LocalCluster(n_workers=max(jobs, 1), threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
    except OSError as exc:
        raise ScenarioError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    try:
        client.run(_one_blas_thread)
        futures = {client.submit(task, scenario, list(base), p, stop_time, pure=False): p
                   for p in points}
        results = {}
        for future in dask_completed(list(futures)):
            point = futures[future]
            try:
                results[point] = future.result()
            except KilledWorker:  # the point killed every worker the scheduler gave it to
                results[point] = PointResult(point, error="the Dask workers running it died",
                                             error_code=FmuError.exit_code)
            if on_done:
                on_done(results[point])
            if stop.is_set():  # seen when a point finishes: the others are cancelled
                client.cancel(list(futures))
                raise stopped()
        return [results[p] for p in points]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _reachable(scheduler: str) -> None:
    """Refuse a malformed or refused address at once (Dask retries a refused connection for
    its whole timeout)."""
    import socket
    from urllib.parse import urlsplit

    where = urlsplit(scheduler)
    try:
        port = where.port
    except ValueError:
        port = None
    if where.scheme not in ("tcp", "tls") or not where.hostname or port is None:
        raise ScenarioError(f"--scheduler {scheduler}: expected tcp://HOST:PORT (or tls://)")
    try:
        socket.create_connection((where.hostname, port), timeout=10).close()
    except OSError as exc:
        raise ScenarioError(f"--scheduler {scheduler}: cannot connect: "
                            f"{exc.strerror or exc}") from None


def _one_blas_thread() -> None:
    import hapticfmu.analysis  # noqa: F401 - loads every BLAS the points use, to be limited

    threadpool_limits(1)


def _worker_setup(parent: int) -> None:
    """One BLAS thread per worker: points run side by side. (Workers end in os._exit,
    multiprocessing's way: no library teardown at exit, see orchestrator.cli, and their pool's
    files are this process's.) Ctrl-C and SIGTERM are this process's to act on: it stops
    the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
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
