"""Transmitted admittance Yt (F_h -> v) of the haptic loop, continuous (Eq. 9/10) and exact.

The *exact sampled-data* admittance is the discrete-time map from the operator force sample
F_h[k] (held over the step, as the operator FMU provides it) to the sampled velocity v[k], for
the loop exactly as the Gauss-Seidel co-simulation runs it: the plant's ZOH discretization, the
wall and controller acting on x_k, v_k, and the DOB's own discrete recursion
(hapticfmu.models.dob) with its Q sections and one-sample-late estimate.
"""

from __future__ import annotations

import math
from dataclasses import replace

import control
import numpy as np

from .coupling import coupled_loop
from .loop import LoopParams


def _plant_discrete(p: LoopParams) -> tuple[np.ndarray, np.ndarray]:
    plant = control.ss([[0.0, 1.0], [0.0, -p.b / p.m]], [[0.0], [1.0 / p.m]], np.eye(2),
                       np.zeros((2, 1)))
    d = plant.sample(p.T, method="zoh")
    return np.asarray(d.A), np.asarray(d.B)[:, 0]


def sampled_data_loop(p: LoopParams, command_input: bool = False) -> control.StateSpace:
    """The closed loop as a discrete state space, input F_h [N], outputs (x [m], v [m/s]).

    Gauss-Seidel: state x, v, the Q sections q_1..q_n, the DOB's previous velocity and applied
    force, x_{k-1} for backward-difference velocities, each component's previous filtered
    velocity v^_{k-1} (unused where its filter is off), and the d commands the DAC holds back
    (``p.delay``): the plant gets the force computed d samples earlier. Jacobi (``p.master``):
    the force that reaches the plant is computed from x_{k-4}, v_{k-4} (wall) and x_{k-3}, v_{k-3}
    (controller); modelled for the DOB off and the sampled velocity, the cases where the FMUs'
    outputs between steps do not depend on inputs extrapolated over the step.

    Parameters
    ----------
    p : LoopParams
        The loop.
    command_input : bool
        Add a second input: a force added to the wall's, into the controller (what a virtual
        coupling puts there, ``hapticfmu.analysis.coupling``).

    Returns
    -------
    control.StateSpace
        Discrete (sample time ``p.T``), one input (two with ``command_input``), two outputs.

    Raises
    ------
    NotImplementedError
        A Jacobi loop with the DOB on or a backward-difference velocity.
    """
    if p.coupling is not None:
        if command_input:
            raise NotImplementedError("the coupled loop is modelled without a command input")
        device = sampled_data_loop(replace(p, K=0.0, B=0.0, wall_fc=0.0, coupling=None),
                                   command_input=True)
        A, B, C = coupled_loop(np.asarray(device.A), np.asarray(device.B),
                               np.asarray(device.C), p)
        return control.ss(A, B[:, None], C, np.zeros((2, 1)), p.T)
    if p.master == "jacobi":
        if command_input:
            raise NotImplementedError("the Jacobi loop is modelled without a command input")
        return _jacobi_loop(p)
    Ad, Bd = _plant_discrete(p)
    n = p.order
    size = 8 + n + p.delay
    commands = [8 + n + i for i in range(p.delay)]  # the DAC's pending c_{k-1}..c_{k-d}
    iv_prev, iu_prev, ix_prev = 2 + n, 3 + n, 4 + n
    filtered_prev = {"wall": 5 + n, "controller": 6 + n, "dob": 7 + n}  # each v^_{k-1}
    sampled_v = np.zeros(size)
    sampled_v[1] = 1.0
    difference_v = np.zeros(size)
    difference_v[0], difference_v[ix_prev] = 1.0 / p.T, -1.0 / p.T

    def velocity(backward_difference: bool, cutoff_hz: float, role: str) -> np.ndarray:
        """The row giving the velocity a component uses at t_k (see models/base.py)."""
        raw = difference_v if backward_difference else sampled_v
        if cutoff_hz <= 0.0:
            return raw
        a = math.exp(-2.0 * math.pi * cutoff_hz * p.T)
        row = (1.0 - a) * raw
        row[filtered_prev[role]] += a
        return row

    v_wall = velocity(p.wall_bd, p.wall_fc, "wall")
    v_ctrl = velocity(p.controller_bd, p.controller_fc, "controller")
    v_dob = velocity(p.dob_bd, p.dob_fc, "dob")
    # DOB raw estimate of the disturbance over the previous interval (see models/dob.py)
    if p.B_n > 0.0:
        a = math.exp(-p.B_n * p.T / p.M_n)
        c = p.B_n / -math.expm1(-p.B_n * p.T / p.M_n)
    else:
        a, c = 1.0, p.M_n / p.T
    aq = math.exp(-p.T * 2.0 * math.pi * p.cutoff)
    raw = c * v_dob
    raw[iv_prev] -= c * a
    raw[iu_prev] -= 1.0
    sections = []
    s = raw
    for i in range(n):
        q_row = np.zeros(size)
        q_row[2 + i] = aq
        s = q_row + (1.0 - aq) * s
        sections.append(s)
    d_hat = sections[-1]
    command = -p.B * v_wall - p.Bc * v_ctrl
    command[0] -= p.K + p.Kc
    force = command - d_hat if p.dob else command
    applied = force
    if p.delay:
        applied = np.zeros(size)
        applied[commands[-1]] = 1.0
    A = np.zeros((size, size))
    A[0:2, 0:2] = Ad
    A[0:2, :] += np.outer(Bd, applied)
    if p.delay:
        A[commands[0]] = force
        for newer, older in zip(commands, commands[1:]):
            A[older, newer] = 1.0
    for i, row in enumerate(sections):
        A[2 + i] = row
    A[iv_prev] = v_dob
    A[iu_prev] = force
    A[ix_prev, 0] = 1.0
    for role, row in (("wall", v_wall), ("controller", v_ctrl), ("dob", v_dob)):
        A[filtered_prev[role]] = row
    B = np.zeros((size, 2 if command_input else 1))
    B[0:2, 0] = Bd
    B[iu_prev, 0] = 1.0
    if command_input:  # enters as the command does: into the DAC (or its queue) and the DOB
        B[iu_prev, 1] = 1.0
        if p.delay:
            B[commands[0], 1] = 1.0
        else:
            B[0:2, 1] = Bd
    C = np.zeros((2, size))
    C[0, 0], C[1, 1] = 1.0, 1.0
    return control.ss(A, B, C, np.zeros((2, B.shape[1])), p.T)


def _jacobi_loop(p: LoopParams) -> control.StateSpace:
    if (p.dob or p.wall_bd or p.controller_bd or p.wall_fc > 0.0 or p.controller_fc > 0.0
            or p.delay):
        raise NotImplementedError("the Jacobi loop is modelled with the DOB off, the "
                                  "sampled, unfiltered velocity and no DAC delay only")
    Ad, Bd = _plant_discrete(p)
    size = 2 + 8  # x, v, then (x, v) one to four steps back
    A = np.zeros((size, size))
    A[0:2, 0:2] = Ad
    back = {d: 2 + 2 * (d - 1) for d in (1, 2, 3, 4)}  # index of x_{k-d}; v follows
    force = np.zeros(size)
    force[back[4]], force[back[4] + 1] = -p.K, -p.B
    force[back[3]] -= p.Kc
    force[back[3] + 1] -= p.Bc
    A[0:2, :] += np.outer(Bd, force)
    A[back[1], 0], A[back[1] + 1, 1] = 1.0, 1.0
    for d in (2, 3, 4):
        A[back[d], back[d - 1]], A[back[d] + 1, back[d - 1] + 1] = 1.0, 1.0
    B = np.zeros((size, 1))
    B[0:2, 0] = Bd
    C = np.zeros((2, size))
    C[0, 0], C[1, 1] = 1.0, 1.0
    return control.ss(A, B, C, np.zeros((2, 1)), p.T)


def sampled_data_admittance(p: LoopParams, omega: np.ndarray) -> np.ndarray:
    """Yt(e^{j omega T}) of the exact sampled-data loop.

    Parameters
    ----------
    p : LoopParams
        The loop.
    omega : array_like
        Frequencies [rad/s], up to the Nyquist frequency pi/T.

    Returns
    -------
    ndarray of complex
        V/F_h [m/(N s)] at each frequency.
    """
    loop = sampled_data_loop(p)
    z = np.exp(1j * np.atleast_1d(np.asarray(omega, dtype=float)) * p.T)
    return discrete_response(np.asarray(loop.A), np.asarray(loop.B)[:, 0],
                             np.asarray(loop.C)[1], z)


def discrete_response(A: np.ndarray, B: np.ndarray, C: np.ndarray, z: np.ndarray) -> np.ndarray:
    """C (zI - A)^-1 B at every z, through the eigenvalues of A (vectorized over z).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B, C : ndarray, shape (n,)
        A single-input, single-output discrete state space.
    z : ndarray of complex
        The points of the z plane.

    Returns
    -------
    ndarray of complex
        The transfer function at each ``z``.
    """
    eigenvalues, vectors = np.linalg.eig(A)
    left = C @ vectors
    right = np.linalg.solve(vectors, B)
    return (left * right) @ (1.0 / (z[None, :] - eigenvalues[:, None]))


def continuous_admittance(p: LoopParams, omega: np.ndarray) -> np.ndarray:
    """Eq. 10: Yt = P / (1 + ZOH P (V + C)), the paper's continuous-time model.

    P = 1/(ms + b), V = (K + Bs)/s, C = Bc + Kc/s and ZOH(s) = (1 - e^{-sT})/(sT) (unity DC
    gain, -90 deg at Nyquist). With Bc = Kc = 0 it is Eq. 9. The DOB does not appear: with a
    matching nominal model it leaves P as it is.

    Parameters
    ----------
    p : LoopParams
        The loop.
    omega : array_like
        Frequencies [rad/s].

    Returns
    -------
    ndarray of complex
        Yt [m/(N s)] at each frequency.
    """
    s = 1j * np.asarray(omega, dtype=float)
    P = 1.0 / (p.m * s + p.b)
    V = (p.K + p.B * s) / s
    C = p.Bc + p.Kc / s
    zoh = (1.0 - np.exp(-s * p.T)) / (s * p.T)
    return P / (1.0 + zoh * P * (V + C))


def virtual_admittance(p: LoopParams, omega: np.ndarray, reading: str = "wall") -> np.ndarray:
    """Yv, the admittance the operator should feel.

    Parameters
    ----------
    p : LoopParams
        The loop.
    omega : array_like
        Frequencies [rad/s].
    reading : {"wall", "paper"}
        ``"wall"``: the virtual wall's own admittance s/(Bs + K), the inverse of V(s);
        ``"paper"``: Yv = s/(Bc s + Kc), exactly as the paper's text after Eq. 12 writes it.

    Returns
    -------
    ndarray of complex
        Yv [m/(N s)] at each frequency.
    """
    damping, stiffness = virtual_coefficients(p, reading)
    s = 1j * np.asarray(omega, dtype=float)
    return s / (damping * s + stiffness)


def virtual_coefficients(p: LoopParams, reading: str = "wall") -> tuple[float, float]:
    """(damping, stiffness) of Yv = s/(damping s + stiffness) under ``reading`` (see
    ``virtual_admittance``); ValueError for an unknown reading."""
    if reading == "wall":
        return p.B, p.K
    if reading == "paper":
        return p.Bc, p.Kc
    raise ValueError(f"unknown Yv reading '{reading}' (wall or paper)")
