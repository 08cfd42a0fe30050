"""The CLI as users call it: exit codes, one-line errors naming the culprit, no tracebacks."""

from __future__ import annotations

import pytest

from hapticfmu.results import read

from helpers import cli


@pytest.fixture
def in_process(fmus, tmp_path):
    """``hapticfmu`` in this process (tests/helpers/cli.py): what a command writes, prints and
    exits with; the default output's place, the listing and an unknown scenario's one-line
    error keep the real entry point."""
    return lambda *args: cli.in_process(*args, cwd=tmp_path)


def test_run_default_scenario_writes_mcap(run_cli, tmp_path):
    proc = run_cli("run", "--stop-time", "0.5", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "paper-proposed" in proc.stdout
    rec = read(tmp_path / "paper-proposed.mcap")
    assert len(rec.time) == 501
    assert rec.metadata["hapticfmu.parameters"]["controller.Bc"] == "3.0"


def test_run_with_set_and_master(in_process, tmp_path):
    out = tmp_path / "k500.mcap"
    proc = in_process("run", "paper-typical", "-o", str(out), "--set", "wall.K=500",
                   "--set", "plant.load=0", "--master", "jacobi", "--stop-time", "0.2")
    assert proc.returncode == 0, proc.stderr
    rec = read(out)
    assert rec.metadata["hapticfmu.parameters"]["wall.K"] == "500.0"
    assert rec.metadata["hapticfmu.run"]["master"] == "jacobi"


def test_scenarios_lists_the_built_ins(run_cli):
    proc = run_cli("scenarios")
    assert proc.returncode == 0
    for name in ("paper-typical", "paper-dob", "paper-proposed"):
        assert name in proc.stdout


def test_inspect_shows_channels_and_metadata(in_process, tmp_path):
    in_process("run", "paper-dob", "--stop-time", "0.05")
    proc = in_process("inspect", str(tmp_path / "paper-dob.mcap"))
    assert proc.returncode == 0, proc.stderr
    assert "/plant" in proc.stdout and "51" in proc.stdout
    assert "outcome = completed" in proc.stdout


def _assert_one_line_error(proc, *fragments):
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_unknown_scenario(run_cli):
    _assert_one_line_error(run_cli("run", "paper-nothing"), "paper-nothing", "paper-typical")


def test_toml_syntax_error_names_file_and_line(in_process, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[experiment]\nstop_time = = 1\n')
    _assert_one_line_error(in_process("run", str(bad)), "bad.toml", "line 3")


@pytest.mark.parametrize("assignment, fragments", [
    ("walls.K=1", ("walls", "components:")),
    ("wall.stiffness=1", ("--set wall.stiffness", "no parameter", "parameters: K")),
    ("wall.K=abc", ("wall.K=abc", "'abc' is not a number")),
    ("wallK", ("expected COMPONENT.PARAMETER=VALUE",)),
    ("dob.order=2.5", ("dob.order", "Integer")),
    ("plant.m=-1", ("plant.m", "must be at least")),
])
def test_bad_set_assignments(in_process, assignment, fragments):
    _assert_one_line_error(in_process("run", "--set", assignment), *fragments)


def test_connection_to_a_missing_variable(in_process, tmp_path):
    from orchestrator.core.scenario import BUILTIN_DIR

    text = (BUILTIN_DIR / "paper-typical.toml").read_text()
    bad = tmp_path / "typo.toml"
    bad.write_text(text.replace('"zoh.F" = ["plant.F_a"]', '"zoh.F" = ["plant.F_act"]'))
    _assert_one_line_error(in_process("run", str(bad)), "typo.toml", "plant.F_act",
                           "inputs: F_a")


def test_unknown_key_in_scenario(in_process, tmp_path):
    bad = tmp_path / "key.toml"
    bad.write_text('extends = "paper-typical"\n[experiment]\nstep_size = 0.001\n')
    _assert_one_line_error(in_process("run", str(bad)), "key.toml", "line 3",
                           "experiment.step_size")
