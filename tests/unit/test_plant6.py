"""The Stewart–Gough device model: kinematics, Eq. 2's terms, integration, six-axis channels."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hapticfmu.models import DisturbanceObserver, VirtualWall
from hapticfmu.models.axes import DisturbanceObserver6, VirtualWall6
from hapticfmu.models.axis_names import AXES, HOME_DAMPING, HOME_MASS
from hapticfmu.models.plant6 import Plant6DOF, Plant6DOFParams

RNG = np.random.default_rng(7)
WORKSPACE = np.array([0.02, 0.02, 0.02, 0.15, 0.15, 0.15])  # m, rad: half-widths


def random_poses(n):
    return RNG.uniform(-1.0, 1.0, (n, 6)) * WORKSPACE


def plant(**changes) -> Plant6DOF:
    return Plant6DOF(dataclasses.replace(Plant6DOFParams(), **changes))


DEVICE = plant().device


def test_forward_of_inverse_kinematics_is_the_pose():
    for q in random_poses(50):
        back = DEVICE.forward_kinematics(DEVICE.inverse_kinematics(q))
        assert np.max(np.abs(back - q)) < 1e-9


def test_leg_jacobian_matches_finite_differences():
    h = 1e-6
    for q in random_poses(20):
        fd = np.column_stack([(DEVICE.inverse_kinematics(q + h * e)
                               - DEVICE.inverse_kinematics(q - h * e)) / (2 * h)
                              for e in np.eye(6)])
        assert np.max(np.abs(DEVICE.jacobian(q) - fd)) < 1e-6


def test_mass_matrix_is_symmetric_positive_definite_and_pose_dependent():
    mxx = []
    for q in random_poses(50):
        M = DEVICE.terms(q, np.zeros(6)).M
        assert np.max(np.abs(M - M.T)) < 1e-15
        assert np.linalg.eigvalsh(M).min() > 0.0
        mxx.append(M[0, 0])
    # The coupling the DOB removes: M_x is not diagonal, and M_xx changes across the workspace.
    assert abs(DEVICE.terms(np.zeros(6), np.zeros(6)).M[0, 4]) > 1e-3
    assert max(mxx) - min(mxx) > 1e-3


def test_coriolis_and_gravity_are_lagranges():
    """V = M' q' - dT/dq and G = dU/dq, by finite differences of the energies."""
    h = 1e-6
    for q in random_poses(5):
        qd = RNG.uniform(-1, 1, 6) * np.array([0.2, 0.2, 0.2, 2.0, 2.0, 2.0])
        t = DEVICE.terms(q, qd)

        def kinetic(q_, qd_=qd):
            return 0.5 * qd_ @ DEVICE.terms(q_, qd_).M @ qd_

        M_dot = (DEVICE.terms(q + h * qd, qd).M - DEVICE.terms(q - h * qd, qd).M) / (2 * h)
        dT = np.array([(kinetic(q + h * e) - kinetic(q - h * e)) / (2 * h) for e in np.eye(6)])
        assert np.max(np.abs(t.V - (M_dot @ qd - dT))) < 1e-8 * max(1.0, np.abs(t.V).max())
        dU = np.array([(DEVICE.potential(q + h * e) - DEVICE.potential(q - h * e)) / (2 * h)
                       for e in np.eye(6)])
        assert np.max(np.abs(t.G - dU)) < 1e-8


def test_home_pose_nominal_model_is_the_papers():
    t = DEVICE.terms(np.zeros(6), np.zeros(6))
    B = plant().p.b_leg * t.J.T @ t.J
    assert t.M[0, 0] == pytest.approx(0.6576, rel=1e-5)
    assert B[0, 0] == pytest.approx(1.566, rel=1e-5)
    for k, a in enumerate(AXES):
        assert t.M[k, k] == pytest.approx(HOME_MASS[a], rel=1e-5)
        assert B[k, k] == pytest.approx(HOME_DAMPING[a], rel=1e-5)
    # Gravity on the tilted device: the x actuators must supply +0.5 N (a -0.5 N load).
    assert t.G[0] == pytest.approx(0.5, abs=1e-4)


def _run(p: Plant6DOF, seconds: float, dt: float = 1e-3, u=(0.0,) * 12):
    for k in range(round(seconds / dt)):
        p.advance(k * dt, dt, u)


@pytest.mark.slow
def test_energy_is_conserved_without_friction_and_damping():
    q0 = np.array([0.005, -0.004, 0.003, 0.03, -0.02, 0.04])
    # Without gravity and friction a trajectory sped up k times is the same path in 1/k of
    # the time: 1 s at these rates covers what 10 s at a tenth of them would.
    qd0 = np.array([0.02, 0.01, -0.015, 0.1, 0.12, -0.08])
    p = plant(b_leg=0.0, f_coulomb=0.0, g_x=0.0, g_y=0.0, g_z=0.0,
              **{f"x0_{a}": q0[k] for k, a in enumerate(AXES)},
              **{f"v0_{a}": qd0[k] for k, a in enumerate(AXES)})
    e0 = p.device.energy(p.q, p.qd)
    _run(p, 1.0)
    assert np.max(np.abs(p.q - q0)) > 5e-3  # it did move through the workspace
    assert abs(p.device.energy(p.q, p.qd) - e0) < 1e-6 * e0

    g = plant(b_leg=0.0, f_coulomb=0.0)  # falling under gravity: T + U constant
    _run(g, 0.2)
    assert abs(g.device.energy(g.q, g.qd)) < 1e-6 * abs(g.device.potential(g.q))


def test_massless_legs_platform_falls_freely():
    p = plant(piston_mass=0.0, cylinder_mass=0.0, actuator_mass=0.0, b_leg=0.0)
    _run(p, 0.3)
    t = 0.3
    g = np.array([p.p.g_x, p.p.g_y, p.p.g_z])
    assert np.max(np.abs(p.q[:3] - 0.5 * g * t * t)) < 1e-12
    assert np.max(np.abs(p.q[3:])) < 1e-12


def test_falls_as_the_model_predicts():
    """With leg inertia the fall is the model's ODE, solved here to 1e-12 by DOP853."""
    p = plant(b_leg=0.3)

    def f(_, y):
        return np.concatenate((y[6:], p.acceleration(y[:6], y[6:], np.zeros(6))[0]))

    ref = solve_ivp(f, (0.0, 0.3), np.zeros(12), method="DOP853", rtol=1e-12, atol=1e-14)
    _run(p, 0.3)
    assert np.max(np.abs(p.q - ref.y[:6, -1])) < 1e-9
    assert np.max(np.abs(p.qd - ref.y[6:, -1])) < 1e-8


def test_result_does_not_depend_on_how_the_master_splits_time():
    u = (0.3, -0.2, 1.0, 0.01, -0.02, 0.005, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    one, two = plant(), plant()
    for k in range(20):
        one.advance(k * 2e-3, 2e-3, u)
        two.advance(k * 2e-3, 1e-3, u)
        two.advance(k * 2e-3 + 1e-3, 1e-3, u)
    assert np.array_equal(one.q, two.q) and np.array_equal(one.qd, two.qd)
    fine = plant()
    for k in range(40):
        fine.advance(k * 1e-3, 1e-3, u)
    whole = plant()
    whole.advance(0.0, 0.04, u)  # one step of 40 ms: 40 sub-steps of 1 ms
    assert np.max(np.abs(whole.q - fine.q)) < 1e-14
    # Sub-steps that differ (27 of 1.48 ms): RK4's own tolerance, documented as 1e-9 m.
    coarse = plant(internal_step=1.5e-3)
    coarse.advance(0.0, 0.04, u)
    assert np.max(np.abs(coarse.q - fine.q)) < 1e-9


def test_six_axis_channels_are_the_one_dof_components():
    wall6 = VirtualWall6(VirtualWall6.Params())
    dob6 = DisturbanceObserver6(DisturbanceObserver6.Params())
    assert wall6.p.K_x == 200.0 and wall6.p.B_x == 1.0
    assert {row.name: row.unit for row in VirtualWall6.OUTPUTS}["F_rx"] == "N.m"
    assert dob6.p.M_n_rz == HOME_MASS["rz"]
    u = RNG.normal(size=len(dob6.INPUTS)).tolist()
    for k, a in enumerate(AXES):
        one = DisturbanceObserver(DisturbanceObserver.Params(
            M_n=HOME_MASS[a], B_n=HOME_DAMPING[a], order=1, cutoff=60.0))
        one.advance(0.0, 1e-3, u[k::6])
        one_wall = VirtualWall(VirtualWall.Params(K=getattr(wall6.p, f"K_{a}"),
                                                  B=getattr(wall6.p, f"B_{a}")))
        assert wall6.outputs(0.0, u[:12])[k] == one_wall.outputs(0.0, u[:12][k::6])[0]
        if k == 0:
            first = one
    dob6.advance(0.0, 1e-3, u)
    assert dob6.outputs(1e-3, u)[0] == first.outputs(1e-3, u[0::6])[0]
