"""The velocity filter: a first-order IIR on the velocity each component uses, the same
in the FMUs, in the exact sampled-data analysis and in the passivity condition; and the answer
to "is Bc = 3 passive?" for an encoder velocity, checked through the FMUs."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams, sampled_data_admittance
from hapticfmu.analysis.passivity import energy_per_cycle, largest_passive_bc
from hapticfmu.analysis.stability import pole_boundary
from hapticfmu.models import VelocityEstimate
from orchestrator.studies.measure import loop_params, measure_admittance

ENCODER = ["wall.velocity_from_position=true", "controller.velocity_from_position=true"]


def _filtered(cutoff_hz: float) -> list[str]:
    return [*ENCODER, f"wall.velocity_cutoff={cutoff_hz}",
            f"controller.velocity_cutoff={cutoff_hz}"]


def test_the_filter_is_the_first_order_recursion():
    """v^_k = a v^_{k-1} + (1 - a) v_k, a = exp(-2 pi f_c T), started at its input."""
    T, fc = 1e-3, 60.0
    a = math.exp(-2 * math.pi * fc * T)
    x = np.cumsum(np.random.default_rng(1).normal(size=50)) * 1e-4
    estimate = VelocityEstimate(True, fc)
    expected, previous = [], 0.0
    for k, x_k in enumerate(x):
        raw = 0.0 if k == 0 else (x_k - x[k - 1]) / T
        previous = raw if k == 0 else a * previous + (1 - a) * raw
        expected.append(previous)
        assert estimate.value(x_k, 0.0) == pytest.approx(previous, rel=1e-15, abs=1e-18)
        estimate.commit(x_k, 0.0, T)
    assert VelocityEstimate(True, 0.0).value(1.0, 5.0) == 0.0  # off: the raw difference


@pytest.mark.slow
@pytest.mark.parametrize("scenario, extra", [
    ("paper-typical", ["wall.velocity_cutoff=60"]),
    ("paper-proposed", [*_filtered(100.0), "dob.velocity_from_position=true",
                        "dob.velocity_cutoff=200"]),
], ids=["sampled-v-60Hz", "encoder-100Hz-dob-200Hz"])
def test_admittance_with_the_filter_through_the_fmus_is_the_exact_one(fmus, scenario, extra):
    omegas = [3.0, 17.0, 100.0, 500.0]
    measured = measure_admittance(scenario, omegas, extra)
    p = loop_params(scenario, extra)
    assert p.wall_fc > 0
    exact = sampled_data_admittance(p, np.array(omegas))
    np.testing.assert_array_less(np.abs(measured / exact - 1), 1e-6)
    assert np.max(np.abs(exact / sampled_data_admittance(replace(p, wall_fc=0.0, controller_fc=0.0,
                                                                 dob_fc=0.0), np.array(omegas))
                         - 1)) > 1e-3  # and the filter changes it


def test_the_stability_boundary_with_the_filter_is_the_co_simulated_one(fmus):
    """2 % below the exact pole boundary the loop is stable through the FMUs, 2 % above it
    is not."""
    from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

    extra = [*_filtered(100.0), "controller.Bc=3", "plant.load=0"]
    K = pole_boundary(loop_params("paper-typical", extra))
    assert 8000 < K < 14000
    rows = run_sweep(SweepJob("paper-typical", tuple(extra), stop_time=4.0),
                     grid_points([f"wall.K={0.98 * K},{1.02 * K}"]))
    assert [r.metrics["stable"] for r in rows] == [1.0, 0.0]


# n steps a period; 20 periods are a whole number of steps, so each balance is exact; 2.05 is
# next to Nyquist, where Colgate & Schenkel's margin is least for these loops
PERIODS = (2.05, 2.5, 6.0, 600.0)


@pytest.mark.slow
@pytest.mark.parametrize("cutoff_hz", [200.0, 100.0, 60.0])
def test_the_largest_passive_bc_is_where_the_fmus_energy_test_turns_active(fmus, cutoff_hz):
    """With an encoder velocity low-passed at f_c in wall and controller, the display is
    passive up to Bc*(f_c) (Colgate & Schenkel's condition for that H(z)): just below it no
    motion through the FMUs gains the hand energy, just above it the motion straight between
    the samples of a sine near Nyquist does. Each energy is the analysis's to 1e-6."""
    from orchestrator.studies.passivity import energy_test

    p = LoopParams(wall_bd=True, controller_bd=True, wall_fc=cutoff_hz, controller_fc=cutoff_hz)
    bound = largest_passive_bc(p, True)
    omegas = [2 * math.pi / (n * p.T) for n in PERIODS]
    for factor, passive in ((0.98, True), (1.02, False)):
        bc = factor * bound
        measured = energy_test("paper-typical", omegas, [*_filtered(cutoff_hz),
                                                          f"controller.Bc={bc}"])
        q = replace(p, Bc=bc)
        for r in measured:
            assert r.energy_per_cycle == pytest.approx(
                energy_per_cycle(q, True, r.omega, 1e-3), rel=1e-6)
            assert r.least_dissipating == pytest.approx(
                energy_per_cycle(q, True, r.omega, 1e-3, "least-dissipating"), rel=1e-6)
        assert (min(r.least_dissipating for r in measured) >= 0.0) == passive


def test_the_filter_answers_whether_bc_3_is_passive():
    """Unfiltered, an encoder velocity allows Bc < b - KT/2 - |B| = 0.466 (Colgate & Schenkel);
    the bound rises as f_c falls, past the paper's Bc = 3 at 100 Hz; a slower sample period
    lowers it."""
    T1 = {fc: largest_passive_bc(LoopParams(wall_bd=True, controller_bd=True, wall_fc=fc,
                                            controller_fc=fc), True)
          for fc in (0.0, 200.0, 100.0, 60.0)}
    assert T1[0.0] == pytest.approx(1.566 - 200 * 1e-3 / 2 - 1.0, abs=1e-9)
    assert T1[0.0] < T1[200.0] < 3.0 < T1[100.0] < T1[60.0]
    slower = largest_passive_bc(LoopParams(T=2e-3, wall_bd=True, controller_bd=True,
                                           wall_fc=100.0, controller_fc=100.0), True)
    assert slower < T1[100.0]
