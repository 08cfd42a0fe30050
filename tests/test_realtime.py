"""Paced runs (`hapticfmu run --realtime`): the wall clock, the timing record, the signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from hapticfmu.results import read, summarize
from orchestrator.pacing import Pacer


def test_deadlines_are_absolute_a_stall_is_counted_and_caught_up():
    """A 6 ms stall at step 20 of a 1 ms period: the next steps find the loop behind (overruns,
    one run of them), then the loop is back on the original schedule (no drift)."""
    pacer = Pacer(1.0)
    pacer.spin_ns = 0  # the test checks the schedule, not the wake-up's precision
    pacer.begin(1_000_000)
    for k in range(60):
        pacer.wait(k)
        if k == 20:
            time.sleep(0.006)
    stats = pacer.stats()
    assert stats.steps == 60 and stats.overruns >= 5
    assert 5 <= stats.longest_overrun_run <= stats.overruns
    assert stats.lateness_max >= 0.005
    assert stats.sim_seconds == pytest.approx(0.059)
    assert abs(stats.wall_seconds - 0.059) < 0.002  # step 59 started on its own deadline


def test_a_factor_must_be_positive():
    with pytest.raises(ValueError, match="--realtime 0"):
        Pacer(0.0)


def test_a_paced_run_takes_its_time_and_changes_no_value(run_cli, tmp_path):
    paced, fast = tmp_path / "paced.mcap", tmp_path / "fast.mcap"
    proc = run_cli("run", "--realtime", "2", "--stop-time", "0.6", "-o", str(paced))
    assert proc.returncode == 0, proc.stderr
    assert run_cli("run", "--stop-time", "0.6", "-o", str(fast)).returncode == 0
    line = next(line for line in proc.stdout.splitlines() if line.startswith("paced x2:"))
    assert "601 steps" in line and "lateness p50" in line and "overruns" in line
    rec, reference = read(paced), read(fast)
    for key in reference:  # pacing changes when a step runs, never what it computes
        assert np.array_equal(rec[key], reference[key]), key
    timing = rec.metadata["hapticfmu.timing"]
    assert timing["factor"] == "2.0" and timing["steps"] == "601"
    # twice real time: 0.6 s of simulation in 0.3 s of wall clock, step by step
    assert float(timing["wall_seconds"]) == pytest.approx(0.3, abs=0.01)
    wall = rec["timing.wall"]
    assert np.allclose(wall, rec.time / 2, atol=0.01) and np.all(np.diff(wall) > 0)
    lateness = rec["timing.lateness"]
    assert len(lateness) == 601 and np.all(lateness >= 0)
    assert float(timing["lateness_max_s"]) == pytest.approx(lateness.max(), abs=1e-6)
    assert rec.units["timing.lateness"] == "s"


def test_a_bad_factor_is_one_line_naming_it(run_cli, tmp_path):
    proc = run_cli("run", "--realtime", "-3", "--stop-time", "0.1", "-o",
                   str(tmp_path / "x.mcap"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--realtime" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def _start(tmp_path, *args):
    out = tmp_path / "run.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", "--realtime",
                             *args, "-o", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    partial = out.with_name(out.name + ".partial")
    deadline = time.monotonic() + 60
    while not partial.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.0)  # about 1000 steps paced
    return proc, out


@pytest.mark.parametrize("sig, args, code", [
    (signal.SIGINT, [], 0),  # open-ended: Ctrl-C is how it ends
    (signal.SIGTERM, ["--stop-time", "100"], 143),
])
def test_a_stopped_paced_run_leaves_a_finalized_file_with_its_timing(fmus, tmp_path, sig,
                                                                      args, code):
    proc, out = _start(tmp_path, *args)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    assert "paced x1:" in stdout
    info = summarize(out)  # finalized: it has its summary
    rec = read(out)
    name = signal.Signals(sig).name
    assert rec.metadata["hapticfmu.run"]["outcome"] == f"interrupted: {name}"
    timing = rec.metadata["hapticfmu.timing"]
    assert int(timing["steps"]) == len(rec.time) > 300
    assert float(timing["sim_seconds"]) == pytest.approx(rec.time[-1])
    assert {c["topic"] for c in info["channels"]} >= {"/timing", "/plant", "/wall"}
    assert not out.with_name(out.name + ".partial").exists()
