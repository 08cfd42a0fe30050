"""Progress on long commands: what is being done, on a terminal's stderr only."""

from __future__ import annotations

import os
import pty
import subprocess
import sys

import pytest

from orchestrator.studies import progress


def test_a_study_says_what_it_does_and_how_far_it_is():
    seen = []
    with progress.shown(lambda *said: seen.append(said)), progress.stage("Fig. 12"):
        assert list(progress.each("points", "ab")) == ["a", "b"]
    assert seen == [("Fig. 12", 0, 0), ("Fig. 12: points", 0, 2), ("Fig. 12: points", 1, 2),
                    ("Fig. 12: points", 2, 2)]


def test_nothing_is_said_where_nobody_shows_it():
    assert list(progress.each("points", range(3))) == [0, 1, 2]
    progress.task("points", 3)()  # a no-op


def _on_a_terminal(*args: str) -> tuple[int, str, str]:
    """The command with a pseudo-terminal as its stderr, read while it runs (a terminal's
    buffer is small): its exit code, stdout and what it drew on the terminal."""
    main, other = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", *args],
                            stdout=subprocess.PIPE, stderr=other,
                            env={**os.environ, "COLUMNS": "120"})
    os.close(other)
    drawn = b""
    while True:
        try:
            chunk = os.read(main, 65536)
        except OSError:  # every writer has closed it: all read
            break
        if not chunk:
            break
        drawn += chunk
    os.close(main)
    stdout = proc.stdout.read() if proc.stdout else b""
    return proc.wait(timeout=1200), stdout.decode(), drawn.decode(errors="replace")


@pytest.mark.slow  # the whole command line on a pty
def test_a_long_command_shows_its_progress_on_a_terminal(fmus):
    # (Eq. 12's points are progress enough)
    code, stdout, drawn = _on_a_terminal("optimize", "--points", "3", "--json", "--no-cosim")
    assert code == 0
    assert "J(controller.Bc): points" in drawn and "3/3" in drawn
    assert stdout.startswith("{")  # the JSON on stdout is untouched


def test_piped_a_long_command_shows_nothing(run_cli, fmus):
    """The command the terminal above shows progress for, on a pipe: one decision (is stderr
    a terminal) gates every stage's drawing, the co-simulated ones' too."""
    proc = run_cli("optimize", "--points", "3", "--json", "--no-cosim")
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.startswith("{")
