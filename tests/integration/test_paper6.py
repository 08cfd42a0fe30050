"""The 6-DOF loop through the FMUs: gravity, decoupling by the per-axis DOB, identification."""

from __future__ import annotations

import numpy as np
import pytest

from hapticfmu.models.axes import DisturbanceObserver6
from hapticfmu.models.axis_names import HOME_DAMPING, HOME_MASS
from orchestrator import prepare
from orchestrator.core.master import simulate_to_arrays
from orchestrator.errors import ScenarioError

OFF_AXES = ("y", "z", "rx", "ry", "rz")
STOP = 4.0


@pytest.fixture(scope="module")
def runs(fmus):
    """x position of every axis: with and without the 2 N step, DOB off and on."""
    out = {}
    for scenario in ("paper6-typical", "paper6-dob"):
        for amplitude in (2.0, 0.0):
            arrays, _ = simulate_to_arrays(prepare(
                scenario, [f"operator.amplitude_x={amplitude}"], stop_time=STOP))
            out[scenario, amplitude] = arrays
    return out


def test_scenarios_wire_six_axes_with_patterns(fmus):
    system = prepare("paper6-proposed")
    assert len(system.connections) == 72
    assert {(c.src_var, c.dst_var) for c in system.connections if c.dst == "plant"} == {
        *((f"F_{a}", f"F_a_{a}") for a in ("x", *OFF_AXES)),
        *((f"F_{a}", f"F_h_{a}") for a in ("x", *OFF_AXES))}


def test_a_pattern_that_matches_nothing_is_an_error(fmus, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('extends = "paper6-typical"\nname = "bad"\n[connections]\n'
                    '"plant.q_*" = ["wall.x_*"]\n')
    with pytest.raises(ScenarioError, match=r"bad.toml.*'plant.q_\*' matches no output"):
        prepare(str(path))


def test_gravity_leaves_a_force_error_without_the_dob_and_none_with_it(runs):
    typical = runs["paper6-typical", 2.0]
    dob = runs["paper6-dob", 2.0]
    # Fig. 10: 0.5 N of gravity along -x on the tilted device -> |F_wall| ~ 1.5 N, not 2 N.
    assert abs(-typical["wall.F_x"][-1] - 2.0) > 0.4
    assert -typical["wall.F_x"][-1] == pytest.approx(1.5, abs=0.02)
    # Fig. 11: with a DOB on every axis the wall force equals F_h within 1 %.
    assert -dob["wall.F_x"][-1] == pytest.approx(2.0, rel=0.01)


def test_dob_estimates_the_equivalent_disturbance_of_eq4(runs):
    dob = runs["paper6-dob", 2.0]
    for a in ("x", "z", "ry"):
        truth = -dob[f"plant.F_xd_{a}"][-1]
        assert abs(truth) > 1e-3
        assert dob[f"dob.d_hat_{a}"][-1] == pytest.approx(truth, rel=0.01)


def _band_energy(signal: np.ndarray, cutoff_hz: float, dt: float) -> float:
    f = np.fft.rfftfreq(len(signal), dt)
    return float((np.abs(np.fft.rfft(signal)) ** 2)[(f > 0) & (f <= cutoff_hz)].sum())


def test_dob_decouples_the_other_axes_below_its_cutoff(runs, fmus):
    """Per unit of equivalent disturbance (Eq. 4's F_xd, the plant's truth), the other axes'
    response to the x step below Q's cut-off is >= 20 dB smaller with the DOB."""
    cutoff = DisturbanceObserver6.Params().cutoff_y
    coupled = 0
    for a in OFF_AXES:
        step = {s: {v: runs[s, 2.0][f"plant.{v}_{a}"] - runs[s, 0.0][f"plant.{v}_{a}"]
                    for v in ("x", "F_xd")} for s in ("paper6-typical", "paper6-dob")}
        if np.abs(step["paper6-typical"]["x"]).max() < 1e-12:
            # No coupling into this axis by symmetry; the DOB must not create any.
            assert np.abs(step["paper6-dob"]["x"]).max() < 1e-12
            continue
        coupled += 1
        energy = {s: {v: _band_energy(step[s][v], cutoff, 1e-3) for v in ("x", "F_xd")}
                  for s in step}
        raw = 10 * np.log10(energy["paper6-dob"]["x"] / energy["paper6-typical"]["x"])
        disturbance = 10 * np.log10(energy["paper6-dob"]["F_xd"]
                                    / energy["paper6-typical"]["F_xd"])
        assert raw - disturbance < -20.0, f"axis {a}: {raw - disturbance:.1f} dB"
        # The raw ratio: ry -22 dB. z couples quadratically in x, and without the DOB gravity
        # holds x at -2.5 mm, where (x0 + dx)^2 - x0^2 is half of dx^2: its disturbance is
        # 6 dB smaller there, so the raw ratio is -15.7 dB.
        if a == "z":
            assert 5.0 < disturbance < 7.5 and raw < -15.0
        else:
            assert abs(disturbance) < 1.0 and raw < -20.0
    assert coupled == 2  # z and ry couple to x on this device; y, rx, rz not, by symmetry


@pytest.mark.parametrize("axis", ["x", "ry"])
def test_identification_recovers_the_home_pose_nominal_model(fmus, axis):
    from orchestrator.studies.identify import identify

    result = identify("paper6-typical", axis)
    assert result.M == pytest.approx(HOME_MASS[axis], rel=0.02)
    assert result.B == pytest.approx(HOME_DAMPING[axis], rel=0.02)
    assert result.fit_error < 0.01


def test_identify_refuses_a_one_dof_scenario(fmus):
    from orchestrator.studies.identify import identify

    with pytest.raises(ScenarioError, match="'paper-typical' is not a 6-DOF loop"):
        identify("paper-typical", "x")
