"""Each component model against its exact solution, without FMI."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from hapticfmu.models import (
    Controller,
    DisturbanceObserver,
    Operator,
    Plant1DOF,
    VirtualWall,
    ZohDac,
)


def plant_step_response(m, b, force, t):
    """Analytic x(t), v(t) of m v' + b v = force from rest."""
    a = b / m
    v = force / b * (1 - np.exp(-a * t))
    x = force / b * (t - (1 - np.exp(-a * t)) / a)
    return x, v


@pytest.mark.parametrize("dt", [1e-3, 1e-2, 0.37])
def test_plant_matches_analytic_step_response(dt):
    p = Plant1DOF(Plant1DOF.Params(m=0.6576, b=1.566, load=-0.5))
    p.reset(0.0)
    n = int(round(3.0 / dt))
    xs, vs = [], []
    for k in range(n):
        p.advance(k * dt, dt, (1.2, 0.8))  # F_a + F_h + load = 1.5 N
        xs.append(p.x)
        vs.append(p.v)
    t = dt * np.arange(1, n + 1)
    x_ref, v_ref = plant_step_response(0.6576, 1.566, 1.5, t)
    np.testing.assert_allclose(xs, x_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vs, v_ref, rtol=0, atol=1e-12)


def test_plant_matches_matrix_exponential_from_any_state():
    m, b, h = 0.8, 2.5, 0.004
    p = Plant1DOF(Plant1DOF.Params(m=m, b=b, x0=0.03, v0=-0.2))
    p.reset(0.0)
    A = np.array([[0, 1, 0], [0, -b / m, 1 / m], [0, 0, 0]])  # augmented with the held force
    Phi = expm(A * h)
    z = np.array([0.03, -0.2, 0.7])
    for k in range(50):
        p.advance(k * h, h, (0.5, 0.2))
        z = Phi @ z
        assert p.x == pytest.approx(z[0], abs=1e-14)
        assert p.v == pytest.approx(z[1], abs=1e-14)


def test_massless_damping_free_plant_is_a_parabola():
    p = Plant1DOF(Plant1DOF.Params(m=2.0, b=0.0))
    p.reset(0.0)
    for k in range(10):
        p.advance(k * 0.1, 0.1, (1.0, 0.0))
    assert p.v == pytest.approx(0.5, abs=1e-14)  # a = 0.5 m/s^2 for 1 s
    assert p.x == pytest.approx(0.25, abs=1e-14)


def test_operator_is_a_step_at_t0():
    op = Operator(Operator.Params(amplitude=2.0, t0=0.5))
    assert op.outputs(0.499, ()) == (0.0,)
    assert op.outputs(0.5, ()) == (2.0,)
    assert op.outputs(0.1 * 5, ()) == (2.0,)  # 0.5 reached by float arithmetic


def _run_dob_loop(order, cutoff, load, steps, dt=1e-3, nominal=None, F_h=0.0):
    """Plant + DOB with no command: the DOB must cancel the load on its own."""
    plant = Plant1DOF(Plant1DOF.Params(m=0.6576, b=1.566, load=load))
    m_n, b_n = nominal or (0.6576, 1.566)
    dob = DisturbanceObserver(DisturbanceObserver.Params(M_n=m_n, B_n=b_n, order=order,
                                                         cutoff=cutoff))
    plant.reset(0.0)
    dob.reset(0.0)
    d_hats = []
    for k in range(steps):
        t = k * dt
        u = (0.0, plant.v, plant.x, F_h)
        force, d_hat = dob.outputs(t, u)
        d_hats.append(d_hat)
        dob.advance(t, dt, u)
        plant.advance(t, dt, (force, F_h))
    return np.array(d_hats), plant


@pytest.mark.parametrize("order", [1, 2])
def test_dob_recovers_constant_load_within_0p1_percent_after_10_time_constants(order):
    cutoff = 30.0
    tau = 1 / (2 * math.pi * cutoff)
    steps = int(math.ceil(10 * tau / 1e-3)) + 2
    d_hats, plant = _run_dob_loop(order, cutoff, load=-0.5, steps=steps)
    assert abs(d_hats[-1] - (-0.5)) < 0.5 * 1e-3
    # and it keeps converging: exactly -0.5 in the limit
    d_hats, plant = _run_dob_loop(order, cutoff, load=-0.5, steps=2000)
    assert d_hats[-1] == pytest.approx(-0.5, abs=1e-12)


def test_dob_raw_estimate_is_exact_after_one_sample_with_nominal_plant():
    # A very fast Q (huge cutoff) passes the raw estimate: exact from the 2nd sample on.
    d_hats, _ = _run_dob_loop(order=1, cutoff=1e9, load=0.3, steps=5, F_h=1.0)
    assert d_hats[0] == 0.0
    np.testing.assert_allclose(d_hats[2:], 0.3, atol=1e-9)


def test_dob_follows_its_discrete_filter_exactly():
    """With exact nominal model, d_hat is Q(z) applied to the load delayed one sample."""
    cutoff, dt = 20.0, 1e-3
    aq = math.exp(-dt * 2 * math.pi * cutoff)
    d_hats, _ = _run_dob_loop(order=2, cutoff=cutoff, load=-0.5, steps=40)
    q1 = q2 = 0.0
    expected = [0.0]
    for _ in range(1, 40):
        q1 = aq * q1 + (1 - aq) * -0.5
        q2 = aq * q2 + (1 - aq) * q1
        expected.append(q2)
    np.testing.assert_allclose(d_hats, expected, atol=1e-13)


def test_dob_with_wrong_nominal_still_cancels_a_constant_load_in_steady_state():
    d_hats, plant = _run_dob_loop(order=2, cutoff=30.0, load=-0.5, steps=5000,
                                  nominal=(0.5, 1.0))
    assert d_hats[-1] == pytest.approx(-0.5, abs=1e-6)


def test_disabled_dob_observes_but_passes_the_command():
    dob = DisturbanceObserver(DisturbanceObserver.Params(enabled=False))
    dob.reset(0.0)
    assert dob.outputs(0.0, (1.25, 0.0, 0.0, 0.0))[0] == 1.25


def test_zoh_is_identity_with_step_sampling():
    z = ZohDac(ZohDac.Params())
    z.reset(0.0)
    for k, value in enumerate([0.3, -1.7, 5.5]):
        assert z.outputs(k * 1e-3, (value,)) == (value,)
        z.advance(k * 1e-3, 1e-3, (value,))


def test_zoh_holds_between_its_sample_instants():
    z = ZohDac(ZohDac.Params(Ts=3e-3))
    z.reset(0.0)
    seen = []
    for k in range(9):
        u = (float(k),)
        seen.append(z.outputs(k * 1e-3, u)[0])
        z.advance(k * 1e-3, 1e-3, u)
    assert seen == [0, 0, 0, 3, 3, 3, 6, 6, 6]


def test_dac_saturates_and_quantizes_mid_tread():
    z = ZohDac(ZohDac.Params(bits=4, range=8.0, limit=5.0))  # lsb = 1 N, levels -8..7
    z.reset(0.0)
    assert z.convert(2.4) == 2.0
    assert z.convert(2.6) == 3.0
    assert z.convert(9.0) == 5.0  # saturated before quantization
    z2 = ZohDac(ZohDac.Params(bits=4, range=8.0))
    assert z2.convert(100.0) == 7.0  # top code of the DAC
    assert z2.convert(-100.0) == -8.0


def test_wall_force_is_spring_damper_and_unilateral_option():
    w = VirtualWall(VirtualWall.Params(K=200.0, B=1.0, x_w=0.01))
    w.reset(0.0)
    assert w.outputs(0.0, (0.02, 0.5)) == (pytest.approx(-200 * 0.01 - 0.5),)
    assert w.outputs(0.0, (0.0, 0.5)) == (pytest.approx(200 * 0.01 - 0.5),)  # bilateral pulls
    uni = VirtualWall(VirtualWall.Params(K=200.0, B=1.0, x_w=0.01, unilateral=True))
    uni.reset(0.0)
    assert uni.outputs(0.0, (0.0, 0.5)) == (0.0,)
    assert uni.outputs(0.0, (0.02, 0.5)) == (pytest.approx(-2.5),)


def test_backward_difference_velocity_option():
    w = VirtualWall(VirtualWall.Params(K=0.0, B=2.0, velocity_from_position=True))
    w.reset(0.0)
    assert w.outputs(0.0, (0.1, 99.0)) == (0.0,)  # no previous sample yet
    w.advance(0.0, 1e-3, (0.1, 99.0))
    assert w.outputs(1e-3, (0.1005, 99.0))[0] == pytest.approx(-2.0 * 0.5)


def test_controller_adds_its_force_to_the_wall_force():
    c = Controller(Controller.Params(Bc=3.0, Kc=10.0))
    c.reset(0.0)
    total, own = c.outputs(0.0, (0.02, 0.4, -4.0))
    assert own == pytest.approx(-(3.0 * 0.4 + 10.0 * 0.02))
    assert total == pytest.approx(-4.0 + own)
