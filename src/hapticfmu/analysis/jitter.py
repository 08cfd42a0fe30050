"""Jitter: a computation delay drawn afresh for every sample, analysed as a jump linear system.

The command computed at t_k reaches the device tau_k = (D + j_k) h later, h = T/P the DAC's
step (P fine steps a sample), j_k i.i.d. from a finite set with probabilities p_j (the ZOH/DAC's
``jitter`` laws, :mod:`hapticfmu.models.latency`). While every latency lies in one window
d T..(d + 1) T (both ends included), the step over [t_k, t_k+1) is the fractional delay's
(:func:`~hapticfmu.analysis.fractional_delay.delayed_loop` at tau = (D + j_{k-d}) h), so

    s_{k+1} = A_{j_{k-d}} s_k,   the modes i.i.d. over k.

- Mean-square stability (E|s_k|^2 -> 0): E[s s^T] evolves, vectorised, by
  M = sum_j p_j A_j (x) A_j (Kronecker); stable iff rho(M) < 1.
- Almost-sure (sample-path) stability: the top Lyapunov exponent
  lambda = lim (1/N) log |A_{j_N} ... A_{j_1} s_0| < 0, estimated here over seeded products.
  Mean-square stability implies it; the converse fails (rare long stretches of bad modes
  make E|s|^2 grow while almost every path decays).

A range of latencies wider than d T..(d + 1) T straddles a sample boundary: a step depends on
two draws, a Markov chain of pairs (:mod:`.jitter_across`); one wider than a sample lets
commands overtake, not analysed. Modelled as the fractional delay is: the DOB off, no
velocity filter.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from . import jitter_across
from .bisection import narrow
from .fractional_delay import delayed_loop, delayed_pole_boundary
from .loop import LoopParams


@dataclass(frozen=True)
class Latency:
    """The law of a command's latency: ``steps`` [fine steps of T/``fine``] with
    ``probabilities``; a sample is ``fine`` steps."""

    steps: tuple[int, ...]
    probabilities: tuple[float, ...]
    fine: int

    def __post_init__(self) -> None:
        if len(self.steps) != len(self.probabilities) or not self.steps:
            raise ValueError("a latency law needs as many probabilities as latencies")
        if min(self.steps) < 0 or self.fine < 1 or min(self.probabilities) < 0.0:
            raise ValueError(f"latencies {self.steps} and fine {self.fine}: none negative")
        if abs(sum(self.probabilities) - 1.0) > 1e-12:
            raise ValueError(f"probabilities {self.probabilities} do not sum to 1")

    @property
    def drawn(self) -> list[int]:
        """The latencies of non-zero probability [fine steps]."""
        return [s for s, q in zip(self.steps, self.probabilities) if q > 0.0]

    @property
    def in_one_window(self) -> bool:
        """Every latency within one d T..(d + 1) T: the modes are i.i.d."""
        return max(self.drawn) <= (min(self.drawn) // self.fine + 1) * self.fine

    @property
    def analysable(self) -> bool:
        """No command can overtake another: the spread is at most a sample (within one
        window the modes are i.i.d., across one a chain of pairs, :mod:`.jitter_across`)."""
        return max(self.drawn) - min(self.drawn) <= self.fine

    def check_window(self) -> None:
        """A ValueError unless :attr:`in_one_window`."""
        if not self.in_one_window:
            raise ValueError(f"latencies {min(self.drawn)}..{max(self.drawn)} fine steps "
                             f"straddle a sample of {self.fine}: a step would depend on two "
                             "draws (not i.i.d. modes)")

    @property
    def mean(self) -> float:
        """The mean latency [fine steps]."""
        return float(np.dot(self.steps, self.probabilities))

    @property
    def worst(self) -> int:
        return max(self.drawn)


def uniform(most: int, fine: int, delay: int = 0) -> Latency:
    """``delay`` plus a latency uniform over 0..``most`` fine steps (the DAC's law 0)."""
    return Latency(tuple(delay + j for j in range(most + 1)), (1.0 / (most + 1),) * (most + 1),
                   fine)


def two_point(most: int, late: float, fine: int, delay: int = 0) -> Latency:
    """``delay``, plus ``most`` fine steps with probability ``late`` (the DAC's law 1)."""
    return Latency((delay, delay + most), (1.0 - late, late), fine)


def mode_matrices(p: LoopParams, latency: Latency) -> list[np.ndarray]:
    """A_j, the loop's step with each latency of the law (the fractional delay's matrices).

    A law that ends on a sample, d T..(d + 1) T, has modes of d and of d + 1 whole samples:
    those of d get the state's one more command, u_{k-d-2}, shifted in and never read. A
    law outside one window is a ValueError."""
    latency.check_window()
    modes = [delayed_loop(p, s * p.T / latency.fine) for s in latency.steps]
    n = max(A.shape[0] for A in modes)
    for i, A in enumerate(modes):
        if A.shape[0] < n:
            modes[i] = np.zeros((n, n))
            modes[i][:-1, :-1] = A
            modes[i][-1, -2] = 1.0
    return modes


def second_moment_operator(p: LoopParams, latency: Latency) -> np.ndarray:
    """sum_j p_j A_j (x) A_j: vec(E[s_k s_k^T]) to vec(E[s_k+1 s_k+1^T])."""
    return sum(q * np.kron(A, A) for q, A in
               zip(latency.probabilities, mode_matrices(p, latency)))  # type: ignore[return-value]


def second_moment_radius(p: LoopParams, latency: Latency) -> float:
    """rho of the second-moment operator: below 1 is mean-square stable (across a window,
    the chain of pairs' operator)."""
    if not latency.in_one_window:
        return jitter_across.second_moment_radius(p, latency.steps, latency.probabilities,
                                                  latency.fine)
    return float(max(abs(np.linalg.eigvals(second_moment_operator(p, latency)))))


def _modes(p: LoopParams, latency: Latency, rng: np.random.Generator,
           shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The mode matrices and each run's sequence of mode indices (across a window: of pairs
    of consecutive draws)."""
    count = len(latency.steps)
    if latency.in_one_window:
        matrices = np.array(mode_matrices(p, latency))
        return matrices, rng.choice(count, size=shape, p=latency.probabilities)
    pairs = jitter_across.pair_matrices(p, latency.steps, latency.drawn, latency.fine)
    draws = rng.choice(count, size=(shape[0], shape[1] + 1), p=latency.probabilities)
    return pairs.reshape((count * count,) + pairs.shape[2:]), draws[:, :-1] * count + draws[:, 1:]


def _product(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The products A_N ... A_1 of each run's (runs, N, n, n) matrices, pairwise in log2 N
    batched levels: the log of their scale and the product over it (max |entry| 1)."""
    logs = np.zeros(matrices.shape[:2])
    while matrices.shape[1] > 1:
        if matrices.shape[1] % 2:  # the last one waits a level
            runs, _, n, _ = matrices.shape
            eye = np.broadcast_to(np.eye(n), (runs, 1, n, n))
            matrices = np.concatenate([matrices, eye], axis=1)
            logs = np.concatenate([logs, np.zeros((runs, 1))], axis=1)
        matrices = matrices[:, 1::2] @ matrices[:, 0::2]  # the later one on the left
        scale = np.abs(matrices).max(axis=(2, 3))
        matrices = matrices / scale[:, :, None, None]
        logs = logs[:, 0::2] + logs[:, 1::2] + np.log(scale)
    return logs[:, 0], matrices[:, 0]


def lyapunov_exponents(p: LoopParams, latency: Latency, *, runs: int = 8,
                       samples: int = 20000, seed: int = 0) -> np.ndarray:
    """The top Lyapunov exponent [1/s] of each of ``runs`` seeded products of ``samples``
    modes (numpy's PCG64 from ``seed``; s_0 a random unit vector).

    The growth is read over the last 4/5 of the product (the first fifth lets the fast modes
    die out) in the device's energy norm sqrt(K x^2 + m v^2), which the slow oscillation of the
    Z-width's edge keeps within a cycle: a plain norm of (x, v, x_prev, u) swings by K/(B w)
    over each cycle and biases a finite product by its log."""
    rng = np.random.default_rng(seed)
    matrices, modes = _modes(p, latency, rng, (runs, samples))
    s = rng.normal(size=(runs, matrices.shape[1]))
    burn = samples // 5
    _, early = _product(matrices[modes[:, :burn]])
    log_scale, late = _product(matrices[modes[:, burn:]])
    weights = np.sqrt([max(p.K, 1e-12), p.m])

    def energy(states: np.ndarray) -> np.ndarray:
        return np.log(np.linalg.norm(states[:, :2] * weights, axis=1))

    start = np.einsum("rij,rj->ri", early, s)
    end = np.einsum("rij,rj->ri", late, start)
    return (log_scale + energy(end) - energy(start)) / ((samples - burn) * p.T)


def _boundary(stable: Callable[[float], bool], K_high: float, rtol: float,
              start: float = 1.0, factor: float = 2.0) -> float:
    """The largest K [N/m] with ``stable(K)``, stable from K = 0 up, to ``rtol``: from
    ``start``, up by ``factor`` while stable, then by bisection."""
    low, high = 0.0, start
    while stable(high):
        low, high = high, factor * high
        if high > K_high:
            return math.inf
    low, high = narrow(stable, low, high, rtol=rtol)
    return 0.5 * (low + high)


def mean_square_boundary(p: LoopParams, latency: Latency, K_high: float = 1e6) -> float:
    """The largest mean-square stable K [N/m] (rho(sum_j p_j A_j (x) A_j) < 1), to 1e-9
    relative."""
    return _boundary(lambda K: second_moment_radius(replace(p, K=K), latency) < 1.0, K_high,
                     1e-9)


def almost_sure_boundary(p: LoopParams, latency: Latency, *, runs: int = 8,
                         samples: int = 20000, seed: int = 0, K_high: float = 1e6,
                         near: float = 1.0) -> float:
    """The largest K [N/m] whose mean estimated Lyapunov exponent over the seeded products is
    negative (the same draws at every K, so the estimate is one function of K), to 1e-4
    relative: finer than the estimate's own spread over seeds. ``near``: a K [N/m] to start
    from (the mean-square boundary, below which it is stable), up by 5 % while stable."""
    def stable(K: float) -> bool:
        exponents = lyapunov_exponents(replace(p, K=K), latency, runs=runs, samples=samples,
                                       seed=seed)
        return bool(np.mean(exponents) < 0.0)

    return _boundary(stable, K_high, 1e-4, 0.98 * near, 1.05)


@dataclass(frozen=True)
class JitterBoundaries:
    """K_max [N/m] under a latency law: mean-square, almost-sure (estimated), and a constant
    delay at the law's mean and at its worst latency."""

    mean_square: float
    almost_sure: float
    at_mean: float
    at_worst: float


def boundaries(p: LoopParams, latency: Latency, *, runs: int = 8, samples: int = 20000,
               seed: int = 0) -> JitterBoundaries:
    """Every boundary of :class:`JitterBoundaries` for the loop ``p`` (its K ignored); for a
    law whose commands can overtake (not :attr:`Latency.analysable`) the mean-square and
    almost-sure ones are nan."""
    h = p.T / latency.fine
    mean_square = almost_sure = math.nan  # commands that overtake: not analysed
    if latency.analysable:
        mean_square = mean_square_boundary(p, latency)
        almost_sure = almost_sure_boundary(p, latency, runs=runs, samples=samples, seed=seed,
                                           near=mean_square)
    return JitterBoundaries(
        mean_square=mean_square,
        almost_sure=almost_sure,
        at_mean=delayed_pole_boundary(p, latency.mean * h),
        at_worst=delayed_pole_boundary(p, latency.worst * h))
