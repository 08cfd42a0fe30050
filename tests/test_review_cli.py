"""The command line and the benchmark after the second review: --version without installed
metadata, a closed stdout, whole short help, and the overhead benchmark's refusals."""

from __future__ import annotations

import errno
import importlib.util
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT / "benchmarks" / "master_overhead.py"


def test_version_needs_no_installed_metadata(monkeypatch, capsys):
    import importlib.metadata

    import hapticfmu
    from orchestrator.cli.app import run_command

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)  # as from an uninstalled checkout
    assert run_command(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"hapticfmu {hapticfmu.__version__}"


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
    from orchestrator.cli.app import run_command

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


def _benchmark():
    spec = importlib.util.spec_from_file_location("master_overhead", BENCHMARK)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_overhead_benchmark_refuses_a_multi_rate_scenario(fmus, tmp_path):
    scenario = tmp_path / "mr.toml"
    scenario.write_text('extends = "paper-proposed"\n[components.dob]\nstep = 0.003\n')
    proc = subprocess.run([sys.executable, str(BENCHMARK), str(scenario), "--steps", "10",
                           "--repeat", "1"], capture_output=True, text=True, timeout=1200)
    assert proc.returncode != 0 and proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [
        "master_overhead: scenario 'mr' is multi-rate (dob every 3 steps): the floor steps "
        "every FMU every step, so it would compare unequal work"]


def test_the_overhead_benchmark_runs_the_scenarios_own_step(fmus, tmp_path):
    scenario = tmp_path / "slow.toml"
    scenario.write_text('extends = "paper-typical"\n[experiment]\nstep = 0.002\n'
                        'start_time = 0.5\n')
    system = _benchmark().benchmarked(str(scenario), 50)
    assert system.experiment.stop_time == pytest.approx(0.5 + 50 * 0.002)
    proc = subprocess.run([sys.executable, str(BENCHMARK), str(scenario), "--steps", "50",
                           "--repeat", "1"], capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr
    assert "master / floor" in proc.stdout
