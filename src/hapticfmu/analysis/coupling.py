"""The loop with a virtual coupling (hapticfmu.models.coupling), exactly as co-simulated, and
the coupling's passivity.

The device loop is built without the wall (``sampled_data_loop(..., command_input=True)``);
the coupling's force F_k = -K_vc (x_k - x_e) - B_vc (v^_k - v_e) enters where the wall's did,
and the wall acts on the virtual tool (x_e, v_e), whose state moves over each step with x_k,
v^_k and the wall's force held.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from .bisection import narrow
from .energy import colgate_schenkel_required, energy_of_gain, nyquist_grid
from .loop import Coupling, LoopParams
from .matrices import tool_step as _tool_step


def tool_step(c: Coupling, T: float) -> tuple[np.ndarray, np.ndarray]:
    """The virtual tool's exact step (the matrix exponential, scipy's, as the FMU takes it).

    Parameters
    ----------
    c : Coupling
        The coupling.
    T : float
        The step [s].

    Returns
    -------
    (ndarray, ndarray)
        Phi (2 x 2) over (x_e, v_e) and Gamma (2 x 3) over the held (x, v^, F_env).
    """
    return _tool_step(c, T, expm)


def _coupling_of(p: LoopParams) -> Coupling:
    if p.coupling is None:
        raise ValueError("the loop has no virtual coupling (LoopParams.coupling is None)")
    return p.coupling


def coupling_margin(p: LoopParams, backward_difference: bool, points: int = 20000) -> float:
    """Colgate & Schenkel's margin for the coupling alone, the device side of Adams &
    Hannaford's two-port: min over w of b - T/(2(1 - cos wT)) Re{(1 - e^{-jwT}) G}, with
    G = K_vc + B_vc D the coupling's force per position held to a fixed tool, plus the
    controller's Kc + Bc D (its own velocity) where the loop has one.

    Parameters
    ----------
    p : LoopParams
        The loop with its coupling.
    backward_difference : bool
        The coupling's velocity: the backward difference of x, else the sampled velocity.
    points : int
        Frequencies tried up to Nyquist.

    Returns
    -------
    float
        [N s/m]; for the backward difference b - K_vc T/2 - |B_vc|. >= 0: the display is
        passive with any passive environment behind the coupling.
    """
    c = _coupling_of(p)
    if p.controller_fc > 0.0 and p.Bc:
        raise NotImplementedError("the coupling's margin is modelled with an unfiltered "
                                  "controller velocity")
    w = nyquist_grid(p, points)
    theta = w * p.T
    bd = (1.0 - np.exp(-1j * theta)) / p.T
    d = bd if backward_difference else 1j * w
    g = c.K_vc + c.B_vc * d + p.Kc + p.Bc * (bd if p.controller_bd else 1j * w)
    return float(np.min(p.b - colgate_schenkel_required(p, theta, g)))


def _tool_and_wall(p: LoopParams) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the virtual tool with the wall on it, state (x_e, v_e, x_e,{k-1}), driven by
    the device's sampled (x_k, v^_k): what the device's motion sees behind the coupling."""
    c = _coupling_of(p)
    phi, gamma = tool_step(c, p.T)
    wall = np.array([-p.K, -p.B, 0.0])  # over (x_e, v_e, x_e_prev)
    if p.wall_bd:
        wall = np.array([-p.K - p.B / p.T, 0.0, p.B / p.T])
    A = np.zeros((3, 3))
    A[:2, :2] = phi
    A[:2] += np.outer(gamma[:, 2], wall)
    A[2, 0] = 1.0
    B = np.zeros((3, 2))
    B[:2] = gamma[:, :2]
    return A, B


def coupled_force_gain(p: LoopParams, backward_difference: bool,
                       omega: np.ndarray) -> np.ndarray:
    """G(e^{jwT}) with F_k = -G x_k: the coupling's force per device position sample, the wall
    and tool behind it included.

    Parameters
    ----------
    p : LoopParams
        The loop with its coupling.
    backward_difference : bool
        The coupling's velocity: the backward difference of x, else the sampled velocity
        (j omega x for a sine).
    omega : array_like
        Frequencies [rad/s].

    Returns
    -------
    ndarray of complex
        G [N/m] at each frequency.
    """
    c = _coupling_of(p)
    A, B = _tool_and_wall(p)
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    z = np.exp(1j * w * p.T)
    d = (1.0 - 1.0 / z) / p.T if backward_difference else 1j * w
    gains = []
    for zk, dk in zip(z, d):
        tool = np.linalg.solve(zk * np.eye(3) - A, B @ np.array([1.0, dk]))
        gains.append(c.K_vc * (1.0 - tool[0]) + c.B_vc * (dk - tool[1]))
    return np.array(gains)


def coupled_energy_per_cycle(p: LoopParams, backward_difference: bool, omega: float,
                             amplitude: float) -> float:
    """The energy [J] the hand puts in per cycle of the motion straight between the samples
    of x = A sin(omega t) (the least-dissipating one, see ``passivity.energy_per_cycle``),
    with the coupling, tool and wall behind it in steady state.

    Parameters
    ----------
    p : LoopParams
        The loop with its coupling.
    backward_difference : bool
        The coupling's velocity: the backward difference of x, else the sampled velocity.
    omega : float
        Frequency [rad/s].
    amplitude : float
        A [m].

    Returns
    -------
    float
        Energy [J]; < 0: the display is active.
    """
    g = complex(coupled_force_gain(p, backward_difference, np.array([omega]))[0])
    return energy_of_gain(p, g, omega, amplitude, "least-dissipating")


def tool_settling(p: LoopParams, tolerance: float = 1e-9) -> float:
    """How long the tool and wall behind the coupling take to forget their start.

    Parameters
    ----------
    p : LoopParams
        The loop with its coupling.
    tolerance : float
        The factor their slowest mode decays by.

    Returns
    -------
    float
        Time [s]; ``inf`` if they do not settle.
    """
    radius = float(max(abs(np.linalg.eigvals(_tool_and_wall(p)[0]))))
    return math.inf if radius >= 1.0 else math.log(tolerance) / math.log(radius) * p.T


def largest_passive_bc_coupled(p: LoopParams, backward_difference: bool,
                               Bc_high: float = 1e4) -> float:
    """The largest controller damping Bc >= 0 for which the coupled display is passive.

    Parameters
    ----------
    p : LoopParams
        The loop with its coupling; its ``Bc`` is ignored.
    backward_difference : bool
        The coupling's velocity: the backward difference of x, else the sampled velocity.
    Bc_high : float
        Upper end of the search [N s/m].

    Returns
    -------
    float
        Bc [N s/m] by bisection on ``coupling_margin`` (concave in Bc); nan when not passive
        at Bc = 0, inf when still passive at ``Bc_high``.
    """
    from dataclasses import replace

    def passive(bc: float) -> bool:
        return coupling_margin(replace(p, Bc=bc), backward_difference) >= 0.0

    if not passive(0.0):
        return math.nan
    if passive(Bc_high):
        return math.inf
    return narrow(passive, 0.0, Bc_high)[0]
