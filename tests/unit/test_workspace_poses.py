"""The workspace's poses (hapticfmu.analysis.poses): the grid, the legs' reach, and each axis's
mass and damping, checked against a Lagrangian of the device written out here."""

from __future__ import annotations

import decimal
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hapticfmu.analysis.poses import HALF_WIDTHS, axis_models, pose_grid, pose_name, reach
from hapticfmu.models.axis_names import AXES, HOME_DAMPING, HOME_MASS
from hapticfmu.models.plant6 import Plant6DOFParams, device
from hapticfmu.models.stewart_layout import joint_coordinates

PARAMS = Plant6DOFParams()
DEVICE = device(PARAMS)
OFF_HOME = np.array([0.012, -0.008, 0.015, 0.10, -0.07, 0.05])


def _half_unit(value: float) -> float:
    """Half a unit in the last decimal a constant is written with."""
    return 0.5 * 10.0 ** decimal.Decimal(repr(value)).as_tuple().exponent


def test_the_locked_reduction_at_home_is_home_mass_and_damping():
    models = axis_models(DEVICE, PARAMS.b_leg, np.zeros(6))
    for axis in AXES:
        assert abs(models[axis].m_locked - HOME_MASS[axis]) <= _half_unit(HOME_MASS[axis])
        assert abs(models[axis].b_locked - HOME_DAMPING[axis]) <= _half_unit(HOME_DAMPING[axis])


def test_the_free_reduction_is_the_axis_admittance_at_high_frequency():
    """With the other axes free, 1/Y_ii(jw) of the 6x6 (M jw + B)^-1 tends to m jw + b."""
    t = DEVICE.terms(OFF_HOME, np.zeros(6))
    B = PARAMS.b_leg * t.J.T @ t.J
    models = axis_models(DEVICE, PARAMS.b_leg, OFF_HOME)
    w = 1e5
    impedance = 1.0 / np.diag(np.linalg.inv(1j * w * t.M + B))
    for i, axis in enumerate(AXES):
        assert impedance[i].imag / w == pytest.approx(models[axis].m_free, rel=1e-6)
        assert impedance[i].real == pytest.approx(models[axis].b_free, rel=1e-3)
        assert models[axis].m_free <= models[axis].m_locked  # freeing axes only lightens


def _bodies(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every point mass's position (platform centre of mass, pistons, cylinders), the platform's
    rotation and the leg lengths at pose q, from the geometry alone (scipy's rotations)."""
    base, anchors = (np.array(p) for p in joint_coordinates(DEVICE.geometry))
    R = Rotation.from_euler("ZYX", [q[5], q[4], q[3]]).as_matrix()  # Rz Ry Rx
    origin = np.array([0.0, 0.0, DEVICE.geometry.home_height]) + q[:3]
    joints = origin + anchors @ R.T
    legs = joints - base
    lengths = np.linalg.norm(legs, axis=1)
    cylinders = base + PARAMS.cylinder_offset * legs / lengths[:, None]
    com = origin + R @ np.array([0.0, 0.0, PARAMS.com_z])
    return np.vstack([com, joints, cylinders]), R, lengths


def test_mass_and_damping_matrices_off_home_equal_an_independent_lagrangian():
    """T = 1/2 q'^T M q' summed body by body, each body's velocity Jacobian by central
    differences of its position (and of the rotation for the platform's angular velocity)."""
    h = 1e-6
    masses = np.r_[PARAMS.platform_mass, np.full(6, PARAMS.piston_mass),
                   np.full(6, PARAMS.cylinder_mass)]
    columns = []
    for e in np.eye(6):
        (p_plus, R_plus, l_plus), (p_minus, R_minus, l_minus) = (
            _bodies(OFF_HOME + h * e), _bodies(OFF_HOME - h * e))
        R = _bodies(OFF_HOME)[1]
        spin = (R_plus - R_minus) / (2 * h) @ R.T  # [w]x per unit rate of this coordinate
        columns.append(((p_plus - p_minus) / (2 * h), np.array([spin[2, 1], spin[0, 2],
                                                                  spin[1, 0]]),
                        (l_plus - l_minus) / (2 * h)))
    linear = np.stack([c[0] for c in columns], axis=2)  # (body, 3, 6)
    angular = np.column_stack([c[1] for c in columns])  # (3, 6)
    legs = np.column_stack([c[2] for c in columns])  # (6, 6): dl/dq
    R = _bodies(OFF_HOME)[1]
    inertia = R @ np.diag([PARAMS.I_xx, PARAMS.I_yy, PARAMS.I_zz]) @ R.T
    M = (np.einsum("b,bki,bkj->ij", masses, linear, linear) + angular.T @ inertia @ angular
         + PARAMS.actuator_mass * legs.T @ legs)
    t = DEVICE.terms(OFF_HOME, np.zeros(6))
    assert np.max(np.abs(t.M - M)) < 1e-8 * np.max(np.abs(M))
    assert np.max(np.abs(PARAMS.b_leg * t.J.T @ t.J - PARAMS.b_leg * legs.T @ legs)) < 1e-8
    models = axis_models(DEVICE, PARAMS.b_leg, OFF_HOME)
    for i, axis in enumerate(AXES):
        assert models[axis].m_locked == pytest.approx(M[i, i], rel=1e-8)
        assert models[axis].m_free == pytest.approx(1.0 / np.linalg.inv(M)[i, i], rel=1e-8)
    assert abs(M[0, 0] - HOME_MASS["x"]) > 1e-4  # the pose is far enough to matter


def test_the_grid_is_home_the_axis_lines_and_the_corners():
    grid = pose_grid(levels=2)
    assert len(grid) == 1 + 6 * 2 * 2 + 8 + 8
    assert grid[0].name == "home" and not any(grid[0].q)
    names = {p.name for p in grid}
    assert {"x+20mm", "x-10mm", "ry-0.15rad", "rz+0.075rad", "x+20 y-20 z+20mm",
            "rx-0.075 ry+0.075 rz-0.075rad"} <= names
    assert pose_name((0.01, 0.0, 0.0, 0.0, -0.15, 0.0)) == "x+10mm ry-0.15rad"
    assert len(pose_grid(levels=1, corners=False)) == 13
    with pytest.raises(ValueError, match="levels 0"):
        pose_grid(levels=0)


def test_reach_refuses_beyond_the_stroke_and_ill_conditioned_poses():
    home = reach(DEVICE, np.zeros(6))
    assert home.reachable and home.why == "" and home.condition == pytest.approx(1.557, abs=1e-3)
    assert home.lengths == pytest.approx((0.1397092,) * 6, abs=1e-7)
    corner = reach(DEVICE, np.array(HALF_WIDTHS[:3] + (0.0,) * 3))
    assert not corner.reachable
    assert "beyond the stroke of +-20 mm" in corner.why and corner.why.startswith("leg ")
    travel = max(abs(v - 0.1397092) for v in corner.lengths)
    assert travel > 0.02 and math.isclose(travel, 0.0336, abs_tol=5e-4)
    assert reach(DEVICE, np.array(HALF_WIDTHS[:3] + (0.0,) * 3), stroke=0.04).reachable
    tight = reach(DEVICE, np.zeros(6), max_condition=1.5)
    assert not tight.reachable and "condition 1.56 > 1.5" in tight.why
