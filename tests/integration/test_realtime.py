"""Paced runs (`hapticfmu run --realtime`): the wall clock, the timing record, the signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from hapticfmu.results import read, summarize
from orchestrator.run_io.pacing import Pacer

from helpers.cli import in_process
from helpers.clocks import VirtualClock


def test_deadlines_are_absolute_a_stall_is_counted_and_caught_up():
    """A 6 ms stall at step 20 of a 1 ms period: steps 21-26 find the loop behind (six
    overruns in one run), then the loop is back on the original schedule: no drift."""
    clock = VirtualClock()
    pacer = Pacer(1.0, clock)
    pacer.begin(1_000_000)
    lateness = []
    for k in range(60):
        assert pacer.wait(k)
        lateness.append(pacer.values[0])
        clock.work(6_000_000 if k == 20 else 50_000)
    stats = pacer.stats()
    assert stats.steps == 60 and stats.overruns == 6 and stats.longest_overrun_run == 6
    assert lateness[21] == pytest.approx(0.005, abs=3e-6)  # 6 ms of work: 5 ms behind
    assert max(lateness[27:]) <= 2e-6  # on its own deadlines again
    assert stats.lateness_max == pytest.approx(lateness[21])
    assert stats.sim_seconds == pytest.approx(0.059)
    assert stats.wall_seconds == pytest.approx(0.059, abs=2e-6)  # step 59 on its deadline


def test_the_lateness_statistics_never_saturate():
    """A loop 14.6 s behind: its percentiles say 14.6 s, not 1 s."""
    clock = VirtualClock()
    pacer = Pacer(1.0, clock)
    pacer.begin(1_000_000)
    for k in range(100):
        assert pacer.wait(k)
        if k == 0:
            clock.work(14_700_000_000)
    stats = pacer.stats()
    assert stats.lateness_max == pytest.approx(14.7 - 0.001, abs=1e-5)
    assert stats.lateness_p50 == pytest.approx(14.7 - 0.05, rel=1e-3)  # 0.1 % bins above 1 s
    assert stats.lateness_p50 <= stats.lateness_p99 <= stats.lateness_max
    assert stats.lateness_p99 == pytest.approx(stats.lateness_max, rel=1e-3)


def test_a_factor_must_be_positive():
    with pytest.raises(ValueError, match="--realtime 0"):
        Pacer(0.0)


def test_a_paced_run_takes_its_time_and_changes_no_value(run_cli, tmp_path):
    paced, fast = tmp_path / "paced.mcap", tmp_path / "fast.mcap"
    proc = run_cli("run", "--realtime", "2", "--stop-time", "0.6", "-o", str(paced))
    assert proc.returncode == 0, proc.stderr
    # (the unpaced reference through the command line in this process; a paced run stays a
    # real process: it takes the process's scheduling policy and freezes its garbage)
    assert in_process("run", "--stop-time", "0.6", "-o", str(fast)).returncode == 0
    line = next(line for line in proc.stdout.splitlines() if line.startswith("paced x2:"))
    assert "601 points" in line and "lateness p50" in line and "overruns" in line
    rec, reference = read(paced), read(fast)
    for key in reference:  # pacing changes when a step runs, never what it computes
        assert np.array_equal(rec[key], reference[key]), key
    timing = rec.metadata["hapticfmu.timing"]
    assert timing["factor"] == "2.0" and timing["steps"] == "601"
    # twice real time: step k's deadline is k h / 2 after the first's, and no step starts
    # before its deadline (how late is the machine's: benchmarks/realtime.py)
    wall, lateness = rec["timing.wall"], rec["timing.lateness"]
    assert len(lateness) == 601 and np.all(lateness >= 0) and np.all(np.diff(wall) > 0)
    assert np.allclose(wall - lateness, rec.time / 2, rtol=0, atol=1e-9)
    assert float(timing["wall_seconds"]) == wall[-1] >= 0.3
    assert float(timing["lateness_max_s"]) == pytest.approx(lateness.max(), abs=1e-6)
    assert rec.units["timing.lateness"] == "s"


def test_a_bad_factor_is_one_line_naming_it(fmus, tmp_path, capsys):
    from orchestrator.cli.app import run_command  # the command line's function, here

    capsys.readouterr()
    assert run_command(["run", "--realtime", "-3", "--stop-time", "0.1", "-o",
                        str(tmp_path / "x.mcap")]) == 2
    stderr = capsys.readouterr().err
    assert "Traceback" not in stderr
    assert "--realtime" in stderr and len(stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def _start(tmp_path, *args):
    out = tmp_path / "run.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", "--realtime",
                             *args, "-o", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    return proc, out


@pytest.mark.slow
@pytest.mark.parametrize("sig, args, code", [
    (signal.SIGINT, [], 0),  # open-ended: Ctrl-C is how it ends
    (signal.SIGTERM, [], 143),  # open-ended or not, SIGTERM is an interruption
    (signal.SIGTERM, ["--stop-time", "100"], 143),
    (signal.SIGINT, ["--stop-time", "100"], 130),
])
def test_a_stopped_paced_run_leaves_a_finalized_file_with_its_timing(
        fmus, tmp_path, recording_under_way, sig, args, code):
    """Paced at five times real time: what a stopped run leaves does not depend on the
    factor, and its first chunk of points is written in ~1 s rather than ~4."""
    proc, out = _start(tmp_path, "5", *args)
    assert recording_under_way(out)  # a first chunk of points written: thousands paced
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == code, stderr
    assert "paced x5:" in stdout
    info = summarize(out)  # finalized: it has its summary
    rec = read(out)
    name = signal.Signals(sig).name
    assert rec.metadata["hapticfmu.run"]["outcome"] == f"interrupted: {name}"
    timing = rec.metadata["hapticfmu.timing"]
    assert int(timing["steps"]) == len(rec.time) > 1000
    assert float(timing["sim_seconds"]) == pytest.approx(rec.time[-1])
    assert {c["topic"] for c in info["channels"]} >= {"/timing", "/plant", "/wall"}
    assert not out.with_name(out.name + ".partial").exists()


def test_a_factor_below_the_bound_is_refused(run_cli, tmp_path):
    proc = run_cli("run", "--realtime", "1e-9", "--stop-time", "1", "-o",
                   str(tmp_path / "x.mcap"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr == ("hapticfmu: error: --realtime 1e-09: the factor must be at least "
                           "0.001 (1 = real time, 0.5 = half speed)\n")
    assert not list(tmp_path.iterdir())
    assert Pacer(0.001).factor == 0.001  # the bound itself is allowed
    with pytest.raises(ValueError, match="at least 0.001"):
        Pacer(0.000999)


def test_a_signal_during_a_long_sleep_ends_the_run_at_once(fmus, tmp_path, wait_for):
    """Steps of 0.1 s at a thousandth of real time: 100 s until the first point's deadline.
    SIGTERM while the loop sleeps towards it ends the run there (a sleep resumed after the
    signal would release that point first, 100 s later)."""
    scenario = tmp_path / "slow.toml"
    scenario.write_text('extends = "paper-proposed"\nname = "slow"\n\n[experiment]\n'
                        "step = 0.1\nstop_time = 10.0\n")
    proc, out = _start(tmp_path, "0.001", str(scenario))
    partial = out.with_name(out.name + ".partial")
    assert wait_for(partial.exists, tmp_path)  # the file is open: the loop starts its wait
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=600)  # a hang guard
    assert proc.returncode == 143, stderr
    rec = read(out)
    assert rec.metadata["hapticfmu.run"]["outcome"] == "interrupted: SIGTERM"
    assert len(rec.time) == 0  # no point was released after the signal
    assert rec.metadata["hapticfmu.timing"]["steps"] == "0"
