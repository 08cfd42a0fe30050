"""The command line's messages: results that say what happened (an unstable loop, a run's
name, final values), help and usage errors in the conventions' words, and errors that name
what to do. Messages a process does not change run in this process (helpers.cli)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hapticfmu.results import read, summarize

from helpers.cli import in_process


def _one_line(proc, code: int) -> str:
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


# --- results that say what happened -----------------------------------------------------------
def test_an_unstable_loop_is_said_so_and_recorded(fmus, tmp_path):
    out = tmp_path / "stiff.mcap"
    proc = in_process("run", "paper-typical", "--set", "wall.K=8000", "-o", str(out),
                      cwd=tmp_path)
    warning = _one_line(proc, 0)  # the run did what was asked: exit 0, and a warning
    assert warning.startswith("hapticfmu: warning: the loop is unstable: plant.v oscillates "
                              "with a growing amplitude")
    run = summarize(out)["metadata"]["hapticfmu.run"]
    assert run["verdict"].startswith("unstable: plant.v oscillates")
    assert run["changes"] == "wall.K=8000.0"
    stable = in_process("run", "paper-typical", "--stop-time", "1", "-o",
                        str(tmp_path / "s.mcap"), cwd=tmp_path)
    assert stable.returncode == 0 and "verdict: stable" in stable.stdout
    assert summarize(tmp_path / "s.mcap")["metadata"]["hapticfmu.run"]["verdict"] == "stable"


def test_a_scenario_file_without_a_name_names_its_results(fmus, tmp_path):
    scenario = tmp_path / "stiffer.toml"
    scenario.write_text('extends = "paper-proposed"\n[components.wall]\n'
                        "parameters = { K = 400.0 }\n")
    proc = in_process("run", str(scenario), "--stop-time", "0.1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("stiffer:") and (tmp_path / "stiffer.mcap").is_file()
    assert not (tmp_path / "paper-proposed.mcap").exists()
    assert read(tmp_path / "stiffer.mcap").metadata["hapticfmu.run"]["scenario"] == "stiffer"


def test_a_six_dof_run_prints_its_final_values(fmus, tmp_path):
    proc = in_process("run", "paper6-proposed", "--stop-time", "0.1", "-o",
                      str(tmp_path / "r.mcap"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^final: operator\.F_x = 2, wall\.F_x = .*plant\.x_x = ", proc.stdout,
                     re.M)


def test_optimize_refuses_a_six_dof_loop_in_its_own_words(fmus):
    line = _one_line(in_process("optimize", "paper6-proposed", "--no-cosim", "--points", "2"), 2)
    assert line == ("hapticfmu: error: optimize: scenario 'paper6-proposed' is a 6-DOF loop; "
                    "the linear analysis models the 1-DOF loop")
    assert "--set" not in line


# --- plots ------------------------------------------------------------------------------------
def test_plot_draws_a_window_with_its_legend_beside_the_data(fmus, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from hapticfmu.results.export import figure

    out = tmp_path / "r.mcap"
    assert in_process("run", "paper-typical", "--set", "wall.K=300", "--stop-time", "1", "-o",
                      str(out), cwd=tmp_path).returncode == 0
    rec = read(out)
    fig = figure(rec, ["plant.x", "wall.F"], "t", (0.1, 0.4))
    fig.canvas.draw()
    for ax in fig.axes:
        (line, *_) = ax.get_lines()
        assert line.get_xdata().min() >= 0.1 and line.get_xdata().max() <= 0.4
        legend = ax.get_legend().get_window_extent()
        assert legend.x0 >= ax.get_window_extent().x1  # beside the axes, not over the data
    proc = in_process("plot", str(out), "-o", str(tmp_path / "p.png"), "--time", "0.1", "0.4",
                      cwd=tmp_path)
    assert proc.returncode == 0 and (tmp_path / "p.png").is_file(), proc.stderr
    assert rec.metadata["hapticfmu.run"]["changes"] == "wall.K=300.0"  # in the plot's title
    bad = in_process("plot", str(out), "--time", "0.4", "0.1", cwd=tmp_path)
    assert "START must be before END" in _one_line(bad, 2)


# --- a command line that follows the conventions ----------------------------------------------
@pytest.mark.parametrize("command", ["run", "sweep", "stability", "optimize", "identify",
                                     "plot", "export", "export-ssp", "export-fmu", "scenarios"])
def test_help_keeps_units_and_names_every_value(fmus, command):
    text = in_process(command, "--help").stdout
    assert not re.search(r"<[\w\[\], ]+>", text), text  # no "<float>", "<list[str]>", "<bool>"
    if command == "stability":
        assert "Each run [s]." in text
    if command == "identify":
        assert "Chirp start [rad/s]." in text


def test_version(run_cli):
    from importlib.metadata import version

    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"hapticfmu {version('hapticfmu')}"


@pytest.mark.parametrize("args, said", [
    (["run", "--master", "bogus"], "'bogus' is not one of 'gauss-seidel', 'jacobi'"),
    (["export", "x.mcap", "--csv"], "Option '--csv' requires an argument. (see: hapticfmu "
                                    "export --help)"),
    (["bogus"], "No such command 'bogus'."),
])
def test_a_usage_error_is_one_line(fmus, args, said):
    assert said in _one_line(in_process(*args), 2)


@pytest.mark.parametrize("args, said", [
    (["run", "paper-propsed"], "unknown scenario 'paper-propsed' (did you mean "
                               "'paper-proposed'?)"),
    (["run", "--set", "wal.K=3"], "unknown component 'wal' (did you mean 'wall'?)"),
    (["run", "--set", "wall.k=3"], "has no parameter 'k' (did you mean 'K'?)"),
    (["run", "--set", "wall.K=-3"], "parameter 'wall.K' = -3.0 must be at least 0.0"),
])
def test_a_misspelling_gets_a_suggestion_and_limits_read_as_words(fmus, args, said):
    assert said in _one_line(in_process(*args), 2)


def test_a_file_that_is_not_mcap_is_said_so(fmus, tmp_path):
    for content in (b"", b"ex", b"not an mcap file at all"):
        path = tmp_path / "x.mcap"
        path.write_bytes(content)
        for command in ("inspect", "plot"):
            assert _one_line(in_process(command, str(path)), 2) == \
                f"hapticfmu: error: {path}: not an MCAP file"


def test_an_extends_error_names_the_file_that_extends(fmus, tmp_path):
    scenario = tmp_path / "child.toml"
    scenario.write_text('extends = "paper-nope"\n')
    line = _one_line(in_process("check", str(scenario)), 2)
    assert line.startswith(f"hapticfmu: error: {scenario}: extends: unknown scenario "
                           "'paper-nope'")


def test_an_interrupted_runs_outcome_reads_once(fmus):
    from orchestrator.errors import Interrupted, outcome_of

    assert outcome_of(Interrupted("SIGINT", 130)) == "interrupted: SIGINT"


# --- commands that show what a user needs -----------------------------------------------------
@pytest.fixture(scope="module")
def short_run(fmus, tmp_path_factory) -> Path:
    """Ten steps of the default scenario, recorded: what inspect and export read."""
    out = tmp_path_factory.mktemp("short") / "r.mcap"
    assert in_process("run", "--stop-time", "0.01", "-o", str(out),
                      cwd=out.parent).returncode == 0
    return out


def test_inspect_lists_each_channels_fields(short_run):
    text = in_process("inspect", str(short_run)).stdout
    assert re.search(r"/plant .*\bx, v\b", text) and re.search(r"/dob .*\bF, d_hat\b", text)


def test_scenarios_shows_a_builtin_to_copy(fmus, tmp_path):
    from orchestrator.core.scenario import BUILTIN_DIR

    proc = in_process("scenarios", "--show", "paper-typical")
    assert proc.returncode == 0
    assert proc.stdout == (BUILTIN_DIR / "paper-typical.toml").read_text()
    copy = tmp_path / "mine.toml"
    copy.write_text(proc.stdout.replace('name = "paper-typical"', 'name = "mine"'))
    assert in_process("check", str(copy)).returncode == 0


def test_export_promises_log_csv_only_when_there_is_a_log(short_run, tmp_path):
    proc = in_process("export", str(short_run), "--csv", str(tmp_path / "csv"))
    assert proc.returncode == 0
    assert not (tmp_path / "csv" / "log.csv").exists() and "log.csv" not in proc.stdout
    assert "log.csv when the FMUs logged anything" in " ".join(
        in_process("export", "--help").stdout.split())
    assert Path(tmp_path / "csv" / "plant.csv").is_file()
