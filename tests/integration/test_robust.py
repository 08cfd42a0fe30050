"""Guarantees over parameter ranges (orchestrator.studies.robust, ``--vary``): the search
against scipy's brute force over the box, the guaranteed Z-width against the FMUs at the worst
hand, the worst passivity margin against its closed form."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brute

from hapticfmu.analysis.stability import pole_boundary
from orchestrator.core.master import simulate_to_arrays
from orchestrator.errors import DivergenceError
from orchestrator.runner import prepare
from orchestrator.studies.robust import loop_setter, robust_passivity, robust_zwidth

from helpers.cli import in_process

HANDS = {"hand.k_g": (500.0, 5000.0), "hand.m_h": (0.1, 0.6)}


@pytest.fixture(scope="module")
def guaranteed(fmus):
    return robust_zwidth("paper-hand", [], HANDS, [1.0])[1.0]


@pytest.mark.slow  # seconds of exact loops over a grid or an optimizer
def test_the_worst_hand_is_the_brute_force_minimum_over_the_box(guaranteed):
    nominal, worst = guaranteed
    p, apply = loop_setter("paper-hand", [], list(HANDS))

    def k_max(v):
        return pole_boundary(apply(p, {"hand.k_g": v[0], "hand.m_h": v[1]}))

    grid = brute(k_max, [HANDS["hand.k_g"], HANDS["hand.m_h"]], Ns=15, finish=None)
    assert worst.value <= k_max(grid) * (1 + 1e-9) and worst.confirmed
    assert worst.value < nominal
    assert worst.at == {"hand.k_g": 5000.0, "hand.m_h": 0.6}  # a corner: the stiffest, heaviest
    assert worst.value == pytest.approx(k_max([5000.0, 0.6]), rel=1e-12)


def growth(K: float) -> float:
    """The velocity's swing over the run's last half second against the half second before,
    the worst hand holding the handle (inf: diverged)."""
    try:
        y, t = simulate_to_arrays(prepare("paper-hand", [
            f"wall.K={K}", "hand.k_g=5000", "hand.m_h=0.6", "plant.load=0"], stop_time=3.0))
    except DivergenceError:
        return np.inf
    v = y["plant.v"]
    late, before = v[t >= 2.5], v[(t >= 2.0) & (t < 2.5)]
    return float(np.ptp(late) / np.ptp(before))


def test_through_the_fmus_the_worst_hand_is_stable_below_the_guarantee_and_not_above(
        guaranteed):
    _, worst = guaranteed
    assert growth(0.95 * worst.value) < 1.0
    assert growth(1.05 * worst.value) > 1.0


def test_the_worst_passivity_margin_over_the_wall_stiffness_is_b_less_kt_over_2(fmus):
    condition, nominal, worst = robust_passivity("paper-typical", [], {"wall.K": (100.0, 4000.0)})
    assert condition == "Colgate & Schenkel"
    assert worst.at == {"wall.K": 4000.0}
    assert worst.value == pytest.approx(1.566 - 4000.0 * 1e-3 / 2, rel=1e-9)
    assert nominal == pytest.approx(1.566 - 200.0 * 1e-3 / 2, rel=1e-9)


def test_stability_vary_json_and_its_refusals(run_cli, tmp_path):
    # the guarantee and one refusal in this process (run_command), the other refusal through
    # the real entry point
    proc = in_process("stability", "paper-hand", "--vary", "hand.k_g=500:5000", "--B", "1",
                          "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    (row,) = json.loads(proc.stdout)["guaranteed"]
    assert row["guaranteed_K_max_N_per_m"] < row["nominal_K_max_N_per_m"]
    assert row["confirmed_by_fine_grid"] and row["evaluations"] >= 9  # grids overlap
    proc = run_cli("passivity", "paper-typical", "--vary", "hand.k_g=500:5000")
    assert proc.returncode == 2 and "--vary hand.k_g: not a parameter" in proc.stderr
    proc = in_process("stability", "paper-hand", "--vary", "hand.k_g=5000:500", cwd=tmp_path)
    assert proc.returncode == 2 and "LOW < HIGH" in proc.stderr
