"""Sweeps that meet failures: a point whose FMU fails or kills its process, an interrupt, and
what they keep (every other point, a whole table); and sweeps of the 6-DOF loop."""

from __future__ import annotations

import csv
import math
import signal
import subprocess
import sys

import pytest

from hapticfmu.results import summarize
from orchestrator.studies.sweep import SweepJob, first_error, grid_points, run_sweep

from helpers.cli import in_process

# Every test here sweeps in worker processes, or kills or interrupts them
pytestmark = pytest.mark.slow


def _table(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _error_lines(stderr):
    return [line for line in stderr.strip().splitlines() if "warning:" not in line]


def test_a_point_whose_fmu_fails_is_an_error_row_and_the_others_run(fmus, fault_scenario):
    # mode 2: the FMU's do_step raises at fail_time (fmi2Fatal); 5 s is after the stop time
    points = grid_points(["fault.fail_time=0.05,5"])
    failed, fine = run_sweep(SweepJob(str(fault_scenario(2)), stop_time=0.2), points)
    assert "component 'fault'" in failed.error and failed.error_code == 3
    assert math.isnan(failed.metrics.get("stable", math.nan))
    assert not fine.error and fine.metrics["stable"] == 1.0
    error = first_error([failed, fine])
    assert error.exit_code == 3
    assert str(error).startswith("1 of 2 points failed; the first, fault.fail_time=0.05: ")


def test_a_point_that_kills_its_worker_is_named_and_every_other_point_is_kept(
        fmus, fault_scenario, tmp_path):
    """mode 6 kills the process at fail_time. The first two points go to the worker (the
    sweeping process computes the later ones), so the worker dies; the sweep reruns its queued
    points one by one in processes of their own, names the one that dies, and goes on. (The
    command line's function in this process: the worker is forked from it all the same.)"""
    table = tmp_path / "sweep.csv"
    grid = "fault.fail_time=0.05,5,6,7"
    proc = in_process("sweep", str(fault_scenario(6)), "--set-grid", grid, "--stop-time", "0.2",
                   "-j", "2", "-o", str(table))
    assert proc.returncode == 3, proc.stderr
    [line] = _error_lines(proc.stderr)
    assert line == ("hapticfmu: error: 1 of 4 points failed; the first, fault.fail_time=0.05: "
                    "the process running it died (killed by SIGKILL)")
    rows = _table(table)
    assert [float(r["fault.fail_time"]) for r in rows] == [0.05, 5.0, 6.0, 7.0]
    assert rows[0]["error"] == "the process running it died (killed by SIGKILL)"
    # The others never reach fail_time: each is the plain loop, identical to a serial run's
    [serial] = run_sweep(SweepJob(str(fault_scenario(0)), stop_time=0.2),
                         grid_points(["fault.fail_time=5"]))
    for row in rows[1:]:
        assert row["error"] == ""
        assert float(row["force_error_N"]) == serial.metrics["force_error_N"]
        assert float(row["J"]) == serial.metrics["J"]


@pytest.mark.parametrize("executor", ["processes", "dask"])
def test_an_interrupted_sweep_keeps_the_points_it_finished_in_a_whole_table(
        fmus, tmp_path, wait_for, executor):
    table, mcaps = tmp_path / "sweep.csv", tmp_path / "points"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "sweep", "paper-proposed", "--set-grid",
         "wall.K=100:800:8", "--stop-time", "10", "-j", "2", "-o", str(table), "--mcap-dir",
         str(mcaps), "--executor", executor],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    partial = tmp_path / "sweep.csv.partial"
    # a point finished and its result reached the sweeping process: its row is in the table
    assert wait_for(lambda: partial.exists() and len(_table(partial)) >= 1, tmp_path)
    proc.send_signal(signal.SIGTERM)
    # communicate() returns once every process holding the pipes is gone: no worker stays
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 143, stderr
    assert _error_lines(stderr) == ["hapticfmu: error: interrupted by SIGTERM"]
    rows = _table(table)
    assert len(rows) == 8
    finished = [r for r in rows if not r["error"]]
    assert finished and len(finished) < 8
    # every finished point analysed (J), the points not run said once under the table
    assert all(math.isfinite(float(r["J"])) for r in finished), finished
    said = [line for line in stdout.splitlines() if "not run" in line]
    assert said == [f"{8 - len(finished)} of 8 points not run: interrupted by SIGTERM"]
    assert all(r["error"] == "not run: interrupted by SIGTERM" for r in rows if r["error"])
    assert all(float(r["stable"]) == 1.0 and abs(float(r["force_error_N"])) < 1e-9
               for r in finished)  # the DOB's loop holds the full 2 N at 10 s
    assert not list(tmp_path.glob("*.partial"))
    for path in mcaps.iterdir():  # every recording finalized: completed or cut short
        assert path.suffix == ".mcap"
        assert summarize(path)["metadata"]["hapticfmu.run"]["outcome"]


@pytest.mark.parametrize("scenario, force_error", [("paper6-typical", 0.5),
                                                   ("paper6-dob", 0.0)])
def test_a_six_dof_sweep_measures_the_x_axis(fmus, scenario, force_error):
    """At 5 s the x wall holds F_h less what gravity takes (0.5 N) without the DOB, all of it
    with: the same for any wall stiffness. The linear analysis models the 1-DOF loop only."""
    results = run_sweep(SweepJob(scenario, stop_time=5.0), grid_points(["wall.K_x=200,400"]),
                        jobs=2)
    for result in results:
        assert not result.error
        assert result.metrics["stable"] == 1.0
        assert result.metrics["force_error_N"] == pytest.approx(force_error, abs=1e-2)  # settling
        assert math.isnan(result.metrics["J"]) and math.isnan(result.metrics["peak_admittance"])


def test_a_point_that_kills_its_dask_workers_is_named_and_the_others_are_kept(
        fmus, fault_scenario):
    import dask
    import distributed  # noqa: F401 - its defaults loaded first: set() below, undone, would
    # otherwise take away every distributed.* key that importing it inside the block added

    points = grid_points(["fault.fail_time=0.05,5"])
    # the scheduler (in this process) gives up on the point after one dead worker, not
    # Dask's default four: each is a new worker process to start, the outcome the same
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        killer, fine = run_sweep(SweepJob(str(fault_scenario(6)), stop_time=0.2), points,
                                 jobs=2, executor="dask")
    assert killer.error == "the Dask workers running it died" and killer.error_code == 3
    assert not fine.error and fine.metrics["stable"] == 1.0


def test_a_sweep_that_fails_before_any_point_leaves_an_existing_table_alone(fmus, tmp_path):
    table = tmp_path / "sweep.csv"
    table.write_text("an earlier sweep's table\n")
    proc = in_process("sweep", "--set-grid", "wall.K=200,400", "--executor", "bogus", "-o",
                   str(table))
    assert proc.returncode == 2
    assert _error_lines(proc.stderr) == [
        "hapticfmu: error: --executor bogus: expected 'processes' or 'dask'"]
    assert table.read_text() == "an earlier sweep's table\n" and proc.stdout == ""
    assert not list(tmp_path.glob("*.partial"))


def test_an_interrupted_sweep_exits_only_once_its_recordings_are_finalized(
        fmus, tmp_path, wait_for):
    """SIGTERM as soon as a first recording is being written (a .partial in the folder), three
    times: when the command has exited, every recording it started is a finalized .mcap (2
    of 8 tries left a .partial, finalized a moment later by a worker's recording process
    that outlived the command; the test above interrupts a recording sweep once more, later)."""
    for attempt in range(3):
        mcaps = tmp_path / f"points-{attempt}"
        mcaps.mkdir()
        proc = subprocess.Popen(
            [sys.executable, "-m", "orchestrator.cli", "sweep", "paper-proposed",
             "--set-grid", "wall.K=100:800:8", "--stop-time", "10", "-j", "2", "--mcap-dir",
             str(mcaps)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert wait_for(lambda: any(mcaps.glob("*.partial")), mcaps)  # noqa: B023
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=600)
        assert proc.returncode == 143, stderr
        files = sorted(p.name for p in mcaps.iterdir())
        assert files and all(name.endswith(".mcap") for name in files), (attempt, files)
        for path in mcaps.iterdir():
            outcome = summarize(path)["metadata"]["hapticfmu.run"]["outcome"]
            assert outcome in ("completed", "interrupted: SIGTERM"), (attempt, outcome)


def test_a_killed_sweep_leaves_the_points_it_finished_in_the_partial_table(
        fmus, tmp_path, wait_for):
    """SIGKILL gives no chance to write anything: each point is appended to NAME.partial as
    it finishes. The workers see their parent gone and exit."""
    table, mcaps = tmp_path / "sweep.csv", tmp_path / "points"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "sweep", "paper-proposed", "--set-grid",
         "wall.K=100:800:8", "--stop-time", "10", "-j", "2", "-o", str(table), "--mcap-dir",
         str(mcaps)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    partial = tmp_path / "sweep.csv.partial"
    assert wait_for(lambda: partial.exists() and len(_table(partial)) >= 1, tmp_path)
    proc.kill()
    proc.communicate(timeout=600)  # returns once the workers holding its pipes are gone too
    rows = _table(partial)
    assert 1 <= len(rows) < 8 and not table.exists()
    for row in rows:
        assert row["error"] == "" and float(row["stable"]) == 1.0
        assert abs(float(row["force_error_N"])) < 1e-9


@pytest.mark.parametrize("address, message", [
    ("tcp://127.0.0.1:1", "cannot connect: Connection refused"),
    ("127.0.0.1:8786", "expected tcp://HOST:PORT (or tls://)"),
    ("tcp://127.0.0.1", "expected tcp://HOST:PORT (or tls://)"),
])
def test_a_scheduler_address_that_cannot_work_is_refused_at_once(fmus, capsys, address,
                                                                  message):
    """(Dask itself retries a refused connection for its whole timeout, 30 s, and then says
    'Timed out trying to connect'.) The command line's function in this process; the real
    command line's exit code and line are the test below's."""
    from orchestrator.cli.app import run_command

    capsys.readouterr()
    assert run_command(["sweep", "--set-grid", "wall.K=200,400", "--executor", "dask",
                        "--scheduler", address]) == 2
    stderr = capsys.readouterr().err
    assert _error_lines(stderr) == [f"hapticfmu: error: --scheduler {address}: {message}"]


def test_a_refused_scheduler_address_exits_2_from_the_command_line(run_cli):
    proc = run_cli("sweep", "--set-grid", "wall.K=200,400", "--executor", "dask",
                   "--scheduler", "tcp://127.0.0.1:1")
    assert proc.returncode == 2 and proc.stdout == ""
    assert _error_lines(proc.stderr) == [
        "hapticfmu: error: --scheduler tcp://127.0.0.1:1: cannot connect: Connection refused"]
