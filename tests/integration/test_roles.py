"""Studies find the loop's components by role: a scenario that names them differently is
analysed exactly as the paper's, and one that lacks a role is refused in one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrator import prepare, simulate
from orchestrator.core.roles import Role, roles
from orchestrator.errors import ScenarioError

from helpers import DATA, ROOT
from helpers.cli import in_process

RENAMED = str(DATA / "renamed-proposed.toml")
PAPER = "paper-proposed"


def test_the_renamed_scenario_has_every_role_under_its_own_names(fmus):
    found = roles(prepare(RENAMED))
    assert found == {Role.OPERATOR: ["human"], Role.PLANT: ["device"],
                     Role.WALL: ["haptic_wall"], Role.CONTROLLER: ["transparency"],
                     Role.DOB: ["observer"], Role.ZOH: ["dac"]}
    renamed = simulate(prepare(RENAMED, stop_time=0.5), []).final
    paper = simulate(prepare(PAPER, stop_time=0.5), []).final
    assert renamed["device.x"] == paper["plant.x"] and renamed["observer.d_hat"] == \
        paper["dob.d_hat"]


def test_the_loop_analysis_reads_the_renamed_loop(fmus):
    from orchestrator.studies.measure import loop_params

    assert loop_params(RENAMED) == loop_params(PAPER)
    assert loop_params(RENAMED, ["transparency.Bc=1.5"]).Bc == 1.5


@pytest.mark.slow
def test_measurements_through_the_fmus_are_the_papers(fmus):
    from orchestrator.studies.measure import exponential_response, measure_admittance
    from orchestrator.studies.passivity import energy_test

    omegas = [10.0, 100.0]
    np.testing.assert_array_equal(measure_admittance(RENAMED, omegas),
                                  measure_admittance(PAPER, omegas))
    for a, b in zip(exponential_response(RENAMED, 0.01, 1.0, 0.5),
                    exponential_response(PAPER, 0.01, 1.0, 0.5)):
        np.testing.assert_array_equal(a, b)
    omega = [2 * np.pi / 0.02]
    assert energy_test(RENAMED, omega) == energy_test(PAPER, omega)


@pytest.mark.slow
def test_sweeps_stability_and_the_index_are_the_papers(fmus):
    from hapticfmu.analysis.weight import Weight
    from orchestrator.studies.measure import loop_params
    from orchestrator.studies.optimize import cosim_index, cosim_ise, index_curves
    from orchestrator.studies.stability import stability_map
    from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

    renamed = run_sweep(SweepJob(RENAMED, stop_time=0.5), grid_points(["haptic_wall.K=200,400"]))
    paper = run_sweep(SweepJob(PAPER, stop_time=0.5), grid_points(["wall.K=200,400"]))
    assert [r.metrics for r in renamed] == [r.metrics for r in paper]
    assert not np.isnan(renamed[0].metrics["J"])
    Ks = [3000.0, 3400.0, 3800.0]
    assert stability_map(RENAMED, loop_params(RENAMED), Ks, [1.0], stop_time=0.5) == \
        stability_map(PAPER, loop_params(PAPER), Ks, [1.0], stop_time=0.5)
    a = index_curves(RENAMED, "transparency.Bc", (0.0, 4.0), points=2, cosim=False)
    b = index_curves(PAPER, "controller.Bc", (0.0, 4.0), points=2, cosim=False)
    assert a.rows == b.rows and a.minima == b.minima
    # The co-simulated readings find the loop by role too: one value of each, not the
    # minimizer's dozens of runs.
    weight = Weight()
    assert cosim_index(RENAMED, ["transparency.Bc=3"], "wall", weight) == \
        cosim_index(PAPER, ["controller.Bc=3"], "wall", weight)
    assert cosim_ise(RENAMED, ["transparency.Bc=3"]) == cosim_ise(PAPER, ["controller.Bc=3"])


@pytest.mark.slow  # optimize's exact loops and scipy minimizers, in this process
def test_the_command_line_finds_the_roles(fmus, tmp_path):
    proc = in_process("run", RENAMED, "--stop-time", "0.2", "-o", "/dev/null", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "final: human.F = 2, haptic_wall.F =" in proc.stdout
    proc = in_process("optimize", RENAMED, "--points", "2", "--no-cosim", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "minimum of Eq. 12 (continuous Yt): transparency.Bc = " in proc.stdout


def _without(tmp_path: Path, component: str, connections: dict[str, str]) -> str:
    """paper-typical without one component, rewired."""
    import re

    text = (ROOT / "src" / "orchestrator" / "scenarios" /
            "paper-typical.toml").read_text()
    text = re.sub(rf"\[components\.{component}\][^\[]*", "", text)
    head, _, _ = text.partition("[connections]")
    wiring = "\n".join(f'"{src}" = [{", ".join(f"{chr(34)}{d}{chr(34)}" for d in dsts)}]'
                       for src, dsts in connections.items())
    path = tmp_path / f"without-{component}.toml"
    path.write_text(f"{head}[connections]\n{wiring}\n".replace('name = "paper-typical"',
                                                             f'name = "without-{component}"'))
    return str(path)


def test_a_study_refuses_a_scenario_without_the_role_it_needs(fmus, tmp_path):
    no_controller = _without(tmp_path, "controller", {
        "operator.F": ["plant.F_h", "dob.F_h"], "plant.x": ["wall.x", "dob.x"],
        "plant.v": ["wall.v", "dob.v"], "wall.F": ["dob.F_cmd"], "dob.F": ["zoh.F_in"],
        "zoh.F": ["plant.F_a"]})
    proc = in_process("optimize", no_controller, "--points", "2", "--no-cosim", cwd=tmp_path)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert ("optimize: scenario 'without-controller' has no transparency controller (a "
            "component built from the controller FMU)") in proc.stderr
    no_wall = _without(tmp_path, "wall", {
        "operator.F": ["plant.F_h", "dob.F_h"], "plant.x": ["controller.x", "dob.x"],
        "plant.v": ["controller.v", "dob.v"], "controller.F": ["dob.F_cmd"],
        "dob.F": ["zoh.F_in"], "zoh.F": ["plant.F_a"]})
    for command in (["stability", no_wall, "--K", "1000,2000", "--B", "0"],
                    ["sweep", no_wall, "--set-grid", "controller.Bc=0,1"],
                    ["identify", no_wall]):
        proc = in_process(*command, cwd=tmp_path)
        assert proc.returncode == 2, (command, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert "has no virtual wall (a component built from the wall FMU)" in proc.stderr, \
            proc.stderr
    from orchestrator.studies.measure import loop_params

    with pytest.raises(ScenarioError, match="has no virtual wall"):
        loop_params(no_wall)
