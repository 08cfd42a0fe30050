"""What sweeps keep in a process between points and between sweeps: FMU instances, reset
rather than re-extracted, and worker processes, forked once and kept while what they inherited
still holds."""

from __future__ import annotations

import multiprocessing
import os
import shutil
from pathlib import Path

import pytest

from orchestrator.core import pool
from orchestrator.studies import sweep, sweep_local
from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

# Every test here forks sweep workers or starts a fresh process
pytestmark = pytest.mark.slow

POINTS = grid_points(["wall.K=300,900", "controller.Bc=0,3"])


@pytest.fixture
def fresh_process_state(fmus):
    sweep.release_instances()
    yield
    sweep.release_instances()


def finals(results):
    return [(r.point, r.metrics["force_error_N"], r.metrics["overshoot"]) for r in results]


def test_a_second_sweep_reuses_every_instance_and_gives_the_same_results(fresh_process_state):
    first = run_sweep(SweepJob("paper-proposed", stop_time=0.5), POINTS)
    made = pool._pool._made
    assert made == 6  # one instance per component, for all four points
    again = run_sweep(SweepJob("paper-proposed", stop_time=0.5), POINTS)
    assert pool._pool._made == made
    assert finals(again) == finals(first)


def test_workers_are_kept_for_the_next_sweep_while_their_environment_holds(
        fresh_process_state, monkeypatch):
    serial = run_sweep(SweepJob("paper-proposed", stop_time=0.5), POINTS)
    first = run_sweep(SweepJob("paper-proposed", stop_time=0.5), POINTS, jobs=2)
    workers = sweep_local._workers[1]
    second = run_sweep(SweepJob("paper-proposed", stop_time=0.5), POINTS, jobs=2)
    assert sweep_local._workers[1] is workers
    monkeypatch.setenv("HAPTICFMU_SWEEP_TEST", "1")  # what a worker inherited changed
    third = run_sweep(SweepJob("paper-proposed", stop_time=0.5), POINTS, jobs=2)
    assert sweep_local._workers[1] is not workers
    assert finals(first) == finals(second) == finals(third) == finals(serial)
    folder = Path(pool._pool._dir.name)
    assert {p.name.split("-")[0] for p in folder.iterdir()} >= {str(os.getpid())}
    sweep.release_instances()
    assert sweep_local._workers is None and not folder.exists()  # the workers' files went too


def test_a_dead_worker_is_replaced_by_the_next_sweep(fresh_process_state):
    import signal

    serial = run_sweep(SweepJob("paper-proposed", stop_time=0.2), POINTS)
    run_sweep(SweepJob("paper-proposed", stop_time=0.2), POINTS, jobs=2)
    workers = sweep_local._workers[1]
    for pid in list(workers._processes):
        os.kill(pid, signal.SIGKILL)
    # the executor's manager thread sees its workers gone, marks the pool broken and ends
    workers._executor_manager_thread.join(600)
    assert workers._broken
    results = run_sweep(SweepJob("paper-proposed", stop_time=0.2), POINTS, jobs=2)
    assert sweep_local._workers[1] is not workers
    assert finals(results) == finals(serial)


def _close_in_child(pool) -> None:
    pool.close()


def test_a_forked_copy_of_the_pool_leaves_the_owners_files(fmus):
    from orchestrator import prepare
    from orchestrator.core.master import simulate
    from orchestrator.core.pool import InstancePool

    pool = InstancePool()
    try:
        system = prepare("paper-proposed", stop_time=0.1)
        before = simulate(system, [], pool=pool).final
        child = multiprocessing.get_context("fork").Process(target=_close_in_child,
                                                             args=(pool,))
        child.start()
        child.join(30)
        assert child.exitcode == 0
        assert Path(pool._dir.name).is_dir()
        assert simulate(system, [], pool=pool).final == before  # its instances still work
        assert pool._made == 6
    finally:
        pool.close()


def test_an_fmu_replaced_at_the_same_path_gets_a_new_instance(fmus, tmp_path):
    from orchestrator import prepare
    from orchestrator.core.master import simulate
    from orchestrator.core.pool import InstancePool

    plant = tmp_path / "plant.fmu"
    shutil.copy2(fmus["plant"], plant)
    pool = InstancePool()
    try:
        def run():
            system = prepare("paper-proposed", stop_time=0.1)
            system.components["plant"] = _with_path(system.components["plant"], plant)
            return simulate(system, [], pool=pool).final

        first = run()
        assert pool._made == 6
        stat = plant.stat()
        os.utime(plant, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))  # "rebuilt"
        assert run() == first
        assert pool._made == 7  # the plant again, from the new file; the rest reused
    finally:
        pool.close()


def _with_path(component, path):
    import dataclasses

    return dataclasses.replace(component, fmu_path=path)


def test_kept_workers_end_with_the_process_that_ended_without_stopping_them(fmus):
    """A program that ends in os._exit skips the executor's shutdown; its workers must not
    stay behind, waiting on its queue forever with its stdout open (run() would wait for
    that stdout to close, to the timeout)."""
    import select
    import subprocess
    import sys

    script = ("import os\n"
              "from orchestrator.core import pool\n"
              "from orchestrator.studies import sweep, sweep_local\n"
              "sweep.run_sweep(sweep.SweepJob('paper-proposed', stop_time=0.1),"
              " sweep.grid_points(['wall.K=300,900']), jobs=2)\n"
              "print(pool._pool._dir.name, *sweep_local._workers[1]._processes,"
              " flush=True)\n"
              "os._exit(0)\n")
    # a hang guard: run() returns once every holder of the stdout has closed it
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600, env=os.environ.copy())
    assert done.returncode == 0, done.stderr
    folder, *pids = done.stdout.split()
    shutil.rmtree(folder)  # what os._exit left behind, by this test's design
    def gone(pid: int) -> bool:  # exited: no process, or a zombie nobody reaps
        try:
            return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"
        except OSError:
            return True

    for pid in map(int, pids if sys.platform.startswith("linux") else []):
        try:  # closing its stdout is the end of its exit: wait for the exit itself
            handle = os.pidfd_open(pid)
        except ProcessLookupError:
            continue  # gone already
        try:
            assert select.select([handle], [], [], 600)[0], f"worker {pid} still runs"
        finally:
            os.close(handle)
        assert gone(pid)


def test_a_fresh_process_sweeps_on_workers_that_never_import_python_control(fmus):
    """In a fresh process the workers fork before python-control is imported (this process
    imports it while they compute, and analyses their points): the same table as serially."""
    import json
    import subprocess
    import sys

    script = ("import json, sys\n"
              "from orchestrator.studies import sweep, sweep_local\n"
              "def imported_control(): return 'control' in sys.modules\n"
              "points = sweep.grid_points(['wall.K=300,900', 'controller.Bc=0,3'])\n"
              "worker = sweep.SweepJob('paper-proposed', stop_time=0.2)(points[0],"
              " analyse=False)\n"
              "alone = 'control' in sys.modules\n"
              "results = sweep.run_sweep(sweep.SweepJob('paper-proposed', stop_time=0.5),"
              " points, jobs=2)\n"
              "in_worker = sweep_local._workers[1].submit(imported_control).result()\n"
              "sweep.release_instances()\n"
              "print(json.dumps([alone or in_worker, worker.metrics,"
              " [r.metrics for r in results]]))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, env=os.environ.copy())
    assert done.returncode == 0, done.stderr
    imported_control, worker_metrics, metrics = json.loads(done.stdout)
    assert not imported_control
    assert set(worker_metrics) == {"stable", "force_error_N", "overshoot"}
    serial = run_sweep(SweepJob("paper-proposed", stop_time=0.5), POINTS)
    assert metrics == [r.metrics for r in serial]
    assert all(set(m) == set(sweep.METRICS) for m in metrics)


def test_a_sweeps_analysis_follows_the_scenarios_master(fmus, tmp_path):
    """peak_admittance is that of the sampled loop as the scenario's master runs it."""
    import math

    import numpy as np

    from hapticfmu.analysis import LoopParams, sampled_data_admittance
    from orchestrator import prepare

    scenario = tmp_path / "typical-jacobi.toml"
    scenario.write_text('extends = "paper-typical"\n[experiment]\nmaster = "jacobi"\n')
    [result] = run_sweep(SweepJob(str(scenario), stop_time=0.2), grid_points(["wall.K=300"]))
    system = prepare(str(scenario), ["wall.K=300"], stop_time=0.2)
    parameters, step = system.parameter_values(), system.experiment.step

    def peak(master):
        loop = LoopParams.from_parameters(parameters, step, master)
        w = np.geomspace(0.1, math.pi / loop.T, 4000)
        return float(np.abs(sampled_data_admittance(loop, w)).max())

    assert abs(peak("jacobi") - peak("gauss-seidel")) > 1e-3 * peak("gauss-seidel")
    assert result.metrics["peak_admittance"] == peak("jacobi")


def _pool_then_os_exit(sender) -> None:
    from orchestrator.core.pool import InstancePool

    pool = InstancePool()
    sender.send(pool._dir.name)
    os._exit(0)  # no cleanup, as a killed process


def test_a_pool_removes_the_folders_of_pools_whose_processes_all_died(fmus, tmp_path,
                                                                     monkeypatch):
    """A process killed, or ended in os._exit, cannot remove its pool's folder: the next pool
    to start (or to close) does, and leaves alone the folder of a pool whose process lives
    (here, this one) and a folder without an owner file."""
    import tempfile

    from orchestrator.core.pool import InstancePool

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_pool_then_os_exit, args=(sender,))
    child.start()
    abandoned = Path(receiver.recv())
    child.join(60)
    assert child.exitcode == 0 and abandoned.is_dir()  # left behind
    unknown = tmp_path / "hapticfmu-pool-made-by-hand"
    unknown.mkdir()
    living = InstancePool()
    try:
        assert not abandoned.exists() and unknown.is_dir()
        other = InstancePool()
        assert Path(living._dir.name).is_dir()  # its owner lives: kept
        other.close()
        assert not Path(other._dir.name).exists() and Path(living._dir.name).is_dir()
    finally:
        living.close()
    assert not Path(living._dir.name).exists() and unknown.is_dir()
