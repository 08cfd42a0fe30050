"""The virtual coupling's two-port (hapticfmu.analysis.two_port) against the device, coupling
and tool written out here, and Llewellyn's absolute stability on either side of it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.linalg import expm

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.loop import Coupling
from hapticfmu.analysis.two_port import admittance_parameters, llewellyn

M, B_DEV, T = 0.6576, 1.566, 1e-3


def written_out(K_vc: float, B_vc: float, m_e: float, omega: np.ndarray) -> np.ndarray:
    """State (x, v, x_e, v_e); the coupling's force from x_k, v_k, x_e, v_e held over the
    step on the device; the tool moved exactly with x_k, v_k and F_e held (one expm)."""
    a = B_DEV / M
    e = math.exp(-a * T)
    phi_d = np.array([[1.0, (1 - e) / a], [0.0, e]])
    gam_d = np.array([(T - (1 - e) / a) / B_DEV, (1 - e) / B_DEV])
    block = np.zeros((5, 5))
    block[0, 1] = 1.0
    block[1] = [-K_vc / m_e, -B_vc / m_e, K_vc / m_e, B_vc / m_e, 1.0 / m_e]
    tool = expm(block * T)[:2]  # over (x_e, v_e, x, v, F_e)
    coupling = np.array([-K_vc, -B_vc, K_vc, B_vc])  # F_c over (x, v, x_e, v_e)
    A = np.zeros((4, 4))
    A[:2, :2] = phi_d
    A[:2] += np.outer(gam_d, coupling)
    A[2:] = np.column_stack([tool[:, 2], tool[:, 3], tool[:, 0], tool[:, 1]])
    B = np.zeros((4, 2))
    B[:2, 0] = gam_d
    B[2:, 1] = tool[:, 4]
    rows = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    C, D = (rows @ A - rows) / T, rows @ B / T
    return np.array([C @ np.linalg.solve(np.exp(1j * w * T) * np.eye(4) - A, B) + D
                     for w in omega])


def test_the_two_port_is_the_written_out_device_coupling_and_tool():
    p = LoopParams(coupling=Coupling(K_vc=1000.0, B_vc=1.0, m_e=0.05))
    omega = np.array([1.0, 30.0, 300.0, 3000.0])
    np.testing.assert_allclose(admittance_parameters(p, omega), written_out(1000.0, 1.0, 0.05,
                                                                            omega),
                               rtol=1e-8)


def test_llewellyn_holds_for_the_paper_coupling_and_fails_for_a_stiff_one():
    p = LoopParams(coupling=Coupling(K_vc=1000.0, B_vc=1.0, m_e=0.05))
    assert llewellyn(p).absolutely_stable
    stiff = llewellyn(replace(p, coupling=replace(p.coupling, K_vc=4000.0)))
    assert not stiff.absolutely_stable and stiff.re_y11 < 0.0
