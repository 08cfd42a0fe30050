"""The command line's stdout: --version without installed metadata, a stdout closed before or
during a command (exit 0, nothing on stderr), and the command list's whole first sentences."""

from __future__ import annotations

import errno
import io
import os
import subprocess
import sys

import pytest


def test_version_needs_no_installed_metadata(monkeypatch, capsys):
    import importlib.metadata

    import hapticfmu
    from orchestrator.cli.app import run_command

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)  # as from an uninstalled checkout
    assert run_command(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"hapticfmu {hapticfmu.__version__}"


@pytest.mark.slow  # the whole command line in a subprocess
@pytest.mark.parametrize("args", [["scenarios"], ["scenarios", "--show", "paper-typical"],
                                  ["--help"]])
def test_a_stdout_closed_before_any_output_exits_quietly_with_0(fmus, args):
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader is gone before the command writes anything
    try:
        proc = subprocess.run([sys.executable, "-m", "orchestrator.cli", *args],
                              stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=1200)
    finally:
        os.close(write_end)
    assert (proc.returncode, proc.stderr) == (0, "")


@pytest.mark.slow  # the whole command line in a subprocess
def test_a_reader_that_stops_after_one_line_leaves_status_0(fmus):
    # hapticfmu scenarios --show paper-typical | head -1
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "scenarios", "--show",
                             "paper-typical"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    assert proc.stdout.readline().startswith(b"#")
    proc.stdout.close()
    assert proc.wait(timeout=1200) == 0
    assert proc.stderr.read() == b""


def test_a_write_to_a_closed_stdout_inside_a_command_exits_0(monkeypatch):
    from orchestrator.cli.app import err, out, run_command

    # rich makes a console quiet for good on a broken pipe, and keeps the text it could not
    # write: both go back as they were after the test (the next command of this process would
    # print that text first)
    for console in (out, err):
        monkeypatch.setattr(console, "quiet", console.quiet)

    read_end, write_end = os.pipe()
    os.close(read_end)

    class Closed(io.TextIOBase):
        def write(self, text):
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

        def fileno(self):
            return write_end

    monkeypatch.setattr(sys, "stdout", Closed())
    try:
        # typer turns the EPIPE into sys.exit(1); the command line makes it a quiet 0
        assert run_command(["scenarios"]) == 0
    finally:
        os.close(write_end)
        for console in (out, err):
            console.print(end="")  # a quiet console drops what it holds


def test_the_command_list_shows_each_first_sentence_whole(run_cli):
    proc = run_cli("--help")
    commands = proc.stdout.split("Commands:")[1]
    listed = " ".join(commands.split())
    assert "reproduce The paper's Figs. 9-14 as PNG files and report.md with the numbers " \
           "behind them." in listed
    assert "identify Identify an axis's nominal mass and damping (the paper's Sec. 2 " \
           "procedure)." in listed
    assert "..." not in commands


def test_first_sentence():
    from orchestrator.cli.app import first_sentence

    assert first_sentence("The paper's Figs. 9-14 as PNG files. More.\n\nBody.") == \
        "The paper's Figs. 9-14 as PNG files."
    assert first_sentence("Kim et al. Then more.") == "Kim et al. Then more."
    assert first_sentence("One line\nwrapped. Two.") == "One line wrapped."
    assert first_sentence("No full stop") == "No full stop"
