"""Kinematics and dynamics of a 6-UPS Stewart–Gough platform, in the pose coordinates of Eq. 2.

Pose q = (x, y, z, rx, ry, rz): the platform origin's displacement from the home pose in base
axes [m], and roll-pitch-yaw angles R = Rz(rz) Ry(ry) Rx(rx) [rad]. The angles are a minimal
parameterization that is singular only at ry = ±90°, far outside any haptic workspace, and at
the home pose their rates equal the angular velocity, so the rotational "wrench" components are
plain torques there. Generalized forces are conjugate to q (Eq. 2's F).

Bodies (every one a rigid body or a point mass whose position is a function of q, so the
equations below are exact Lagrange/Kane equations and conserve energy):

- platform: mass, inertia tensor about its centre of mass, centre of mass offset in body axes;
- per leg, the piston (lumped at the platform joint), the cylinder (a point mass on the leg axis
  at a fixed distance from the base universal joint: it swings with the leg) and the actuator's
  reflected inertia along the leg (kinetic energy m_a l'^2 / 2);
- viscous and Coulomb friction at each prismatic actuator, Coulomb regularized by tanh(l'/v_s).

Every body's acceleration is J q'' + a0(q, q'), so M(q) = sum J^T m J and the Coriolis and
centrifugal term V(q, q') = sum J^T m a0, both computed in closed form for all legs at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .stewart_layout import Geometry, MassProperties, joint_coordinates

__all__ = ["Geometry", "MassProperties", "StewartGough", "Terms", "joint_positions"]


def joint_positions(g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Base joints B_i (base frame) and platform joints a_i (platform frame), as arrays."""
    base, platform = joint_coordinates(g)
    return np.array(base), np.array(platform)


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    ca, sa, cb, sb, cg, sg = (math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry),
                              math.cos(rz), math.sin(rz))
    return np.array([[cb * cg, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
                     [cb * sg, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa],
                     [-sb, cb * sa, cb * ca]])


def _rate_matrix(ry: float, rz: float) -> np.ndarray:
    """E with omega = E (rx', ry', rz') for R = Rz Ry Rx (world-frame angular velocity)."""
    cb, sb, cg, sg = math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    return np.array([[cb * cg, -sg, 0.0], [cb * sg, cg, 0.0], [-sb, 0.0, 1.0]])


def _rate_bias(ry: float, rz: float, rate: np.ndarray) -> np.ndarray:
    """E' (rx', ry', rz'): the angular acceleration when the angle accelerations are zero."""
    cb, sb, cg, sg = math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    da, db, dg = rate
    return np.array([(-sb * db * cg - cb * sg * dg) * da - cg * dg * db,
                     (-sb * db * sg + cb * cg * dg) * da - sg * dg * db,
                     -cb * db * da])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b of (n, 3) arrays (np.cross costs ~25 us a call at these sizes)."""
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty(a.shape)
    out[:, 0] = a1 * b2 - a2 * b1
    out[:, 1] = a2 * b0 - a0 * b2
    out[:, 2] = a0 * b1 - a1 * b0
    return out


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]))


@dataclass
class Terms:
    """The terms of Eq. 2 at one (q, q'), with F = M q'' + V + G + B q' + H."""

    M: np.ndarray  # (6, 6)
    V: np.ndarray  # Coriolis and centrifugal
    G: np.ndarray  # gravity loading (the generalized force the actuators must supply)
    J: np.ndarray  # leg Jacobian: l' = J q'
    lengths: np.ndarray
    length_rates: np.ndarray


class StewartGough:
    """A Stewart–Gough platform: inverse and forward kinematics, Jacobian and Eq. 2's terms."""

    def __init__(self, geometry: Geometry, masses: MassProperties,
                 gravity: tuple[float, float, float]) -> None:
        self.geometry = geometry
        self.masses = masses
        self.base, self.anchors = joint_positions(geometry)
        self.home = np.array([0.0, 0.0, geometry.home_height])
        self.gravity = np.array(gravity, dtype=float)
        self._inertia_body = np.diag(masses.platform_inertia)
        self._com_body = np.array(masses.platform_com, dtype=float)
        self._home_potential = 0.0
        self._home_potential = self.potential(np.zeros(6))

    # --- kinematics -------------------------------------------------------------------------
    def leg_vectors(self, q: np.ndarray) -> np.ndarray:
        R = rotation(q[3], q[4], q[5])
        return self.home + q[:3] + self.anchors @ R.T - self.base

    def inverse_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Leg lengths at pose q."""
        s = self.leg_vectors(np.asarray(q, dtype=float))
        return np.sqrt(_dot_rows(s, s))

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J with l' = J q': row i is (u_i, ((R a_i) x u_i) E)."""
        q = np.asarray(q, dtype=float)
        r = self.anchors @ rotation(q[3], q[4], q[5]).T
        s = self.home + q[:3] + r - self.base
        u = s / np.sqrt(_dot_rows(s, s))[:, None]
        return np.hstack((u, _cross(r, u) @ _rate_matrix(q[4], q[5])))

    def forward_kinematics(self, lengths: np.ndarray, guess: np.ndarray | None = None,
                           tol: float = 1e-13, max_iter: int = 50) -> np.ndarray:
        """The pose with these leg lengths (Newton from ``guess``, default home)."""
        lengths = np.asarray(lengths, dtype=float)
        q = np.zeros(6) if guess is None else np.array(guess, dtype=float)
        for _ in range(max_iter):
            residual = self.inverse_kinematics(q) - lengths
            if np.max(np.abs(residual)) < tol:
                return q
            q = q - np.linalg.solve(self.jacobian(q), residual)
        raise ValueError(f"forward kinematics did not converge for leg lengths {lengths}")

    # --- dynamics ---------------------------------------------------------------------------
    def terms(self, q: np.ndarray, qd: np.ndarray) -> Terms:
        mp = self.masses
        R = rotation(q[3], q[4], q[5])
        E = _rate_matrix(q[4], q[5])
        w = E @ qd[3:]
        w_dot0 = _rate_bias(q[4], q[5], qd[3:])
        pd = qd[:3]

        # Platform joints P_i = p + r_i: velocity pd + w x r_i, J_P = [I, A_i], A_i = -[r_i]x E.
        r = self.anchors @ R.T
        s = self.home + q[:3] + r - self.base
        lengths = np.sqrt(_dot_rows(s, s))
        u = s / lengths[:, None]
        A = -_skew_rows(r) @ E  # (6, 3, 3)
        w_x_r = r @ _skew(w).T
        P_dot = pd + w_x_r
        P_acc0 = r @ _skew(w_dot0).T + w_x_r @ _skew(w).T

        # Legs: l' = u.P', J = (u, (r x u) E); l''0 = u.P''0 + (|P'|^2 - l'^2)/l.
        J = np.hstack((u, _cross(r, u) @ E))
        l_dot = _dot_rows(u, P_dot)
        l_acc0 = _dot_rows(u, P_acc0) + (_dot_rows(P_dot, P_dot)
                                                    - l_dot * l_dot) / lengths
        # Cylinder at B_i + c u_i: velocity (c/l)(I - u u^T) P', acceleration c u''0.
        k = mp.cylinder_offset / lengths
        u_dot = (P_dot - u * l_dot[:, None]) / lengths[:, None]
        u_acc0 = (P_acc0 - u * l_acc0[:, None] - 2.0 * u_dot * l_dot[:, None]) / lengths[:, None]

        # Joint-attached point masses: piston at P_i (m_p I) and cylinder (m_c k^2 (I - u u^T)),
        # W_i the 3x3 mass each P_i sees; sum J_P^T W J_P in blocks.
        uu = u[:, :, None] * u[:, None, :]
        wc = mp.cylinder_mass * k * k
        W = (mp.piston_mass + wc)[:, None, None] * np.eye(3) - wc[:, None, None] * uu
        WA = W @ A
        M = np.empty((6, 6))
        M[:3, :3] = W.sum(axis=0)
        M[:3, 3:] = WA.sum(axis=0)
        M[3:, :3] = M[:3, 3:].T
        M[3:, 3:] = np.einsum("nji,njk->ik", A, WA)
        # Joint-referred accelerations and forces f_i at P_i: sum J_P^T f = (sum f, E^T sum r x f).
        f_inertial = mp.piston_mass * P_acc0 + (mp.cylinder_mass * k)[:, None] * _projected(
            u, mp.cylinder_offset * u_acc0)
        f_gravity = mp.piston_mass * self.gravity + (mp.cylinder_mass * k)[:, None] * (
            self.gravity - u * (u @ self.gravity)[:, None])
        V = _joint_generalized(f_inertial, r, E)
        Qg = _joint_generalized(f_gravity, r, E)

        # Actuator reflected inertia along each leg.
        M += mp.actuator_mass * (J.T @ J)
        V += mp.actuator_mass * (J.T @ l_acc0)

        self._add_platform(M, V, Qg, R, E, w, w_dot0)
        return Terms(M=M, V=V, G=-Qg, J=J, lengths=lengths, length_rates=l_dot)

    def _add_platform(self, M: np.ndarray, V: np.ndarray, Qg: np.ndarray, R: np.ndarray,
                      E: np.ndarray, w: np.ndarray, w_dot0: np.ndarray) -> None:
        """The platform's terms added in place: its centre of mass c = p + R c_b, and its
        rotation about it."""
        rc = R @ self._com_body
        Ac = -_skew(rc) @ E
        ac0 = _cross3(w_dot0, rc) + _cross3(w, _cross3(w, rc))
        Iw = R @ self._inertia_body @ R.T
        m = self.masses.platform_mass
        M[:3, :3] += m * np.eye(3)
        M[:3, 3:] += m * Ac
        M[3:, :3] += m * Ac.T
        M[3:, 3:] += m * (Ac.T @ Ac) + E.T @ Iw @ E
        V[:3] += m * ac0
        V[3:] += m * (Ac.T @ ac0) + E.T @ (Iw @ w_dot0 + _cross3(w, Iw @ w))
        Qg[:3] += m * self.gravity
        Qg[3:] += m * (Ac.T @ self.gravity)

    def energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """Kinetic plus gravitational potential energy (zero potential at the home pose)."""
        t = self.terms(q, qd)
        return 0.5 * qd @ t.M @ qd + self.potential(q)

    def potential(self, q: np.ndarray) -> float:
        mp = self.masses
        R = rotation(q[3], q[4], q[5])
        r = self.anchors @ R.T
        s = self.home + q[:3] + r - self.base
        u = s / np.sqrt(_dot_rows(s, s))[:, None]
        heights = (mp.platform_mass * (self.home + q[:3] + R @ self._com_body)
                   + mp.piston_mass * (self.home + q[:3] + r).sum(axis=0)
                   + mp.cylinder_mass * (self.base + mp.cylinder_offset * u).sum(axis=0))
        return -float(self.gravity @ heights) - self._home_potential


def _dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(axis=1)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _skew_rows(v: np.ndarray) -> np.ndarray:
    out = np.zeros((v.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return out


def _projected(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(I - u u^T) v row by row."""
    return v - u * _dot_rows(u, v)[:, None]


def _joint_generalized(f: np.ndarray, r: np.ndarray, E: np.ndarray) -> np.ndarray:
    """sum_i J_P,i^T f_i for forces f_i at the platform joints."""
    out = np.empty(6)
    out[:3] = f.sum(axis=0)
    out[3:] = E.T @ _cross(r, f).sum(axis=0)
    return out
