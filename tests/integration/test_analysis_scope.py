"""The linear loop analysis speaks only for the loops it models: a multi-rate loop is refused
in one line, a sweep of a loop it does not model still runs (its analysis metrics NaN), and the
energy test refuses a 6-DOF loop."""

from __future__ import annotations

import math

import pytest

from orchestrator.errors import ScenarioError

from helpers.cli import in_process

SLOW_WALL = 'extends = "paper-typical"\n[components.wall]\nstep = 0.003\n'
TWO_DACS = ('extends = "paper-typical"\nname = "twozoh"\n[components.zoh2]\nfmu = "zoh"\n'
            '[connections]\n"dob.F" = ["zoh.F_in", "zoh2.F_in"]\n')


def test_a_multi_rate_loop_is_refused_by_the_analysis(fmus, tmp_path):
    """A wall stepping every 3 ms turns unstable near K = 1500 N/m, not at the single-rate
    loop's 3133: the analysis must not draw the single-rate boundary for it."""
    scenario = tmp_path / "slow_wall.toml"
    scenario.write_text(SLOW_WALL)
    for command in (["stability", str(scenario), "--K", "1000:2000:3", "--B", "0"],
                    ["optimize", str(scenario), "--points", "2", "--no-cosim"]):
        proc = in_process(*command, cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        (line,) = proc.stderr.strip().splitlines()
        assert "component 'wall' steps every 3 base steps" in line
        assert "single-rate loop" in line


def test_a_sweep_of_a_multi_rate_loop_runs_without_its_analysis(fmus, tmp_path):
    from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

    scenario = tmp_path / "slow_wall.toml"
    scenario.write_text(SLOW_WALL)
    job = SweepJob(str(scenario), stop_time=1.0)
    rows = run_sweep(job, grid_points(["wall.K=200,2000"]))
    assert [r.metrics["stable"] for r in rows] == [1.0, 0.0]  # 3 ms wall: unstable at 2000
    assert all(math.isnan(r.metrics["J"]) for r in rows)


def test_a_sweep_with_a_second_dac_runs(fmus, tmp_path):
    """A monitoring DAC beside the loop's: the metrics need only plant, wall and operator."""
    from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

    scenario = tmp_path / "twozoh.toml"
    scenario.write_text(TWO_DACS)
    rows = run_sweep(SweepJob(str(scenario), stop_time=1.0), grid_points(["wall.K=100,200"]))
    assert [r.error for r in rows] == ["", ""]
    assert all(r.metrics["stable"] == 1.0 and math.isnan(r.metrics["J"]) for r in rows)


def test_the_energy_test_refuses_a_six_dof_loop(fmus):
    from orchestrator.studies.passivity import energy_test

    with pytest.raises(ScenarioError, match="energy_test: scenario 'paper6-typical' is a "
                                            "6-DOF loop"):
        energy_test("paper6-typical", [100.0])
