"""Jitter across a sample boundary: a step that depends on two draws, as a Markov jump system.

When the latencies (fine steps, P a sample) span more than one window d T..(d + 1) T but no
more than a sample (L_max - L_min <= P, so no command overtakes another), over [t_k, t_k+1)
the device feels u_{k-d-2}, then u_{k-d-1} from the offset L_{k-d-1} - (d + 1) P (when in the
step), then u_{k-d} from L_{k-d} - d P, d = floor(L_min / P): the step's matrix A_(a,b)
depends on the draws a = j_{k-d-1} and b = j_{k-d}. b is independent of the state s_k (which
has seen draws up to a), so with R_a(k) = E[s_k s_k^T 1{j_{k-d-1} = a}]

    R_b(k+1) = p_b sum_a A_(a,b) R_a(k) A_(a,b)^T,

and the loop is mean-square stable iff the spectral radius of that operator, blocks
p_b A_(a,b) (x) A_(a,b), is below 1 (Costa, Fragoso and Marques, *Discrete-Time Markov Jump
Linear Systems*, 2005, Thm. 3.9, for this chain of pairs). Within one window A_(a,b) does not
depend on a and the operator's spectrum is that of sum_b p_b A_b (x) A_b (tested). The
device's step over each span from scipy's matrix exponential, made once per device.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from scipy.linalg import expm

from .loop import LoopParams


@lru_cache(maxsize=16)
def _device_steps(m: float, b: float, T: float, fine: int) -> tuple[np.ndarray, np.ndarray]:
    """Phi (fine + 1, 2, 2) and Gamma (fine + 1, 2) of m v' = -b v + F, x' = v, for a force
    held over 0, 1, ..., fine fine steps of T / fine (independent of K: made once)."""
    augmented = np.zeros((3, 3))
    augmented[0, 1] = 1.0
    augmented[1, 1] = -b / m
    augmented[1, 2] = 1.0 / m
    E = np.array([expm(augmented * k * T / fine) for k in range(fine + 1)])
    return E[:, :2, :2], E[:, :2, 2]


def window(drawn: Sequence[int], fine: int) -> int:
    """d, the whole samples beneath the shortest latency drawn [fine steps, ``fine`` a
    sample]; a ValueError if a command could overtake another (a spread over a sample)."""
    if max(drawn) - min(drawn) > fine:
        raise ValueError(f"latencies {min(drawn)}..{max(drawn)} fine steps spread over more "
                         f"than a sample of {fine}: commands overtake (not analysed)")
    return min(drawn) // fine


def pair_matrix(p: LoopParams, d: int, fine: int, a: int, b: int) -> np.ndarray:
    """A_(a,b) over (x, v, x_prev, u_{k-1}, ..., u_{k-d-2}): the step when command k-d-1
    took a and command k-d took b fine steps (``fine`` a sample)."""
    n = 3 + d + 2
    gain = np.zeros(n)  # u_k over the state, the wall's and the controller's law
    damping = p.B + p.Bc
    if p.wall_bd:
        gain[0], gain[2] = -p.K - damping / p.T, damping / p.T
    else:
        gain[0], gain[1] = -p.K, -damping
    # u_{k-d}, u_{k-d-1}, u_{k-d-2} and the fine step each starts at in the step
    command = [gain if d == 0 else np.eye(n)[2 + d], np.eye(n)[3 + d], np.eye(n)[4 + d]]
    starts = [min(max(b - d * fine, 0), fine), min(max(a - (d + 1) * fine, 0), fine), 0]
    phi, gamma = _device_steps(p.m, p.b, p.T, fine)
    A = np.zeros((n, n))
    A[:2, :2] = phi[fine]
    end = fine
    for u, start in zip(command, starts):
        if start < end:
            A[:2] += np.outer(phi[fine - end] @ gamma[end - start], u)
            end = start
    A[2, 0] = 1.0
    A[3] = gain
    for i in range(1, d + 2):
        A[3 + i, 2 + i] = 1.0
    return A


def pair_matrices(p: LoopParams, steps: Sequence[int], drawn: Sequence[int],
                  fine: int) -> np.ndarray:
    """A_(a,b) for every a, b of ``steps``, as an array [a index, b index, n, n]."""
    d = window(drawn, fine)
    return np.array([[pair_matrix(p, d, fine, a, b) for b in steps] for a in steps])


def second_moment_radius(p: LoopParams, steps: Sequence[int],
                         probabilities: Sequence[float], fine: int) -> float:
    """rho of the pair chain's second-moment operator (blocks p_b A_(a,b) (x) A_(a,b), row
    b, column a): below 1 is mean-square stable."""
    drawn = [s for s, q in zip(steps, probabilities) if q > 0.0]
    A = pair_matrices(p, steps, drawn, fine)
    blocks = [[q_b * np.kron(A[i, j], A[i, j]) for i in range(len(steps))]
              for j, q_b in enumerate(probabilities)]
    return float(max(abs(np.linalg.eigvals(np.block(blocks)))))
