"""A sweep on a Dask distributed cluster: a running one at a scheduler address, or a
LocalCluster started for the sweep."""

from __future__ import annotations

import importlib
import logging
import time
import uuid
from collections.abc import Sequence

from threadpoolctl import threadpool_limits

from ..errors import FmuError, Interrupted, ScenarioError
from .sweep_point import ANALYSIS_MODULE, Point, PointResult, SweepControl, SweepJob


def run_dask(job: SweepJob, points: Sequence[Point], jobs: int, scheduler: str | None,
             control: SweepControl) -> list[PointResult]:
    try:
        from distributed import Client, KilledWorker, LocalCluster
        from distributed import as_completed as dask_completed
    except ImportError:
        raise ScenarioError("--executor dask needs dask.distributed: pip install "
                            "'hapticfmu[dask]'") from None
    cluster = None
    try:
        if scheduler:
            _reachable(scheduler)
            client = Client(scheduler, timeout="30s")
        else:
            # silence_logs: what goes wrong reaches the user as a point's error or ours; Dask's
            # own lines (workers restarted, heartbeats lost while the cluster closes after an
            # interrupt) would only bury it. No dashboard, and the scheduler's HTTP server
            # (which it starts anyway, on 8787 by default) on a free port: two sweeps at once
            # would otherwise print "Port 8787 is already in use" into the second one's stderr.
            cluster = LocalCluster(n_workers=max(jobs, 1), threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   scheduler_kwargs={"dashboard_address": ":0"},
                                   silence_logs=logging.CRITICAL)
            client = Client(cluster)
    except OSError as exc:
        raise ScenarioError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    try:
        client.run(_one_blas_thread)
        sweep, own = uuid.uuid4().hex, cluster is not None
        futures = {client.submit(_dask_point, job, p, sweep, own, pure=False): p
                   for p in points}
        results = {}
        remaining = dask_completed(list(futures))
        while not remaining.is_empty():
            if control.stop.is_set():
                client.cancel(list(futures))  # (the points not started)
                _stop_running_points(client, sweep, control.stopped())
                raise control.stopped()
            if not remaining.has_ready():
                time.sleep(0.05)
                continue
            for future in remaining.next_batch(block=False):
                point = futures[future]
                try:
                    results[point] = future.result()
                except KilledWorker:  # it killed every worker the scheduler gave it to
                    results[point] = PointResult(
                        point, error="the Dask workers running it died",
                        error_code=FmuError.exit_code)
                control.done(results[point])
        return [results[p] for p in points]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# In a worker: the sweeps told to stop, with the signal that stopped each (name, exit code)
_stopped_sweeps: dict[str, tuple[str, int] | None] = {}


class _SweepStop:
    """A worker's view of its sweep's stop request, set from the sweeping process."""

    def __init__(self, sweep: str) -> None:
        self.sweep = sweep

    def is_set(self) -> bool:
        return self.sweep in _stopped_sweeps


def _dask_point(job: SweepJob, point: Point, sweep: str, own_cluster: bool) -> PointResult:
    """``job(point)`` on a worker, ended at the end of a step when its sweep is stopped (its
    recording finalized), as a local worker's point on a signal. A worker of the sweep's own
    cluster (a restarted one too) will exit without the libraries' teardown."""
    if own_cluster:
        _exit_without_teardown()

    def stopped() -> BaseException:
        why = _stopped_sweeps.get(sweep)
        return Interrupted(*why) if why else KeyboardInterrupt()

    try:
        return job(point, stop=_SweepStop(sweep), stop_reason=stopped)
    except (Interrupted, KeyboardInterrupt) as exc:
        return PointResult(point, error=f"not run: {exc}")


def _stop_sweep(sweep: str, why: tuple[str, int] | None) -> None:
    _stopped_sweeps[sweep] = why


def _stop_running_points(client, sweep: str, reason: BaseException) -> None:
    """Cancelling leaves a point already running to its end (a worker busy with one made
    closing the cluster wait ~4 s, then killed it): each running point is told to stop at
    the end of a step instead."""
    why = (reason.signal_name, reason.exit_code) if isinstance(reason, Interrupted) else None
    try:
        client.run(_stop_sweep, sweep, why)
    except Exception:  # noqa: BLE001 - a worker gone: its point with it
        pass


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


_leaving: list[bool] = []  # in a worker: whether _leave is registered


def _exit_without_teardown() -> None:
    """In the workers of the sweep's own cluster: leave as the command line does, without
    the libraries' teardown (after FMU runs it hung each worker past its 4 s to exit, till
    its nanny killed it: 4.3 s to close a cluster, 0.9 s for one that ran no FMU)."""
    import atexit

    if not _leaving:
        _leaving.append(True)
        atexit.register(_leave)  # run first: the interpreter's teardown after it is skipped


def _leave() -> None:
    import contextlib
    import os
    import sys

    from ..core.pool import close_pool

    close_pool()  # the FMU instances freed, their files removed
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
        sys.stderr.flush()
    os._exit(0)


def _one_blas_thread() -> None:
    importlib.import_module(ANALYSIS_MODULE)  # loads every BLAS the points use, to be limited

    threadpool_limits(1)
