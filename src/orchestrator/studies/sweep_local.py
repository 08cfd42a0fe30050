"""A sweep's local worker processes: forked from the sweeping process, fed beside it, kept
from sweep to sweep, and replaced when one dies."""

from __future__ import annotations

import collections
import contextlib
import functools
import importlib
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from threadpoolctl import threadpool_limits

from ..core.pool import process_pool
from ..errors import FmuError, Interrupted
from .sweep_point import (
    ANALYSIS_MODULE,
    Point,
    PointResult,
    SweepControl,
    SweepJob,
    analyse_point,
)


def run_local(job: SweepJob, points: Sequence[Point], jobs: int,
              results: dict[Point, PointResult], control: SweepControl) -> None:
    """``jobs`` points at a time: jobs - 1 worker processes, and this process runs points too.

    A fresh interpreter would take ~1.5 s to import the stack, ~8 points' work: the workers
    fork from this process instead, and this process computes beside them with two points
    queued per worker so none idles. Each process reuses its FMU instances from point to point
    (fmi2Reset); the workers start with copies of this process's free ones, and stay for the
    next sweep (see ``_local_workers``). Workers forked before python-control was imported
    (a fresh process imports it after the fork, while they compute) only simulate; this
    process analyses their points.
    """
    _LocalSweep(job, points, jobs, results, control).run()


class _LocalSweep:
    """One local sweep's bookkeeping: the points pending, those queued to the workers, those
    simulated while python-control was importing (analysed once it is)."""

    def __init__(self, job: SweepJob, points: Sequence[Point], jobs: int,
                 results: dict[Point, PointResult], control: SweepControl) -> None:
        self.job, self.points, self.jobs, self.results = job, points, jobs, results
        self.control, self.stop, self.stopped = control, control.stop, control.stopped
        self.pending = collections.deque(points)
        self.worker_task = functools.partial(_in_worker, job)
        self.workers = _local_workers(jobs - 1)
        self.queued: dict = {}
        self.unanalysed: list[PointResult] = []
        self.importer: threading.Thread | None = None

    def run(self) -> None:
        try:
            self.top_up()  # (the first sweep forks the workers here, before this one runs a point)
            if ANALYSIS_MODULE not in sys.modules:
                self.import_analysis_while_feeding()
            with threadpool_limits(1):  # again: scipy's BLAS is loaded now
                for result in self.unanalysed:
                    self.deliver(result)
                while self.pending:
                    point = self.pending.popleft()
                    self.deliver(self.job(point, stop=self.stop, stop_reason=self.stopped))
                    self.harvest()
                    self.top_up()
                while self.queued:
                    self.harvest(timeout=0.1)
        except BaseException:
            self.keep_finished()
            raise

    def import_analysis_while_feeding(self) -> None:
        """A fresh process: ~1 s importing python-control, after the fork (the workers need
        none of it), in a thread while this one keeps the workers fed."""
        self.importer = threading.Thread(target=importlib.import_module,
                                         args=(ANALYSIS_MODULE,), daemon=True)
        self.importer.start()
        while self.importer.is_alive() and self.queued:
            self.harvest(timeout=0.05)
            self.top_up()
        self.importer.join()

    def keep_finished(self) -> None:
        """An interrupt, or a bug: no worker is left running a point nobody waits for, and the
        points finished before it are kept (those simulated while python-control was
        importing unanalysed: no J)."""
        finished = [f.result() for f in self.queued if f.done() and f.exception() is None]
        stop_workers(interrupt=True)  # their points stop at the end of a step, files finalized
        for result in [*self.unanalysed, *finished]:
            if result.point not in self.results:
                self.record(result, analyse=self.importer is None or not self.importer.is_alive())

    def record(self, result: PointResult, analyse: bool = True) -> None:
        if analyse:
            analyse_point(result)  # a worker's that only simulated (the others are analysed)
        self.results[result.point] = result
        self.control.done(result)

    def deliver(self, result: PointResult) -> None:
        if self.importer is not None and self.importer.is_alive():
            self.unanalysed.append(result)  # analysed once python-control is imported
        else:
            self.record(result)

    def top_up(self) -> None:
        # Feed the workers while more points remain than wait in their queues: at the end
        # this process keeps as many as they hold, so all finish together.
        jobs, queued, pending = self.jobs, self.queued, self.pending
        while len(queued) < 2 * (jobs - 1) and len(pending) > len(queued) // (jobs - 1):
            point = pending.popleft()
            try:
                queued[self.workers.submit(self.worker_task, point)] = point
            except BrokenProcessPool:  # a worker died before its futures said so
                pending.appendleft(point)
                self.replace_workers()

    def harvest(self, timeout: float | None = 0.0) -> None:
        """Deliver the workers' finished points (waiting up to ``timeout`` for one)."""
        done, _ = wait(self.queued, timeout=timeout, return_when=FIRST_COMPLETED)
        broken = [f for f in done if isinstance(f.exception(), BrokenProcessPool)]
        for future in done:
            if future not in broken:
                del self.queued[future]
                self.deliver(future.result())
        if broken:
            self.replace_workers()
        if self.stop.is_set():
            raise self.stopped()

    def replace_workers(self) -> None:
        """A worker died (an FMU that crashes its process), and every point queued to the
        workers failed with it: each runs again in a process of its own, which names the one
        that kills its process, and new workers take the rest."""
        orphans = sorted(self.queued.values(), key=self.points.index)
        self.queued.clear()
        if self.importer is not None:
            self.importer.join()  # a fork while it holds the import lock would deadlock
        stop_workers()
        for point in orphans:
            if self.stop.is_set():
                raise self.stopped()
            self.deliver(_run_isolated(self.worker_task, point, self.control))
        self.workers = _local_workers(self.jobs - 1)


def _run_isolated(task: Callable[[Point], PointResult], point: Point,
                  control: SweepControl) -> PointResult:
    """``point`` in a process of its own: its result, or the error of a process that died."""
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_isolated, daemon=True,
                            args=(sender, os.getpid(), task, point))
    child.start()
    sender.close()
    try:
        while not receiver.poll(0.1):  # (ready at the result, or at EOF when the child died)
            if control.stop.is_set():
                _interrupt([child])
                raise control.stopped()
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


def _isolated(sender, parent: int, task: Callable[[Point], PointResult], point: Point) -> None:
    _worker_setup(parent)
    sender.send(task(point))
    sender.close()


_workers: tuple[tuple, ProcessPoolExecutor] | None = None


def _local_workers(count: int) -> ProcessPoolExecutor:
    """``count`` worker processes forked from this process, kept from sweep to sweep while
    what they inherited still holds (working directory, environment, import path): a later
    sweep pays no fork and no first-touch copying of the parent's memory (~5 % of a
    16-point sweep), and finds each worker's FMU instances where the last one left them."""
    global _workers
    inherited = (count, os.getcwd(), tuple(sorted(os.environ.items())), tuple(sys.path),
                 ANALYSIS_MODULE in sys.modules)  # workers with the analysis analyse theirs
    # (_broken: set by the executor when a worker died, say killed while idle)
    if _workers is not None and _workers[0] == inherited and not _workers[1]._broken:
        return _workers[1]
    stop_workers()
    process_pool()  # forked with it: what the workers extract goes into its folder
    context = multiprocessing.get_context("fork")
    executor = ProcessPoolExecutor(max_workers=count, mp_context=context,
                                   initializer=_worker_setup, initargs=(os.getpid(),))
    _workers = (inherited, executor)
    return executor


GRACE_S = 120.0  # a hang guard: a worker still running a point this long after SIGTERM is killed


def stop_workers(interrupt: bool = False) -> None:
    """Shut the kept workers down; ``interrupt``: their points stop at the end of a step
    (SIGTERM: each recording is finalized) instead of running to their end, and this returns
    once every worker has exited, so once every recording they started is finalized."""
    global _workers
    if _workers is not None:
        executor = _workers[1]
        processes = list((getattr(executor, "_processes", None) or {}).values())
        if interrupt:
            _interrupt(processes, join=False)
        watchdog = threading.Timer(GRACE_S, _kill, args=(processes,))
        watchdog.daemon = True
        watchdog.start()
        try:
            executor.shutdown(wait=True, cancel_futures=True)
        finally:
            watchdog.cancel()
        _workers = None


def _interrupt(processes: Sequence, join: bool = True) -> None:
    """SIGTERM to each: it ends its point at the end of a step (see ``_worker_setup``); with
    ``join``, wait for each to exit (killed after ``GRACE_S``)."""
    for process in processes:
        with contextlib.suppress(ProcessLookupError, TypeError):  # gone, or not started
            os.kill(process.pid, signal.SIGTERM)
    for process in processes if join else ():
        process.join(GRACE_S)
    if join:
        _kill(processes)


def _kill(processes: Sequence) -> None:
    for process in processes:
        if process.is_alive():
            process.kill()
            process.join()


_worker_stop = threading.Event()
_worker_signal: list[tuple[str, int]] = [("SIGTERM", 143)]  # the signal that stopped it


def _on_signal(signum, frame) -> None:
    _worker_signal[0] = ("SIGINT", 130) if signum == signal.SIGINT else ("SIGTERM", 143)
    _worker_stop.set()


def _worker_setup(parent: int) -> None:
    """One BLAS thread per worker: points run side by side. (Workers end in os._exit,
    multiprocessing's way: no library teardown at exit, see orchestrator.cli, and their pool's
    files are this process's.) Ctrl-C or SIGTERM (from the terminal, or from this process when
    it stops) ends the point running at the end of a step, its recording finalized, as in
    this process; the points after it are not run."""
    _worker_stop.clear()
    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)
    threadpool_limits(1)
    threading.Thread(target=_exit_with, args=(parent,), daemon=True).start()


def _in_worker(job: SweepJob, point: Point) -> PointResult:
    """``job(point)`` in a worker: simulated only (analysed by the sweeping process), and
    stopped at the end of a step by a signal."""
    def stopped() -> Interrupted:
        return Interrupted(*_worker_signal[0])

    if _worker_stop.is_set():
        return PointResult(point, error=f"not run: {stopped()}", error_code=_worker_signal[0][1])
    try:
        return job(point, analyse=None, stop=_worker_stop, stop_reason=stopped)
    except Interrupted as exc:
        return PointResult(point, error=f"not run: {exc}", error_code=exc.exit_code)


def _exit_with(parent: int) -> None:
    """Kept workers outlive a sweep, but not the process they serve: one that ends without
    shutting them down (os._exit, a kill) would leave them waiting on its queue forever,
    holding its stdout open."""
    import time

    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(0)
