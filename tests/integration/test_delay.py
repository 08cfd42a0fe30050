"""Computation delay: the DAC's output lags its command by d samples, in the FMU and in
the exact sampled-data analysis; the Z-width shrinks as the known bound says."""

from __future__ import annotations

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams, sampled_data_admittance
from hapticfmu.analysis.stability import pole_boundary
from hapticfmu.models.zoh_dac import ZohDac, ZohDacParams
from orchestrator.studies.measure import loop_params, measure_admittance


def test_the_dac_outputs_the_command_of_d_samples_before():
    dac = ZohDac(ZohDacParams(delay=2))
    commands = [1.0, 2.0, 3.0, 4.0, 5.0]
    seen = []
    for k, c in enumerate(commands):
        seen.append(dac.outputs(k * 1e-3, (c,))[0])
        dac.advance(k * 1e-3, 1e-3, (c,))
    assert seen == [0.0, 0.0, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("B", [0.0, 1.0, 2.0])
@pytest.mark.parametrize("delay", [0, 1, 2])
def test_the_z_width_with_a_delay_is_the_known_bound(B, delay):
    """K_max ~ (b + B) / (T/2 + t_d): Gil, Avello, Rubio, Florez (IEEE T-RO 2004) for
    t_d = 0, 2(b + B)/T; Diolaiti, Niemeyer, Barbagli, Salisbury (IEEE T-RO 2006),
    2b/(T + 2 t_d). The exact discrete-pole boundary is within 0.2 % of it."""
    p = LoopParams(B=B, delay=delay)
    approx = (p.b + B) / (p.T / 2 + delay * p.T)
    assert pole_boundary(p) == pytest.approx(approx, rel=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("scenario, extra", [
    ("paper-typical", ["zoh.delay=1"]),
    ("paper-proposed", ["zoh.delay=2", "wall.velocity_cutoff=100"]),
], ids=["typical-1", "proposed-2-filtered"])
def test_admittance_with_a_delay_through_the_fmus_is_the_exact_one(fmus, scenario, extra):
    omegas = [3.0, 17.0, 100.0, 500.0]
    measured = measure_admittance(scenario, omegas, extra)
    p = loop_params(scenario, extra)
    assert p.delay > 0
    exact = sampled_data_admittance(p, np.array(omegas))
    np.testing.assert_array_less(np.abs(measured / exact - 1), 1e-6)


@pytest.mark.slow
def test_the_stability_map_with_one_sample_of_delay(fmus):
    """One sample of delay shrinks the Z-width to a third; co-simulated, the loop turns
    unstable at the first grid K past the exact boundary."""
    from orchestrator.studies.stability import stability_map

    base = loop_params("paper-typical", ["plant.load=0", "zoh.delay=1"])
    # the grid's points either side of each boundary (1044 at B = 0, 1711 at B = 1), the
    # same bracket the 100 N/m grid from 800 to 2200 gave, with 8 co-simulations for 30
    Ks = [1000.0, 1200.0, 1600.0, 1800.0]
    (b0, b1) = stability_map("paper-typical", base, Ks, [0.0, 1.0],
                             assignments=["plant.load=0", "zoh.delay=1"], stop_time=2.0,
                             jobs=2)
    for b in (b0, b1):
        assert b.cosim_stable_K < b.pole_K <= b.cosim_unstable_K, b
    assert b0.pole_K == pytest.approx(pole_boundary(LoopParams(B=0.0)) / 3, rel=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("delay", [1, 2])
def test_passivity_with_a_delay_is_the_known_bound_and_the_fmus_agree(fmus, delay):
    """Without wall damping the display is passive for K < 2b/(T + 2 t_d) (Diolaiti et al.
    2006); each sine's energy per cycle through the FMUs is the analysis's, and the motion
    straight between the samples of a sine near Nyquist gains energy just past the bound."""
    import math
    from dataclasses import replace

    from hapticfmu.analysis.passivity import energy_per_cycle, passivity_boundary
    from orchestrator.studies.passivity import energy_test

    p = LoopParams(B=0.0, delay=delay, wall_bd=True)
    bound = passivity_boundary(p, True)
    assert bound == pytest.approx(2 * p.b / (p.T + 2 * delay * p.T), rel=1e-6)
    omegas = [2 * math.pi / (n * p.T) for n in (2.05, 2.5, 6.0, 600.0)]
    for factor, passive in ((0.98, True), (1.02, False)):
        K = factor * bound
        measured = energy_test("paper-typical", omegas, [
            f"zoh.delay={delay}", f"wall.K={K}", "wall.B=0", "wall.velocity_from_position=true"])
        for r in measured:
            assert r.least_dissipating == pytest.approx(energy_per_cycle(
                replace(p, K=K), True, r.omega, 1e-3, "least-dissipating"), rel=1e-6)
        assert (min(r.least_dissipating for r in measured) >= 0.0) == passive
