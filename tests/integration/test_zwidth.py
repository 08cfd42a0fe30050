"""The Z-width as haptics papers draw it: K_max(B) from B = 0 to the damping edge where
large damping alone turns the loop unstable, and the passivity region beside it."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.stability import damping_edge, pole_boundary, spectral_radius
from orchestrator.studies.zwidth import zwidth

from helpers.cli import in_process

P = LoopParams()


def test_the_damping_edge_of_the_sampled_velocity_is_b_coth_bt_over_2m():
    """v_{k+1} = a v_k - (1 - a)(B/b) v_k, a = exp(-bT/m): the pole reaches -1 at
    B = b (1 + a)/(1 - a) = b coth(bT/2m), about 2m/T = 1315.2 N s/m (Colgate & Brown's right
    end of the Z-width); the controller's Bc adds to B."""
    edge = P.b / math.tanh(P.b * P.T / (2 * P.m))
    assert damping_edge(P) == pytest.approx(edge, rel=1e-12)
    assert edge == pytest.approx(2 * P.m / P.T, rel=1e-5)
    assert damping_edge(replace(P, Bc=3.0)) == pytest.approx(edge - 3.0, rel=1e-12)


@pytest.mark.parametrize("p", [P, replace(P, wall_bd=True), replace(P, delay=1),
                               replace(P, wall_fc=100.0), replace(P, wall_bd=True, wall_fc=100.0,
                                                                  delay=1)],
                         ids=["sampled", "backward-difference", "delay-1", "filter-100Hz",
                              "bd-filter-delay"])
def test_the_edge_is_where_the_exact_loops_poles_leave_the_unit_circle(p):
    """Just below the edge a small K is stable, just above it no K is."""
    edge = damping_edge(p)
    assert spectral_radius(replace(p, B=0.999 * edge, K=10.0)) < 1.0
    for K in (1.0, 10.0, 1e3, 1e5):
        assert spectral_radius(replace(p, B=1.001 * edge, K=K)) > 1.0


def test_a_delay_halves_the_edge_and_a_filter_moves_it():
    assert damping_edge(replace(P, delay=1)) == pytest.approx(P.m / P.T, rel=2e-3)
    assert damping_edge(replace(P, wall_fc=100.0)) > 3 * damping_edge(P)


@pytest.mark.slow
def test_the_zwidth_curve_and_its_passive_region():
    """K_max(B) = 2(b + B)/T at small B (0.1 %), the cliff at the edge for the sampled
    velocity; the passive region is K < 2b/T (sampled velocity) or b > KT/2 + B (backward
    difference), clipped to the stable region, and closes at B = b for the latter. Ten B
    values hold every claim (four of them below 10 N s/m, the edge's cliff points always)."""
    z = zwidth(P, points=10)
    assert len([r for r in z.points if 0 < r.B < 10]) >= 4
    assert z.points[0].B == 0.0 and z.points[-1].B == pytest.approx(z.edge_B)
    assert z.points[-1].pole_K == 0.0 and z.points[-2].pole_K > 1e6  # the cliff
    small = [r for r in z.points if 0 < r.B < 10]
    for r in small:
        assert r.pole_K == pytest.approx(2 * (P.b + r.B) / P.T, rel=2e-3)
        assert r.condition_K == pytest.approx(2 * P.b / P.T, rel=1e-9)
    assert all(r.passive_K <= r.pole_K for r in z.points)
    bd = zwidth(replace(P, wall_bd=True), points=10)
    for r in bd.points:
        assert r.condition_K == pytest.approx(max(2 * (P.b - r.B) / P.T, 0.0), abs=1e-6)
    assert bd.velocity == "backward difference"


def test_the_large_damping_edge_through_the_fmus(fmus):
    """2 % below the edge a soft wall is stable through the FMUs, 2 % above it is not; with
    a one-sample delay the edge is at half of it."""
    from orchestrator.studies.sweep import SweepJob, grid_points, run_sweep

    for extra, p in (([], P), (["zoh.delay=1"], replace(P, delay=1))):
        edge = damping_edge(p)
        assert pole_boundary(replace(p, B=0.98 * edge)) > 100.0
        rows = run_sweep(SweepJob("paper-typical", (*extra, "plant.load=0", "wall.K=100"),
                                  stop_time=1.0),
                         grid_points([f"wall.B={0.98 * edge},{1.02 * edge}"]))
        assert [r.metrics["stable"] for r in rows] == [1.0, 0.0], extra


@pytest.mark.slow  # a co-simulation, the Z-width's 40 exact loops and the map, in this process
def test_stability_json_holds_the_zwidth_and_its_closure(fmus, tmp_path):
    """One K is enough: the Z-width and its closure are exact, whatever the co-simulated grid.
    In this process: test_json_output.py runs stability --json through the entry point."""
    proc = in_process("stability", "--K", "2000", "--B", "0", "--stop-time", "0.3",
                      "--set", "wall.velocity_from_position=true", "-o", str(tmp_path / "m.png"),
                      "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["velocity"] == "backward difference"
    assert report["damping_edge_Ns_per_m"] == pytest.approx(
        damping_edge(replace(P, wall_bd=True)), rel=1e-9)
    Bs = np.array([r["B_Ns_per_m"] for r in report["zwidth"]])
    assert Bs[0] == 0.0 and np.all(np.diff(Bs) > 0)
    # b for the backward difference (tests/integration/test_zwidth_closure.py: why)
    assert report["passive_closure_B_Ns_per_m"] == pytest.approx(1.566, rel=1e-8)


@pytest.mark.parametrize("p", [P, replace(P, dob=True, Bc=3.0, wall_bd=True, delay=1,
                                          wall_fc=100.0, dob_bd=True)], ids=["plain", "all"])
def test_the_loop_is_affine_in_k_and_b(p):
    """What lets the pole boundary and the damping edge build the loop twice, not per step."""
    from hapticfmu.analysis import sampled_data_loop
    from hapticfmu.analysis.stability import affine_in

    for name, value in (("K", 1234.5), ("B", 67.8)):
        a0, da = affine_in(p, name)
        direct = np.asarray(sampled_data_loop(replace(p, **{name: value})).A)
        np.testing.assert_allclose(a0 + value * da, direct, rtol=1e-12, atol=1e-12)
