"""Jitter as a jump linear system (hapticfmu.analysis.jitter, jitter_across): a law of one
latency is the constant delay exactly, the Kronecker second moment is what a Monte-Carlo of
the same matrices (written here again in numpy) measures, within a window the chain of pairs
is the i.i.d. system and across one its operator is its Monte-Carlo's, and the Lyapunov
estimate reads the growth of one matrix exactly."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams, jitter_across
from hapticfmu.analysis.fractional_delay import delayed_pole_boundary
from hapticfmu.analysis.jitter import (
    Latency,
    boundaries,
    lyapunov_exponents,
    mean_square_boundary,
    mode_matrices,
    second_moment_operator,
    two_point,
    uniform,
)


@pytest.mark.parametrize(("bd", "steps"), [(False, 0), (False, 7), (True, 13)])
def test_a_single_latency_is_the_constant_delay(bd, steps):
    p = LoopParams(wall_bd=bd)
    point = Latency((steps,), (1.0,), 10)
    assert mean_square_boundary(p, point) == pytest.approx(
        delayed_pole_boundary(p, steps * 1e-4), rel=1e-8)


def test_a_law_wider_than_a_sample_has_only_its_constant_delays():
    p = LoopParams()
    for most, delay in ((5, 7), (11, 0), (10, 11)):
        across = uniform(most, 10, delay)
        with pytest.raises(ValueError, match="straddle a sample"):
            mode_matrices(p, across)  # no i.i.d. modes
        assert across.analysable == (most <= 10)  # a chain of pairs, or overtaking
    found = boundaries(p, uniform(11, 10))
    assert np.isnan(found.mean_square) and np.isnan(found.almost_sure)
    assert found.at_worst == delayed_pole_boundary(p, 11e-4)
    assert uniform(4, 10, delay=15).worst == 19 and two_point(9, 0.25, 10).mean == 2.25


@pytest.mark.parametrize(("late", "steps"), [(0.0, 0), (1.0, 10)])
def test_a_law_that_ends_on_a_sample_holds_both_of_its_windows_modes(late, steps):
    p = LoopParams()
    law = two_point(10, late, 10)  # modes of 0 and of 1 whole sample in one state
    assert mean_square_boundary(p, law) == pytest.approx(
        delayed_pole_boundary(p, steps * 1e-4), rel=1e-8)


@pytest.mark.parametrize(("K", "B"), [(3000.0, 1.0), (20000.0, 8.0)])
def test_the_second_moment_is_the_monte_carlo_of_the_same_matrices(K, B):
    p = replace(LoopParams(), K=K, B=B)
    law = two_point(9, 0.5, 10)
    A = np.array(mode_matrices(p, law))
    n, steps, paths = A.shape[1], 300, 20000
    s0 = np.zeros(n)
    s0[0] = s0[2] = 1e-3  # 1 mm, at rest
    rng = np.random.default_rng(42)
    s = np.tile(s0, (paths, 1))
    for _ in range(steps):
        s = np.einsum("rij,rj->ri", A[rng.integers(0, 2, size=paths)], s)
    squares = s[:, 0] ** 2
    measured, error = squares.mean(), squares.std() / np.sqrt(paths)
    M = second_moment_operator(p, law)
    kronecker = (np.linalg.matrix_power(M, steps) @ np.kron(s0, s0))[0]
    mean_path = np.linalg.matrix_power(A.mean(axis=0), steps) @ s0
    assert abs(measured - kronecker) < 4 * error
    assert abs(measured - mean_path[0] ** 2) > 8 * error  # the spread's own share is seen


def test_the_lyapunov_exponent_of_one_latency_is_its_spectral_radius():
    p = replace(LoopParams(), K=3000.0)
    for steps in (0, 5):
        point = Latency((steps,), (1.0,), 10)
        radius = max(abs(np.linalg.eigvals(mode_matrices(p, point)[0])))
        exponents = lyapunov_exponents(p, point, runs=2, samples=3000)
        assert exponents == pytest.approx(np.log(radius) / p.T, rel=2e-3, abs=2e-3)


def test_within_a_window_the_chain_of_pairs_is_the_iid_system():
    p = replace(LoopParams(), K=3000.0)
    law = uniform(5, 10)
    pairs = jitter_across.pair_matrices(p, law.steps, law.drawn, law.fine)
    n = len(mode_matrices(p, law)[0])
    for a in range(len(law.steps)):  # the draw before does not matter, the matrices agree
        for b, A in enumerate(mode_matrices(p, law)):
            assert np.allclose(pairs[a, b][:n, :n], A, rtol=0, atol=1e-12)
    assert jitter_across.second_moment_radius(p, law.steps, law.probabilities, 10) == (
        pytest.approx(float(max(abs(np.linalg.eigvals(second_moment_operator(p, law))))),
                      rel=1e-12))


def test_across_a_window_the_second_moment_is_the_monte_carlo_of_the_pairs():
    p = replace(LoopParams(), K=8000.0, B=8.0)
    law = two_point(10, 0.5, 10, delay=5)  # 0.5 or 1.5 T: a step depends on two draws
    assert not law.in_one_window and law.analysable
    A = jitter_across.pair_matrices(p, law.steps, law.drawn, law.fine)
    n, steps, paths = A.shape[-1], 300, 20000
    s0 = np.zeros(n)
    s0[0] = s0[2] = 1e-3
    rng = np.random.default_rng(7)
    draws = rng.integers(0, 2, size=(steps + 1, paths))
    s = np.tile(s0, (paths, 1))
    for k in range(steps):
        s = np.einsum("rij,rj->ri", A[draws[k], draws[k + 1]], s)
    squares = s[:, 0] ** 2
    measured, error = squares.mean(), squares.std() / np.sqrt(paths)
    q = np.array(law.probabilities)
    R = q[:, None, None] * np.outer(s0, s0)  # R_a: E[s s^T] with the last draw a
    unpaired = np.outer(s0, s0)  # as if each step drew both of its draws afresh
    for _ in range(steps):
        R = q[:, None, None] * np.einsum("abij,ajk,ablk->bil", A, R, A)
        unpaired = np.einsum("a,b,abij,jk,ablk->il", q, q, A, unpaired, A)
    assert abs(measured - R.sum(axis=0)[0, 0]) < 4 * error
    assert abs(measured - unpaired[0, 0]) > 8 * error
