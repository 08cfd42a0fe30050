"""Virtual coupling (Adams & Hannaford 1999, hapticfmu.models.coupling): the loop in theory
(hapticfmu.analysis.coupling) and through the FMUs, and the coupling's passivity condition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hapticfmu.analysis import sampled_data_admittance
from hapticfmu.analysis.coupling import coupled_energy_per_cycle, coupling_margin
from hapticfmu.analysis.stability import pole_boundary
from orchestrator.core.master import simulate_to_arrays
from orchestrator.runner import prepare
from orchestrator.studies.measure import loop_params, measure_admittance
from orchestrator.studies.passivity import energy_test

from helpers.cli import in_process


def test_the_handle_rests_where_the_wall_and_coupling_springs_in_series_hold_the_push():
    y, _ = simulate_to_arrays(prepare("paper-coupling", stop_time=10.0))
    expected = 2.0 / 200.0 + 2.0 / 1000.0  # x = F (1/K + 1/K_vc), the load cancelled
    assert y["plant.x"][-1] == pytest.approx(expected, rel=1e-6)
    assert y["coupling.x_e"][-1] == pytest.approx(2.0 / 200.0, rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("extra", [[], ["coupling.velocity_from_position=true",
                                        "wall.velocity_from_position=true"]],
                         ids=["sampled", "backward-difference"])
def test_admittance_through_the_fmus_is_the_exact_coupled_loop(extra):
    omegas = [3.0, 17.0, 100.0, 500.0]
    measured = measure_admittance("paper-coupling", omegas, extra)
    exact = sampled_data_admittance(loop_params("paper-coupling", extra), np.array(omegas))
    np.testing.assert_array_less(np.abs(measured / exact - 1), 1e-6)


def test_the_stability_boundary_through_the_fmus_is_the_coupled_loops():
    """Behind the coupling the wall acts on the virtual tool once a sample: the loop's limit
    moves to the virtual side, about 2 (B_vc + B) / T, and the co-simulation turns unstable
    at a K past the exact boundary (its slow growth there, 0.5 s an e-fold at 1.1 times, is
    seen within a 4 s run from 1.3 times)."""
    from orchestrator.studies.stability import stability_map

    base = loop_params("paper-coupling")
    bound = pole_boundary(base, K_high=1e6)
    assert bound == pytest.approx(2 * (1.0 + 1.0) / base.T, rel=0.05)
    Ks = [round(bound * f) for f in (0.9, 0.97, 1.3, 1.5)]
    (result,) = stability_map("paper-coupling", base, Ks, [1.0], stop_time=4.0, jobs=2)
    assert result.cosim_stable_K < result.pole_K <= result.cosim_unstable_K, result


def test_the_coupling_alone_meets_colgate_and_schenkel_as_adams_and_hannaford_ask():
    p = loop_params("paper-coupling")
    c = p.coupling
    assert coupling_margin(p, True) == pytest.approx(p.b - c.K_vc * p.T / 2 - abs(c.B_vc),
                                                     abs=1e-9)
    # the sampled velocity: its damping helps nowhere near Nyquist (2b/T whatever B_vc)
    assert coupling_margin(p, False) == pytest.approx(p.b - c.K_vc * p.T / 2,
                                                      abs=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("K_vc, passive", [(1000.0, True), (1400.0, False)])
def test_through_the_fmus_the_display_is_passive_exactly_when_the_coupling_is(K_vc, passive):
    """The handle moved by a sine, the coupling on the backward difference: with the coupling
    passive (K_vc < 2 (b - B_vc)/T = 1132 N/m) no motion gains energy, whatever the wall
    behind it; past it, the motion straight between the samples near Nyquist does."""
    base = [f"coupling.K_vc={K_vc}", "coupling.velocity_from_position=true"]
    p = loop_params("paper-coupling", base)
    assert (coupling_margin(p, True) >= 0) == passive
    omegas = [2 * math.pi / (n * p.T) for n in (2.05, 2.5, 6.0, 600.0)]
    measured = energy_test("paper-coupling", omegas, base)
    for r in measured:  # each motion's energy is the coupled loop's, tool and wall included
        assert r.least_dissipating == pytest.approx(
            coupled_energy_per_cycle(p, True, r.omega, 1e-3), rel=1e-6, abs=1e-15)
    assert (min(r.least_dissipating for r in measured) >= 0.0) == passive


def test_the_verdict_sees_the_coupled_loops_instability_within_two_seconds():
    from orchestrator.core.master import simulate
    from orchestrator.run_io.verdict import StabilityWatch

    watch = StabilityWatch()
    result = simulate(prepare("paper-coupling", ["wall.K=5600"], stop_time=2.0), [watch])
    assert result.verdict.startswith("unstable: plant.v oscillates with a growing amplitude")


@pytest.mark.slow  # the whole passivity report: energy tests through the FMUs, the Bc table
def test_hapticfmu_passivity_behind_a_coupling_states_the_couplings_condition(fmus, tmp_path):
    """Before, the command judged the wall's law on the handle, which the device does not
    feel behind the coupling."""
    import json

    proc = in_process("passivity", "paper-coupling", "--set",
                          "coupling.velocity_from_position=true", "--set",
                          "controller.velocity_from_position=true", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert "virtual coupling" in report["condition"]
    assert report["margin_Ns_per_m"] == pytest.approx(1.566 - 1000 * 1e-3 / 2 - 1.0, abs=1e-9)
    # b > K_vc T/2 + |B_vc + Bc|: the controller's damping on the same encoder velocity adds
    # to the coupling's
    assert report["largest_passive_Bc_Ns_per_m"] == pytest.approx(0.066, abs=1e-6)
    assert min(r["least_dissipating_J"] for r in report["energy_test"]) >= 0.0


def test_behind_a_coupling_an_unstable_virtual_side_is_not_passive_and_does_not_crash(
        fmus, tmp_path):
    proc = in_process("passivity", "paper-coupling", "--set", "wall.K=5000", "--set",
                          "wall.B=0", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "not passive" in proc.stdout and "tool and wall behind it are unstable" in proc.stdout


def test_what_the_coupled_analysis_does_not_model_is_refused_in_one_line(fmus, tmp_path):
    proc = in_process("stability", "paper-coupling", "--set", "wall.velocity_cutoff=100",
                      cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("modelled with an unfiltered wall velocity")
    assert "Traceback" not in proc.stderr


def test_a_sweeps_j_behind_a_coupling_is_the_exact_loops(tmp_path):
    from hapticfmu.analysis import index_frequency_domain
    from orchestrator.studies.sweep import Point, SweepJob, run_sweep

    points = [Point((f"coupling.K_vc={k}",)) for k in (200.0, 5000.0)]
    swept = run_sweep(SweepJob("paper-coupling", (), 0.2), points, jobs=1)
    for point, result in zip(points, swept):
        p = loop_params("paper-coupling", list(point.assignments))
        assert result.metrics["J"] == pytest.approx(
            index_frequency_domain(p, model="sampled"), rel=1e-12)
