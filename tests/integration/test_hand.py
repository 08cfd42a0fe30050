"""The human hand on the handle (hapticfmu.models.hand): its model, the loop it closes in
theory (hapticfmu.analysis.hand) and through the FMUs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hapticfmu.analysis import continuous_admittance
from hapticfmu.analysis.hand import (
    continuous_hand_admittance,
    hand_admittance,
    hand_spectral_radius,
    hand_step,
)
from hapticfmu.analysis.stability import spectral_radius
from hapticfmu.models import Hand
from hapticfmu.models.hand import HandParams
from orchestrator.core.master import simulate_to_arrays
from orchestrator.runner import prepare
from orchestrator.studies.hand import measure_hand_admittance
from orchestrator.studies.measure import loop_params

OMEGAS = [3.0, 30.0, 98.0, 300.0]


def test_the_models_pure_python_step_equals_scipys_matrix_exponential():
    params = HandParams(m_h=0.3, k_g=2000.0, b_g=5.0, k_a=100.0, b_a=2.0)
    hand = Hand(params)
    hand._discretize(1e-3)
    phi, gamma = hand_step(loop_params("paper-hand").hand, 1e-3)
    assert np.allclose(hand._phi, phi, rtol=0, atol=1e-13)
    assert np.allclose(hand._gamma, gamma, rtol=0, atol=1e-15)


def test_the_step_settles_where_wall_grasp_and_arm_springs_balance_through_the_fmus():
    # DOB on (the load cancelled): F* = K x + k_a x_h with x_h = x + K x / k_g.
    y, _ = simulate_to_arrays(prepare("paper-hand"))
    p = loop_params("paper-hand")
    K, hand = p.K, p.hand
    expected = 2.0 / (K + hand.k_a * (1.0 + K / hand.k_g))
    assert y["plant.x"][-1] == pytest.approx(expected, rel=1e-6)
    assert y["hand.F"][-1] == pytest.approx(K * expected, rel=1e-6)


def test_what_the_hand_feels_through_the_fmus_equals_the_sampled_data_loop():
    p = loop_params("paper-hand")
    measured = measure_hand_admittance("paper-hand", OMEGAS)
    predicted = hand_admittance(p, np.array(OMEGAS))
    assert np.max(np.abs(measured / predicted - 1.0)) < 1e-6


def test_a_motion_driven_hand_through_the_fmus_equals_the_sampled_data_loop():
    base = ["hand.drive=1"]
    p = loop_params("paper-hand", base)
    measured = measure_hand_admittance("paper-hand", OMEGAS, base, amplitude=1e-3)
    assert np.max(np.abs(measured / hand_admittance(p, np.array(OMEGAS)) - 1.0)) < 1e-6


def test_the_continuous_picture_matches_the_sampled_loop_well_below_nyquist():
    # Eq. 10's Yt (ZOH as a continuous delay, no DOB recursion) seen through the hand: within
    # 1 % of the exact loop up to 10 rad/s; the gap grows to about 9 % at 100 rad/s, where
    # the grasp's mode (about 15 Hz) is coupled once a sample.
    p = loop_params("paper-hand")
    w = np.geomspace(1.0, 10.0, 10)
    continuous = continuous_hand_admittance(p, w, continuous_admittance(p, w))
    assert np.max(np.abs(continuous / hand_admittance(p, w) - 1.0)) < 0.01


def test_the_hand_damps_a_wall_the_bare_device_cannot_hold_in_theory_and_through_the_fmus():
    # K = 8000 N/m is past the bare loop's Z-width (about 5134 N/m with B = 1), but the
    # hand's grasp and arm damping hold it: the operator "does not affect the stability" only
    # in the sense that a passive hand cannot destabilize a passive display.
    changes = ["wall.K=8000", "controller.Bc=0"]
    p = loop_params("paper-hand", changes)
    assert spectral_radius(replace(p, hand=None)) > 1.0
    assert hand_spectral_radius(p) < 1.0
    y, _ = simulate_to_arrays(prepare("paper-hand", changes, stop_time=3.0))
    assert y["plant.x"][-1] == pytest.approx(2.0 / (8000 + 100 * (1 + 8000 / 2000)), rel=1e-6)
    assert np.max(np.abs(y["plant.v"][-500:])) < 1e-6  # at rest, not ringing


def test_the_index_as_the_hand_feels_it_falls_over_the_whole_bc_range_as_the_report_says():
    from hapticfmu.analysis.hand import hand_index

    p = loop_params("paper-hand")
    values = [hand_index(replace(p, Bc=bc), points=4001) for bc in np.linspace(0.0, 10.0, 6)]
    assert all(np.isfinite(values)) and np.all(np.diff(values) < 0.0)
    # and the hand bounds it where Eq. 12 has none: B = 0 makes Yv grow without bound
    assert np.isfinite(hand_index(replace(p, B=0.0), points=4001))


def test_the_stability_boundary_with_the_hand_through_the_fmus_is_the_exact_loops():
    from hapticfmu.analysis.stability import pole_boundary
    from orchestrator.studies.stability import stability_map

    changes = ["controller.Bc=0"]
    base = loop_params("paper-hand", changes)
    bound = pole_boundary(base, K_high=1e6)
    assert bound > 3 * pole_boundary(replace(base, hand=None))
    Ks = [round(bound * f) for f in (0.9, 0.97, 1.3, 1.5)]
    (result,) = stability_map("paper-hand", base, Ks, [1.0], assignments=changes,
                              stop_time=4.0, jobs=2)
    assert result.cosim_stable_K < result.pole_K <= result.cosim_unstable_K, result


@pytest.mark.parametrize("steps", [600, 60, 20, 6])
def test_the_energy_the_hand_delivers_per_cycle_through_the_fmus_is_the_exact_loops(steps):
    from hapticfmu.analysis.hand import hand_port_energy
    from orchestrator.studies.hand import hand_port_energy_test

    p = loop_params("paper-hand")
    measured = hand_port_energy_test("paper-hand", steps)
    predicted = hand_port_energy(p, 2 * np.pi / (steps * p.T), 1.0)
    assert measured == pytest.approx(predicted, rel=1e-6)
    assert predicted > 0.0  # the hand works on a passive display


def test_the_hand_on_a_handle_held_still_is_the_mass_spring_damper_it_says():
    # x = v = 0: m_h x'' + (b_a + b_g) x' + (k_a + k_g) x = F*, a 1 N step; an independent
    # solution by scipy's LTI step response.
    from scipy import signal

    params = HandParams(amplitude=1.0)
    hand = Hand(params)
    t = np.arange(300) * 1e-3
    x_h = []
    for tk in t:
        x_h.append(hand.outputs(tk, (0.0, 0.0))[1])
        hand.advance(tk, 1e-3, (0.0, 0.0))
    k, b = params.k_a + params.k_g, params.b_a + params.b_g
    _, expected = signal.step(([1.0], [params.m_h, b, k]), T=t)
    assert np.max(np.abs(np.array(x_h) - expected)) < 1e-12


def test_the_hand_holds_the_handle_itself_not_the_encoders_reading():
    y, _ = simulate_to_arrays(prepare("paper-hand", ["plant.resolution=1e-3"], stop_time=1.0))
    p = loop_params("paper-hand")
    grasp = (p.hand.k_g * (y["hand.x_h"] - y["plant.x_true"])
             + p.hand.b_g * (y["hand.v_h"] - y["plant.v"]))
    assert np.max(np.abs(y["hand.F"] - grasp)) < 1e-9


def test_the_hand_takes_hold_where_the_handle_is():
    # the handle at 1 cm, the wall's surface there too, no load, no intent: nothing moves
    y, _ = simulate_to_arrays(prepare("paper-hand", ["plant.x0=0.01", "wall.x_w=0.01",
                                                     "hand.amplitude=0", "plant.load=0"],
                                      stop_time=0.5))
    assert np.max(np.abs(y["hand.F"])) < 1e-9 and np.max(np.abs(y["plant.v"])) < 1e-9


def test_a_motion_intents_index_is_k_a_times_the_forces_as_the_arm_pushes_with_k_a_x_d():
    from hapticfmu.analysis.hand import hand_index

    p = loop_params("paper-hand")
    moved = replace(p, hand=replace(p.hand, drive=1))
    assert hand_index(moved, points=4001) == pytest.approx(
        p.hand.k_a**2 * hand_index(p, points=4001), rel=1e-9)


def test_the_analysis_refuses_a_hand_under_the_jacobi_master_in_one_line():
    from orchestrator.errors import ScenarioError

    with pytest.raises(ScenarioError, match="Jacobi loop is modelled without a hand"):
        loop_params("paper-hand", ["dob.enabled=false"], master="jacobi")
