"""One summary grammar: every run ends with its steps (its metadata's count), a ``verdict:``
line on stdout and its ``results:`` line, whatever stopped it; warnings and errors on
stderr."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import pytest

from hapticfmu.results import read, summarize

from helpers.cli import in_process

STEPS = re.compile(r"^(\S+): (\d+) steps of 1 ms \(gauss-seidel\) in [\d.]+ s(.*)$")


def _summary(stdout: str, out) -> tuple[int, str, str]:
    """The steps, the rest of the first line and the verdict, the last line checked."""
    lines = stdout.strip().splitlines()
    first = STEPS.match(lines[0])
    assert first, stdout
    verdicts = [line for line in lines if line.startswith("verdict: ")]
    assert len(verdicts) == 1, stdout
    assert lines[-1] == f"results: {out}", stdout
    steps = int(first.group(2))
    assert summarize(out)["metadata"]["hapticfmu.run"]["steps_completed"] == str(steps)
    return steps, first.group(3), verdicts[0]


def test_a_completed_run(fmus, tmp_path):
    out = tmp_path / "a.mcap"
    proc = in_process("run", "paper-typical", "--stop-time", "0.3", "-o", str(out), cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    steps, rest, verdict = _summary(proc.stdout, out)
    assert steps == 300 and rest.startswith("; closed loop") and verdict == "verdict: stable"


def test_an_unstable_run_that_did_not_diverge_says_so_on_stdout_too(fmus, tmp_path):
    out = tmp_path / "b.mcap"
    proc = in_process("run", "paper-coupling", "--set", "wall.K=4451", "--stop-time", "2", "-o",
                      str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    steps, _, verdict = _summary(proc.stdout, out)
    assert steps == 2000 and verdict.startswith("verdict: unstable by the linear model")
    assert proc.stderr.startswith("hapticfmu: warning: the loop is unstable by the linear")


def test_a_diverged_run_says_its_steps_verdict_and_file(run_cli, tmp_path):
    # through the real entry point: exit status 4 is the process's (os._exit)
    out = tmp_path / "c.mcap"
    proc = run_cli("run", "paper-typical", "--set", "wall.K=20000", "-o", str(out))
    assert proc.returncode == 4, proc.stderr
    steps, rest, verdict = _summary(proc.stdout, out)
    assert steps == 2400 and rest == ", to t = 2.4 s; diverged"
    assert verdict.startswith("verdict: unstable: diverged: component 'wall': output 'F'")
    assert proc.stderr.splitlines() == [
        "hapticfmu: error: component 'wall': output 'F' = -1.0475e+06 exceeds the divergence "
        "bound 1e+06 at t = 2.401 s"]


@pytest.mark.parametrize("sig, code, args", [(signal.SIGTERM, 143, ["--stop-time", "100"]),
                                             (signal.SIGINT, 0, ["--realtime"])])
def test_an_interrupted_run_says_its_steps_verdict_and_file(fmus, tmp_path, recording_under_way,
                                                           sig, code, args):
    out = tmp_path / "d.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", *args, "-o",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=os.environ.copy())
    assert recording_under_way(out)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == code, stderr
    steps, rest, verdict = _summary(stdout, out)
    name = signal.Signals(sig).name
    assert rest == f", to t = {steps * 1e-3:g} s; stopped by {name}"
    assert verdict == "verdict: not judged: the run did not complete"
    assert len(read(out).time) == steps + 1  # points t_0 .. t_steps
