"""The analysis and the co-simulation check each other."""

from __future__ import annotations

import numpy as np
import pytest

from hapticfmu.analysis import (
    LoopParams,
    continuous_admittance,
    index_frequency_domain,
    index_parseval,
    sampled_data_admittance,
)
from hapticfmu.analysis.transparency import index_time_domain
from orchestrator.measure import exponential_response, loop_params, measure_admittance

OMEGAS = [1.0, 3.0, 10.0, 17.0, 30.0, 100.0, 250.0, 500.0]


@pytest.mark.parametrize("scenario", ["paper-typical", "paper-proposed"])
def test_empirical_admittance_matches_exact_sampled_data_within_1pct_and_1deg(fmus, scenario):
    measured = measure_admittance(scenario, OMEGAS)
    exact = sampled_data_admittance(loop_params(scenario), np.array(OMEGAS))
    np.testing.assert_array_less(np.abs(np.abs(measured) / np.abs(exact) - 1), 0.01)
    np.testing.assert_array_less(np.abs(np.degrees(np.angle(measured / exact))), 1.0)


def test_parseval_time_and_frequency_domain_indices_agree_within_1pct(fmus):
    """Eq. 11 from a co-simulated run equals Eq. 12 on the same input and weighting: the input
    F_h = A exp(-t/tau) is the impulse response of the weight w1 = 1/(tau s + 1), up to A tau."""
    tau, amplitude = 1.0 / (2 * np.pi * 60.0), 1.0
    for scenario in ("paper-typical", "paper-proposed"):
        force, v_h = exponential_response(scenario, tau, amplitude, stop_time=10.0,
                                          assignments=["plant.load=0"])
        p = loop_params(scenario)
        j_time = index_time_domain(p, force, v_h)
        j_freq = index_parseval(p, amplitude, tau)
        assert j_time == pytest.approx(j_freq, rel=0.01)


def test_continuous_eq10_approximates_the_sampled_loop_below_nyquist():
    """Eq. 10 models the ZOH as a continuous lag; the sampled loop differs by a few percent at
    50 rad/s and agrees at low frequency."""
    p = LoopParams(Bc=3.0)
    w = np.array([1.0, 10.0, 50.0])
    ratio = continuous_admittance(p, w) / sampled_data_admittance(p, w)
    np.testing.assert_array_less(np.abs(ratio - 1), [1e-3, 0.02, 0.05])


def test_typical_scheme_resonance_and_controller_damping():
    """Fig. 9 vs 14: the typical scheme has a resonance peak; Bc = 3 lowers it."""
    w = np.linspace(1.0, 100.0, 2000)
    typical = np.abs(sampled_data_admittance(LoopParams(), w))
    proposed = np.abs(sampled_data_admittance(LoopParams(Bc=3.0, dob=True), w))
    peak = w[np.argmax(typical)]
    assert 16.0 < peak < 18.5  # sqrt(K/m) = 17.4 rad/s, not the paper's "around 10 rad/s"
    assert typical.max() > 2.0 * proposed.max()


def test_literal_eq12_index_has_no_interior_minimum_in_bc():
    """With Yv = s/(Bs + K), w1 a 60 Hz low-pass and the paper's numbers, J(Bc) only falls
    slowly with Bc over 0..10: no minimum at Bc = 3 (reported, not tuned)."""
    values = [index_frequency_domain(LoopParams(Bc=bc)) for bc in (0.0, 1.0, 3.0, 5.0, 10.0)]
    assert all(a > b for a, b in zip(values, values[1:]))
