"""The workspace map of the 6-DOF device (orchestrator.studies.workspace, hapticfmu workspace):
each axis's bounds are the 1-DOF analysis of the pose's own mass and damping, and
identification through the FMUs at a pose off home finds that mass and damping."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.passivity import passivity_boundary
from hapticfmu.analysis.poses import Pose, axis_models, pose_grid
from hapticfmu.analysis.stability import damping_edge, pole_boundary
from hapticfmu.models.axis_names import HOME_DAMPING
from hapticfmu.models.plant6 import Plant6DOFParams, device
from orchestrator.errors import ScenarioError

Z_UP = Pose("z+20mm", (0.0, 0.0, 0.02, 0.0, 0.0, 0.0))  # the x axis's worst pose of the grid


@pytest.fixture(scope="module")
def small_map(fmus):
    """x over home and the six translations of 20 mm (no corners, no rotation)."""
    from orchestrator.studies.workspace import workspace_map

    grid = pose_grid((0.02, 0.02, 0.02, 0.0, 0.0, 0.0), levels=1, corners=False)
    return workspace_map("paper6-typical", grid, axes=("x",))


def test_each_pose_axis_is_the_one_dof_analysis_of_its_mass_and_damping(small_map):
    from orchestrator.studies.workspace import workspace_map

    params = Plant6DOFParams()
    assert [p.pose.name for p in small_map.poses] == [
        "home", "x-20mm", "x+20mm", "y-20mm", "y+20mm", "z-20mm", "z+20mm"]
    rotational = workspace_map("paper6-typical", [Z_UP], axes=("ry",))
    for pose, axis in ((small_map.poses[0], "x"), (small_map.poses[-1], "x"),
                       (rotational.poses[0], "ry"), (rotational.poses[-1], "ry")):
        models = axis_models(device(params), params.b_leg, pose.pose.q)
        # paper6-typical's walls: x 200 N/m, 1 N s/m; ry the guide's 20 N m/rad, 0.2 N m s/rad
        K, B = {"x": (200.0, 1.0), "ry": (20.0, 0.2)}[axis]
        loop = LoopParams(m=models[axis].m_locked, b=models[axis].b_locked, K=K, B=B,
                          T=1e-3)  # the DOB off: its nominal model does not enter
        got = pose.axes[axis]["locked"]
        assert got.K_stable == pole_boundary(loop)
        assert got.K_passive == min(passivity_boundary(loop, False), got.K_stable)
        assert got.edge_B == damping_edge(loop)
        free = replace(loop, m=models[axis].m_free, b=models[axis].b_free)
        assert pose.axes[axis]["free"].K_stable == pole_boundary(free)
    home_x = small_map.poses[0].axes["x"]["locked"]
    assert home_x.K_stable == pytest.approx(5134.04, abs=0.01)  # the 1-DOF loop's Z-width
    assert home_x.b == pytest.approx(HOME_DAMPING["x"], abs=5e-4)


def test_the_worst_pose_is_named_per_axis_and_overall(small_map):
    assert small_map.worst("x").pose.name == "z+20mm"
    pose, axis, ratio = small_map.worst_overall()
    assert (pose.pose.name, axis) == ("z+20mm", "x")
    assert ratio == pytest.approx(4557.4 / 5134.04, abs=1e-4)  # the x damping falls 18 %


def test_identification_at_a_pose_off_home_finds_its_mass_and_damping(fmus):
    """One short chirp through the FMUs at z+20 mm, where b_xx is 18 % below home's."""
    from orchestrator.studies.workspace import identify_at

    (found,) = identify_at("paper6-typical", [Z_UP], ("x",), duration=2.0)
    assert found.b_analytic == pytest.approx(1.2779, abs=1e-4)
    assert found.M == pytest.approx(found.m_analytic, rel=0.005)
    assert found.B == pytest.approx(found.b_analytic, rel=0.01)
    assert found.fit_error < 0.01


def test_the_command_prints_the_map_as_json_confirms_it_and_writes_its_table(fmus, tmp_path,
                                                                             capsys):
    from orchestrator.cli.app import run_command

    args = ["workspace", "--axis", "x", "--rotation", "0", "--levels", "1", "--no-corners",
            "--no-identify", "-o", str(tmp_path / "w.png"), "--table", str(tmp_path / "w.csv")]
    assert run_command([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["worst_overall"]["pose"] == "z+20mm" and data["worst"] == {"x": "z+20mm"}
    # through the FMUs at z+20mm, the other axes locked, 5 % below the map's 4557 N/m the
    # wall's mode rings down and 5 % above it grows (one 6 s run each)
    confirmed = data["confirmed"]
    assert (confirmed["pose"], confirmed["axis"]) == ("z+20mm", "x")
    assert confirmed["K_stable"] == pytest.approx(4557.36, abs=0.01)
    assert confirmed["rate_below_per_s"] < -0.05 and confirmed["rate_above_per_s"] > 0.02
    assert len(data["poses"]) == 7 and data["unreachable"] == [] and data["identified"] == []
    assert (tmp_path / "w.png").stat().st_size > 10_000
    rows = (tmp_path / "w.csv").read_text().splitlines()
    assert len(rows) == 8 and rows[0].startswith("pose,axis,m_locked,b_locked")


def test_a_one_dof_scenario_and_an_unknown_axis_are_refused(fmus):
    from orchestrator.studies.workspace import workspace_map

    with pytest.raises(ScenarioError, match="'paper-typical' is not a 6-DOF loop"):
        workspace_map("paper-typical", [])
    with pytest.raises(ScenarioError, match="unknown axis 'w'"):
        workspace_map("paper6-typical", [], axes=("w",))
