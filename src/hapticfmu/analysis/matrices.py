"""The exact sampled-data loop as matrices, with numpy alone.

``loop_matrices`` gives (A, B, C) of the closed loop that ``admittance.sampled_data_loop``
wraps as a python-control state space; the run's verdict (``orchestrator.run_io.verdict``) takes its
spectral radius here without importing python-control or scipy. Every matrix exponential goes
through ``expm``: the analysis passes scipy's, the verdict this module's (scaling and
squaring of a Taylor series: these matrices are tiny and well scaled).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .loop import Coupling, LoopParams

Expm = Callable[[np.ndarray], np.ndarray]
Matrices = tuple[np.ndarray, np.ndarray, np.ndarray]


def expm(a: np.ndarray) -> np.ndarray:
    """e^a of a small square matrix: Taylor's series of a / 2^s to 24 terms, squared s times
    (s makes the norm at most 1/2: the series' error is below 1e-25 of it)."""
    norm = float(np.abs(a).sum(axis=1).max()) if a.size else 0.0
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    scaled = a / 2.0 ** s
    term = result = np.eye(a.shape[0])
    for k in range(1, 25):
        term = term @ scaled / k
        result = result + term
    for _ in range(s):
        result = result @ result
    return result


def plant_step(p: LoopParams, expm: Expm = expm) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) of the plant m x'' = F - b x' over one step with the force held (ZOH)."""
    block = np.zeros((3, 3))
    block[0, 1], block[1, 1], block[1, 2] = 1.0, -p.b / p.m, 1.0 / p.m
    e = expm(block * p.T)
    return e[:2, :2], e[:2, 2]


def spectral_radius(p: LoopParams) -> float:
    """The largest pole magnitude of the exact sampled-data loop (no hand on the handle)."""
    if p.hand is not None:
        raise NotImplementedError("the loop a hand closes needs scipy (analysis.hand)")
    return float(np.abs(np.linalg.eigvals(loop_matrices(p)[0])).max())


def dominant_pole(p: LoopParams) -> complex:
    """The pole of largest magnitude (of largest angle among those: the fastest mode)."""
    poles = np.linalg.eigvals(loop_matrices(p)[0])
    return complex(max(poles, key=lambda z: (round(abs(z), 12), abs(np.angle(z)))))


def loop_matrices(p: LoopParams, command_input: bool = False, expm: Expm = expm) -> Matrices:
    """(A, B, C) of the closed loop: see ``admittance.sampled_data_loop``."""
    if p.coupling is not None:
        if command_input:
            raise NotImplementedError("the coupled loop is modelled without a command input")
        device = loop_matrices(replace(p, K=0.0, B=0.0, wall_fc=0.0, coupling=None),
                               command_input=True, expm=expm)
        A, B, C = coupled_loop(*device, p, expm=expm)
        return A, B[:, None], C
    if p.master == "jacobi":
        if command_input:
            raise NotImplementedError("the Jacobi loop is modelled without a command input")
        return _jacobi_loop(p, expm)
    return _gauss_seidel_loop(p, command_input, expm)


class _Layout:
    """Where each memory sits in the Gauss-Seidel loop's state: x, v, the DOB's n filter
    sections, its previous velocity and force, the previous position, each component's
    filtered velocity v^_{k-1}, then the DAC's pending commands c_{k-1}..c_{k-d}."""

    def __init__(self, p: LoopParams) -> None:
        n = p.order
        self.size = 8 + n + p.delay
        self.commands = [8 + n + i for i in range(p.delay)]
        self.iv_prev, self.iu_prev, self.ix_prev = 2 + n, 3 + n, 4 + n
        self.filtered_prev = {"wall": 5 + n, "controller": 6 + n, "dob": 7 + n}


def _velocity_rows(p: LoopParams, at: _Layout) -> dict[str, np.ndarray]:
    """Per role, the row giving the velocity the component uses at t_k (models/base.py)."""
    sampled_v = np.zeros(at.size)
    sampled_v[1] = 1.0
    difference_v = np.zeros(at.size)
    difference_v[0], difference_v[at.ix_prev] = 1.0 / p.T, -1.0 / p.T

    def velocity(backward_difference: bool, cutoff_hz: float, role: str) -> np.ndarray:
        raw = difference_v if backward_difference else sampled_v
        if cutoff_hz <= 0.0:
            return raw
        a = math.exp(-2.0 * math.pi * cutoff_hz * p.T)
        row = (1.0 - a) * raw
        row[at.filtered_prev[role]] += a
        return row

    return {"wall": velocity(p.wall_bd, p.wall_fc, "wall"),
            "controller": velocity(p.controller_bd, p.controller_fc, "controller"),
            "dob": velocity(p.dob_bd, p.dob_fc, "dob")}


def _dob_sections(p: LoopParams, at: _Layout, v_dob: np.ndarray) -> list[np.ndarray]:
    """The rows of the DOB's filter sections; the last is d_hat (see models/dob.py): the raw
    estimate of the disturbance over the previous interval, low-passed n times."""
    if p.B_n > 0.0:
        a = math.exp(-p.B_n * p.T / p.M_n)
        c = p.B_n / -math.expm1(-p.B_n * p.T / p.M_n)
    else:
        a, c = 1.0, p.M_n / p.T
    aq = math.exp(-p.T * 2.0 * math.pi * p.cutoff)
    raw = c * v_dob
    raw[at.iv_prev] -= c * a
    raw[at.iu_prev] -= 1.0
    sections = []
    s = raw
    for i in range(p.order):
        q_row = np.zeros(at.size)
        q_row[2 + i] = aq
        s = q_row + (1.0 - aq) * s
        sections.append(s)
    return sections


def _input_matrix(p: LoopParams, at: _Layout, Bd: np.ndarray, command_input: bool) -> np.ndarray:
    B = np.zeros((at.size, 2 if command_input else 1))
    B[0:2, 0] = Bd
    B[at.iu_prev, 0] = 1.0
    if command_input:  # enters as the command does: into the DAC (or its queue) and the DOB
        B[at.iu_prev, 1] = 1.0
        if p.delay:
            B[at.commands[0], 1] = 1.0
        else:
            B[0:2, 1] = Bd
    return B


def _gauss_seidel_loop(p: LoopParams, command_input: bool, expm: Expm) -> Matrices:
    Ad, Bd = plant_step(p, expm)
    at = _Layout(p)
    v = _velocity_rows(p, at)
    sections = _dob_sections(p, at, v["dob"])
    d_hat = sections[-1]
    command = -p.B * v["wall"] - p.Bc * v["controller"]
    command[0] -= p.K + p.Kc
    force = command - d_hat if p.dob else command
    applied = force
    if p.delay:
        applied = np.zeros(at.size)
        applied[at.commands[-1]] = 1.0
    A = np.zeros((at.size, at.size))
    A[0:2, 0:2] = Ad
    A[0:2, :] += np.outer(Bd, applied)
    if p.delay:
        A[at.commands[0]] = force
        for newer, older in zip(at.commands, at.commands[1:]):
            A[older, newer] = 1.0
    for i, row in enumerate(sections):
        A[2 + i] = row
    A[at.iv_prev] = v["dob"]
    A[at.iu_prev] = force
    A[at.ix_prev, 0] = 1.0
    for role, row in v.items():
        A[at.filtered_prev[role]] = row
    C = np.zeros((2, at.size))
    C[0, 0], C[1, 1] = 1.0, 1.0
    return A, _input_matrix(p, at, Bd, command_input), C


def _jacobi_loop(p: LoopParams, expm: Expm) -> Matrices:
    if (p.dob or p.wall_bd or p.controller_bd or p.wall_fc > 0.0 or p.controller_fc > 0.0
            or p.delay):
        raise NotImplementedError("the Jacobi loop is modelled with the DOB off, the "
                                  "sampled, unfiltered velocity and no DAC delay only")
    Ad, Bd = plant_step(p, expm)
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
    return A, B, C


def _coupling_of(p: LoopParams) -> Coupling:
    if p.coupling is None:
        raise ValueError("the loop has no virtual coupling (LoopParams.coupling is None)")
    return p.coupling


def tool_step(c: Coupling, T: float, expm: Expm = expm) -> tuple[np.ndarray, np.ndarray]:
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
                 p: LoopParams, expm: Expm = expm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    phi, gamma = tool_step(c, p.T, expm)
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


