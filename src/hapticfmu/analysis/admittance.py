"""Transmitted admittance Yt (F_h -> v) of the haptic loop, continuous (Eq. 9/10) and exact.

The *exact sampled-data* admittance is the discrete-time map from the operator force sample
F_h[k] (held over the step, as the operator FMU provides it) to the sampled velocity v[k], for
the loop exactly as the Gauss-Seidel co-simulation runs it: the plant's ZOH discretization, the
wall and controller acting on x_k, v_k, and the DOB's own discrete recursion
(hapticfmu.models.dob) with its Q sections and one-sample-late estimate.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import expm as _expm

from .loop import LoopParams
from .matrices import loop_matrices

if TYPE_CHECKING:
    import control


def sampled_data_arrays(p: LoopParams,
                        command_input: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sampled_data_loop``'s A, B, C as arrays: for the callers that need no
    control.StateSpace (importing python-control is ~1.5 s of a command's start, and building
    one costs more than the matrices).

    Parameters
    ----------
    p : LoopParams
        The loop.
    command_input : bool
        As ``sampled_data_loop``.

    Returns
    -------
    (ndarray, ndarray, ndarray)
        A (n, n), B (n, 1 or 2), C (2, n).
    """
    A, B, C = loop_matrices(p, command_input, expm=_expm)
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float), np.asarray(C, dtype=float)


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
    import control

    A, B, C = sampled_data_arrays(p, command_input)
    return control.ss(A, B, C, np.zeros((2, B.shape[1])), p.T)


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
    A, B, C = sampled_data_arrays(p)
    z = np.exp(1j * np.atleast_1d(np.asarray(omega, dtype=float)) * p.T)
    return discrete_response(A, B[:, 0], C[1], z)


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
