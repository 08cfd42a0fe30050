"""A computation delay in fractions of a sample (hapticfmu.analysis.fractional_delay): the
exact boundary equals the whole-sample analysis at whole samples, and through the FMUs a
multi-rate loop (device and DAC on T/10, the DAC's delay in those steps) turns unstable
where it says."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.fractional_delay import delayed_pole_boundary
from hapticfmu.analysis.stability import pole_boundary
from orchestrator.core.master import simulate_to_arrays
from orchestrator.errors import DivergenceError
from orchestrator.runner import prepare


@pytest.mark.parametrize("bd", [False, True])
@pytest.mark.parametrize("samples", [0, 1, 2])
def test_at_whole_samples_it_is_the_delay_of_the_exact_loop(bd, samples):
    p = LoopParams(wall_bd=bd)
    assert delayed_pole_boundary(p, samples * p.T) == pytest.approx(
        pole_boundary(replace(p, delay=samples)), rel=1e-8)


def test_between_samples_it_follows_b_over_half_a_sample_plus_the_delay():
    p = LoopParams(B=0.0)
    for fraction in (0.25, 0.5, 0.75):
        approx = p.b / (p.T / 2 + fraction * p.T)
        assert delayed_pole_boundary(p, fraction * p.T) == pytest.approx(approx, rel=0.005)


def growth(tmp_path, K: float, fine_steps: int) -> float:
    scenario = tmp_path / f"delay{fine_steps}.toml"
    scenario.write_text(
        'extends = "paper-typical"\nname = "fractional-delay"\n[experiment]\nstep = 0.0001\n'
        'stop_time = 3.0\n'
        + "".join(f"[components.{c}]\nstep = 0.001\n" for c in ("operator", "wall",
                                                               "controller", "dob"))
        + f"[components.zoh]\nparameters = {{ delay = {fine_steps} }}\n")
    try:
        y, t = simulate_to_arrays(prepare(str(scenario), [f"wall.K={K}", "plant.load=0"]))
    except DivergenceError:
        return np.inf
    v = y["plant.v"]
    return float(np.ptp(v[t >= 2.5]) / np.ptp(v[(t >= 2.0) & (t < 2.5)]))


@pytest.mark.parametrize("fine_steps", [3, 5])
def test_through_the_fmus_the_fractional_delay_turns_unstable_where_the_analysis_says(
        fmus, tmp_path, fine_steps):
    K_max = delayed_pole_boundary(LoopParams(), fine_steps * 1e-4)
    assert growth(tmp_path, 0.95 * K_max, fine_steps) < 1.0
    assert growth(tmp_path, 1.05 * K_max, fine_steps) > 1.0
