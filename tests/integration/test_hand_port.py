"""Passivity with the DOB on: the loop seen by the hand, whose force is held over each
step, is passive when Re Z_h >= 0 up to Nyquist (Z_h = F_h / mean handle velocity over the
step); the energy a sine force puts in through the FMUs is that condition's, to 1e-6."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams, sampled_data_admittance
from hapticfmu.analysis.passivity import (
    hand_energy_per_cycle,
    hand_impedance,
    hand_port_margin,
    largest_passive_bc_hand,
)
from hapticfmu.analysis.stability import damping_edge

from helpers.cli import in_process

ENCODER = ["wall.velocity_from_position=true", "controller.velocity_from_position=true"]
DOB_ENCODER = ["dob.velocity_from_position=true", *ENCODER]


def test_at_low_frequency_the_hand_feels_the_damping():
    """Re Z_h -> b + B + Bc - K T/2 as omega -> 0, with the DOB on or off: the held spring
    force lags half a sample, -K T/2 of damping (Colgate & Schenkel's KT/2)."""
    for p in (LoopParams(), LoopParams(dob=True, Bc=3.0), LoopParams(dob=True, B=0.0, K=2000.0)):
        assert hand_impedance(p, np.array([1e-2]))[0].real == pytest.approx(
            p.b + p.B + p.Bc - p.K * p.T / 2, rel=1e-6)


def test_a_matched_dob_leaves_the_hands_port_as_it_is():
    """With M_n = m, B_n = b the DOB's nominal inverse of the held inputs is exact: it
    estimates the zero disturbance, and Z_h is the DOB-off one (1e-8)."""
    w = np.linspace(1.0, math.pi / 1e-3, 500)
    on, off = (hand_impedance(LoopParams(dob=dob, Bc=3.0), w) for dob in (True, False))
    np.testing.assert_allclose(on, off, rtol=1e-8)


def test_the_sampled_velocity_is_not_the_port():
    """Re Yt(e^{jwT}) of the sampled velocity v[k] is negative near Nyquist even for the bare
    device (v[k] starts the step; it is not its mean), while the bare device's Z_h is
    positive: a mass and a damper take energy from a held force."""
    bare = LoopParams(K=0.0, B=0.0)
    w = np.array([2000.0, 3000.0])
    assert np.all(sampled_data_admittance(bare, w).real < 0)
    assert np.all(hand_impedance(bare, w).real > 0)


@pytest.mark.slow
def test_the_largest_passive_bc_with_the_sampled_velocity_is_the_damping_edge():
    """Passive to the hand for every Bc up to where the loop turns unstable."""
    p = LoopParams(dob=True)
    assert largest_passive_bc_hand(p) == pytest.approx(damping_edge(p) - p.B, rel=1e-6)
    assert hand_port_margin(replace(p, Bc=1.01 * (damping_edge(p) - p.B)))[0] == -math.inf


def test_a_dob_on_an_encoder_velocity_is_active():
    """The DOB's nominal inverse on the backward difference of position, not the velocity the
    plant's exact discretization needs, injects energy: active at Bc = 0 already."""
    p = LoopParams(dob=True, dob_bd=True)
    margin, omega = hand_port_margin(p)
    assert margin < -5.0 and 500.0 < omega < 3000.0
    assert math.isnan(largest_passive_bc_hand(p))


def _near(omega: float, T: float = 1e-3) -> float:
    """The frequency next to omega whose 20 periods are a whole number of steps."""
    return 2 * math.pi / (round(20 * 2 * math.pi / (omega * T)) / 20 * T)


@pytest.mark.slow
@pytest.mark.parametrize("factor, passive", [(0.98, True), (1.02, False)])
def test_the_dob_on_bound_is_where_the_fmus_energy_turns_negative(fmus, factor, passive):
    """DOB on, encoder velocity in wall and controller: the loop is passive to the hand up to
    Bc* = 4.913 N s/m. 2 % either side, a sine force through the FMUs at the margin's
    frequency puts in energy (passive) or takes it out (active), each energy the analysis's
    to 1e-6."""
    from orchestrator.studies.passivity import hand_energy_test

    p = LoopParams(dob=True, wall_bd=True, controller_bd=True)
    bound = largest_passive_bc_hand(p)
    assert bound == pytest.approx(4.913, abs=1e-3)
    q = replace(p, Bc=factor * bound)
    margin, at = hand_port_margin(q)
    assert (margin >= 0) == passive
    omegas = [_near(at), 2 * math.pi / 0.02]
    measured = hand_energy_test("paper-proposed", omegas, [*ENCODER, f"controller.Bc={q.Bc}"])
    for r in measured:
        assert r.energy_per_cycle == pytest.approx(hand_energy_per_cycle(q, r.omega, 1.0),
                                                   rel=1e-6)
    assert (measured[0].energy_per_cycle >= 0) == passive
    assert measured[1].energy_per_cycle > 0  # the damping at 314 rad/s


@pytest.mark.slow  # the whole passivity report: energy tests through the FMUs, the Bc table
def test_passivity_cli_reports_the_hand_port_with_the_dob_on(fmus, tmp_path):
    proc = in_process("passivity", "--set", "dob.velocity_from_position=true", "--json",
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    hand = json.loads(proc.stdout)["hand_port"]
    p = LoopParams(dob=True, dob_bd=True, Bc=3.0)
    assert hand["dob"] is True and hand["passive"] is False
    assert hand["margin_Ns_per_m"] == pytest.approx(hand_port_margin(p)[0], rel=1e-12)
    assert hand["largest_passive_Bc_Ns_per_m"] == "nan"
    energies = {r["omega_rad_per_s"]: r["sine_force_J"] for r in hand["energy_test"]}
    assert energies[2 * math.pi / 6e-3] < 0  # active through the FMUs, 6 steps a period
    for omega, energy in energies.items():
        assert energy == pytest.approx(hand_energy_per_cycle(p, omega, 1.0), rel=1e-5)


@pytest.mark.slow  # the whole passivity report: energy tests through the FMUs, the Bc table
def test_a_loop_that_settles_too_slowly_is_not_energy_tested(fmus, tmp_path):
    """K = 3100 N/m, B = 0 is just inside the Z-width: its slowest mode takes ~27 min to
    settle, so the hand's energy test says why it did not run instead of running for hours."""
    proc = in_process("passivity", "paper-typical", "--set", "wall.K=3100", "--set",
                          "wall.B=0", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    hand = json.loads(proc.stdout)["hand_port"]
    assert hand["energy_test"] == [] and "s to settle" in hand["energy_test_not_run"]
    assert hand["passive"] is True
