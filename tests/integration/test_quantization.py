"""Coulomb friction and a quantizing encoder in the 1-DOF plant, and Abbott & Okamura's bound
K <= min(2b/T, 2 f_c/Delta) (IEEE Trans. Robotics 21(5), 2005) shown through the FMUs."""

from __future__ import annotations

import math

import pytest

from hapticfmu.analysis.quantization import abbott_okamura_bound
from hapticfmu.models.plant import Plant1DOF, Plant1DOFParams
from orchestrator.errors import ScenarioError
from orchestrator.studies.measure import loop_params
from orchestrator.studies.quantization import hunting_test

FRICTION = ["plant.f_coulomb=0.05", "plant.resolution=1e-4"]  # 2 f_c / Delta = 1000 N/m


def test_sliding_friction_decelerates_exactly_and_then_sticks():
    # m dv/dt = -b v - f_c from v0 > 0: v(t) = (v0 + f_c/b) e^{-bt/m} - f_c/b, at rest at
    # t* = (m/b) ln(1 + b v0/f_c), and held there by friction (no force pushes it).
    m, b, f_c, v0 = 0.6576, 1.566, 0.3, 0.05
    plant = Plant1DOF(Plant1DOFParams(m=m, b=b, f_coulomb=f_c, v0=v0))
    h = 1e-3
    plant.advance(0.0, h, (0.0, 0.0))
    assert plant.v == pytest.approx((v0 + f_c / b) * math.exp(-b * h / m) - f_c / b, rel=1e-12)
    t_stop = m / b * math.log(1 + b * v0 / f_c)
    x_stop = m / b * (v0 + f_c / b) * (1 - math.exp(-b * t_stop / m)) - f_c / b * t_stop
    for k in range(1, 200):
        plant.advance(k * h, h, (0.0, 0.0))
    assert plant.v == 0.0
    assert plant.x == pytest.approx(x_stop, rel=1e-12)


def test_a_push_within_the_friction_does_not_move_a_resting_handle():
    plant = Plant1DOF(Plant1DOFParams(f_coulomb=0.3))
    for k in range(100):
        plant.advance(k * 1e-3, 1e-3, (0.25, 0.05))  # 0.3 N: exactly the friction
    assert (plant.x, plant.v) == (0.0, 0.0)
    plant.advance(0.1, 1e-3, (0.25, 0.15))  # 0.1 N past it
    assert plant.v == pytest.approx(0.1 / 1.566 * -math.expm1(-1.566e-3 / 0.6576), rel=1e-12)


def test_the_encoder_reports_whole_counts_and_the_true_position_beside_them():
    plant = Plant1DOF(Plant1DOFParams(resolution=1e-4, x0=3.27e-4))
    x, _, x_true = plant.outputs(0.0, (0.0, 0.0))
    assert x == pytest.approx(3e-4, abs=1e-18) and x_true == 3.27e-4
    plant = Plant1DOF(Plant1DOFParams(resolution=1e-4, x0=-0.5e-4))
    assert plant.outputs(0.0, (0.0, 0.0))[0] == pytest.approx(-1e-4, abs=1e-18)  # floor


def test_the_bound_is_the_smaller_of_the_viscous_and_the_quantization_limit():
    assert abbott_okamura_bound(1.566, 1e-3, 0.05, 1e-4) == pytest.approx(1000.0)
    assert abbott_okamura_bound(1.566, 1e-3, 0.5, 1e-4) == pytest.approx(3132.0)
    assert abbott_okamura_bound(1.566, 1e-3, 0.0, 0.0) == pytest.approx(3132.0)


@pytest.mark.parametrize("K", [900.0, 990.0])
def test_below_the_bound_the_handle_comes_to_rest_through_the_fmus(K):
    result = hunting_test("paper-typical", K, FRICTION)
    assert result.bound == pytest.approx(1000.0)
    assert result.rests and result.peak_to_peak == 0.0


@pytest.mark.parametrize("K", [1010.0, 1500.0, 2500.0])
def test_past_the_bound_the_handle_hunts_between_two_counts_through_the_fmus(K):
    # The same push between two counts: friction can hold neither count, so it never rests.
    result = hunting_test("paper-typical", K, FRICTION)
    assert result.moving_fraction == 1.0
    assert 0.0 < result.peak_to_peak < 1e-4  # within about a count of the boundary


def test_the_linear_analysis_refuses_friction_and_quantization_by_name():
    with pytest.raises(ScenarioError, match=r"Coulomb friction \(plant.f_coulomb = 0.05\)"):
        loop_params("paper-typical", FRICTION)
    with pytest.raises(ScenarioError, match="plant.resolution = 0.0001"):
        loop_params("paper-typical", ["plant.resolution=1e-4"])
