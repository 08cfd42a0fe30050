"""``hapticfmu coupling-design --vary``: the coupling chosen for a range of hands, checked by
an exact sampled loop of our own (the hand closed by scipy's zero-order-hold discretization,
not hapticfmu.analysis.hand) at the box's corners and at random hands, against a slightly
stiffer coupling, and through the FMUs with the worst hand."""

from __future__ import annotations

import functools
import itertools
import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.signal import cont2discrete
from threadpoolctl import threadpool_limits

from hapticfmu.analysis.admittance import sampled_data_loop
from orchestrator.cli import app
from orchestrator.core.master import simulate_to_arrays
from orchestrator.runner import prepare
from orchestrator.studies.coupling_design import RTOL, design
from orchestrator.studies.measure import loop_params

BASE = ["wall.K=3000"]
BOX = {"hand.m_h": (0.1, 0.6), "hand.k_g": (500.0, 5000.0), "hand.b_g": (1.0, 10.0)}


@pytest.fixture(scope="module")
def choice(fmus):
    return design("paper-coupling-hand", BASE, [4000.0, 16000.0, 32000.0], [2.0], BOX,
                  llewellyn=False)


@functools.cache
def _device(K_vc: float, B_vc: float):
    """The loop without the hand, its input F_h: (A, B, C), and the hand's arm and T."""
    p = loop_params("paper-coupling-hand", BASE)
    assert p.coupling is not None and p.hand is not None
    device = sampled_data_loop(replace(p, hand=None, coupling=replace(
        p.coupling, K_vc=K_vc, B_vc=B_vc)))
    return (np.asarray(device.A), np.asarray(device.B)[:, 0], np.asarray(device.C),
            p.hand.k_a, p.hand.b_a, p.T)


def _radius(K_vc: float, B_vc: float, m_h: float, k_g: float, b_g: float) -> float:
    """The loop's spectral radius with this hand, the hand's step discretized by scipy: its
    mass on the grasp (to the handle, moving at the sampled velocity over the step) and the
    arm (k_a, b_a to the intent x_d = 0), its force on the handle held over the step."""
    Ad, Bd, Cd, k_a, b_a, T = _device(K_vc, B_vc)
    # hand state (x_h, v_h, handle x) driven by the handle's held velocity
    a = np.array([[0, 1, 0], [-(k_a + k_g) / m_h, -(b_a + b_g) / m_h, k_g / m_h], [0, 0, 0]])
    b = np.array([[0.0], [b_g / m_h], [1.0]])
    phi, gamma = cont2discrete((a, b, np.eye(3), np.zeros((3, 1))), T, method="zoh")[:2]
    n = len(Ad)
    x, v = Cd[0], Cd[1]
    A = np.zeros((n + 2, n + 2))
    A[:n, :n] = Ad + np.outer(Bd, -k_g * x - b_g * v)
    A[:n, n:] = np.outer(Bd, [k_g, b_g])
    A[n:, :n] = np.outer(phi[:2, 2], x) + np.outer(gamma[:2, 0], v)
    A[n:, n:] = phi[:2, :2]
    return float(max(abs(np.linalg.eigvals(A))))


def test_stable_at_the_corners_and_random_hands_and_not_slightly_stiffer(choice):
    assert choice.refined_from == 16000.0 and 16000.0 < choice.K_vc < 32000.0
    assert choice.displayed_K == 3000.0 * choice.K_vc / (3000.0 + choice.K_vc)
    worst = choice.worst_hand
    assert worst is not None and worst.confirmed and worst.value > 0.0
    rng = np.random.default_rng(25)
    lows, highs = (np.array(v) for v in zip(*BOX.values()))
    hands = [*itertools.product(*BOX.values()), *rng.uniform(lows, highs, (40, 3))]
    with threadpool_limits(1):
        radii = [_radius(choice.K_vc, choice.B_vc, *h) for h in hands]
        at_worst = _radius(choice.K_vc, choice.B_vc, *worst.at.values())
        stiffer = [_radius(choice.K_vc * (1 + 2 * RTOL), choice.B_vc, *h)
                   for h in [tuple(worst.at.values()), *itertools.product(*BOX.values())]]
    assert max(radii) < 1.0
    assert at_worst == pytest.approx(1.0 - worst.value, abs=1e-9)  # the same loop
    assert at_worst >= max(radii) - 1e-12  # no hand tried here is worse than the worst found
    assert max(stiffer) > 1.0


def test_the_worst_hand_rings_down_through_the_fmus_and_a_stiffer_coupling_grows(choice,
                                                                                 fmus):
    worst = choice.worst_hand
    assert worst is not None
    hand = [f"{k}={v}" for k, v in worst.at.items()]

    def envelope(K_vc: float) -> list[float]:
        y, t = simulate_to_arrays(prepare("paper-coupling-hand", [
            *BASE, *hand, f"coupling.K_vc={K_vc}", f"coupling.B_vc={choice.B_vc}",
            "plant.load=0"], stop_time=2.0))
        v = y["plant.v"]
        return [float(np.ptp(v[(t >= s) & (t < s + 0.25)])) for s in (1.25, 1.75)]

    early, late = envelope(choice.K_vc)
    assert late < early  # rings down, however slowly at the edge
    early, late = envelope(1.05 * choice.K_vc)
    assert late > 1.1 * early


def test_the_command_with_a_hand_range_in_process():
    from typer.testing import CliRunner

    result = CliRunner().invoke(app, [
        "coupling-design", "paper-coupling-hand", "--set", "wall.K=3000", "--K-vc",
        "4000,16000", "--B-vc", "2", "--vary", "hand.b_g=1:10", "--no-llewellyn", "--json"])
    assert result.exit_code == 0, result.output
    r = json.loads(result.stdout)
    assert (r["K_vc_N_per_m"], r["at_grid_end"], r["llewellyn"]) == (16000.0, True, False)
    assert r["worst_hand"]["at"] == {"hand.b_g": 1.0}  # the least damped grasp
    assert r["worst_hand"]["confirmed_by_fine_grid"]
    result = CliRunner().invoke(app, ["coupling-design", "--vary", "hand.m_h=0.1:0.6"])
    assert result.exit_code == 2 and "--vary hand.m_h" in result.output
