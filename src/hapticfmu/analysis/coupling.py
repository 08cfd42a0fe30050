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

from .energy import colgate_schenkel_required, energy_of_gain
from .loop import Coupling, LoopParams


def _coupling_of(p: LoopParams) -> Coupling:
    if p.coupling is None:
        raise ValueError("the loop has no virtual coupling (LoopParams.coupling is None)")
    return p.coupling


def tool_step(c: Coupling, T: float) -> tuple[np.ndarray, np.ndarray]:
    """The virtual tool's exact step (the matrix exponential, as the FMU takes it).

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
    a = np.array([[0.0, 1.0], [-c.K_vc / c.m_e, -c.B_vc / c.m_e]])
    b = np.array([[0.0, 0.0, 0.0], [c.K_vc / c.m_e, c.B_vc / c.m_e, 1.0 / c.m_e]])
    block = np.zeros((5, 5))
    block[:2, :2], block[:2, 2:] = a, b
    e = expm(block * T)
    return e[:2, :2], e[:2, 2:]


def _tool_rows(p: LoopParams, n: int) -> dict[str, np.ndarray]:
    """Rows over the state (device n, x_e, v_e, x_{k-1}, x_e,{k-1}) of the sampled signals."""
    assert p.coupling is not None
    size = n + 4
    ie, ix_prev, ie_prev = n, n + 2, n + 3

    def unit(i: int, scale: float = 1.0) -> np.ndarray:
        row = np.zeros(size)
        row[i] = scale
        return row

    rows = {"x_e": unit(ie), "v_e": unit(ie + 1)}
    rows["v_e_wall"] = ((unit(ie) - unit(ie_prev)) / p.T if p.wall_bd else rows["v_e"])
    rows["x_prev"], rows["x_e_prev"] = unit(ix_prev), unit(ie_prev)
    return rows


def coupled_loop(device_A: np.ndarray, device_B: np.ndarray, device_C: np.ndarray,
                 p: LoopParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The loop with the coupling, from the device loop without the wall.

    Parameters
    ----------
    device_A, device_B, device_C : ndarray
        The device loop of ``sampled_data_loop(..., command_input=True)`` with K = B = 0:
        inputs F_h and the command, outputs x and v.
    p : LoopParams
        The loop; ``p.coupling`` the coupling, ``p.K``, ``p.B``, ``p.wall_bd`` the wall on
        the tool.

    Returns
    -------
    (ndarray, ndarray, ndarray)
        A, B (input F_h) and C (rows x, v) over the state (device, x_e, v_e, x_{k-1},
        x_e,{k-1}).
    """
    c = _coupling_of(p)
    if p.wall_fc > 0.0:
        raise NotImplementedError("the coupled loop is modelled with an unfiltered wall "
                                  "velocity")
    n = device_A.shape[0]
    rows = _tool_rows(p, n)
    x = np.concatenate([device_C[0], np.zeros(4)])
    v = np.concatenate([device_C[1], np.zeros(4)])
    v_hat = (x - rows["x_prev"]) / p.T if c.velocity_from_position else v
    force = -c.K_vc * (x - rows["x_e"]) - c.B_vc * (v_hat - rows["v_e"])
    wall = -p.K * rows["x_e"] - p.B * rows["v_e_wall"]
    phi, gamma = tool_step(c, p.T)
    A = np.zeros((n + 4, n + 4))
    A[:n, :n] = device_A
    A[:n] += np.outer(device_B[:, 1], force)
    for i in (0, 1):
        A[n + i] = (phi[i, 0] * rows["x_e"] + phi[i, 1] * rows["v_e"] + gamma[i, 0] * x
                    + gamma[i, 1] * v_hat + gamma[i, 2] * wall)
    A[n + 2], A[n + 3] = x, rows["x_e"]
    B = np.zeros(n + 4)
    B[:n] = device_B[:, 0]
    return A, B, np.vstack([x, v])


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
    w = np.linspace(math.pi / p.T / points, math.pi / p.T, points)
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
    low, high = 0.0, Bc_high
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if passive(mid) else (low, mid)
    return low
