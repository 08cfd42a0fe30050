"""A sweep on a Dask distributed cluster: a running one at a scheduler address, or a
LocalCluster started for the sweep."""

from __future__ import annotations

import importlib
import logging
import time
from collections.abc import Sequence

from threadpoolctl import threadpool_limits

from ..errors import FmuError, ScenarioError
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
        futures = {client.submit(job, p, pure=False): p for p in points}
        results = {}
        remaining = dask_completed(list(futures))
        while not remaining.is_empty():
            if control.stop.is_set():
                client.cancel(list(futures))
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
    importlib.import_module(ANALYSIS_MODULE)  # loads every BLAS the points use, to be limited

    threadpool_limits(1)
