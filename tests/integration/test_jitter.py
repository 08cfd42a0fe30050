"""Jitter through the FMUs (paper-jitter: the device and the DAC on T/10, the DAC's latency
0..5 fine steps per command): a law that draws no latency is the plain multi-rate loop bit for
bit, a jittered one is not, and 5 % either side of the analysis' boundary (of 0.6..1.1 T,
across a sample: the chain of pairs) the co-simulated loop rings down and grows;
``hapticfmu jitter`` in process."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.fractional_delay import delayed_pole_boundary
from hapticfmu.analysis.jitter import mean_square_boundary, uniform
from orchestrator.cli.app import run_command
from orchestrator.core.changes import Changes
from orchestrator.core.master import simulate_to_arrays
from orchestrator.runner import prepare
from orchestrator.studies.jitter import STOP_TIME, growth, jitter_loop


def short_run(**zoh):
    changes = Changes({f"zoh.{k}": v for k, v in zoh.items()}, origin="the test")
    return simulate_to_arrays(prepare("paper-jitter", changes=changes, stop_time=0.1))[0]


def test_no_latency_drawn_is_the_plain_loop_bit_for_bit(fmus):
    plain = short_run(jitter=0)
    never_late = short_run(jitter_distribution=1, jitter_late=0.0)
    assert all(np.array_equal(plain[k], never_late[k]) for k in plain)
    jittered = short_run(jitter_seed=2)
    assert not np.array_equal(jittered["zoh.F"], plain["zoh.F"])


def test_the_cosimulated_loop_turns_unstable_where_the_analysis_says(fmus):
    assert jitter_loop(prepare("paper-jitter")).latency == uniform(5, 10)
    # 0.6..1.1 T: across a sample, each step's matrix depends on two draws
    across = Changes({"zoh.delay": 6, "zoh.jitter": 5}, origin="the test")
    found = jitter_loop(prepare("paper-jitter", changes=across))
    assert found.latency == uniform(5, 10, delay=6) and found.loop == LoopParams(K=200.0)
    K_max = mean_square_boundary(found.loop, found.latency)
    for factor, grows in ((0.95, False), (1.05, True)):
        K = Changes({"wall.K": factor * K_max}, origin="the test")
        system = prepare("paper-jitter", changes=[across, K], stop_time=STOP_TIME)
        assert (growth(system, "plant") > 1.0) == grows, factor


def test_the_command_gives_the_analysis_and_names_a_bad_latency(fmus, capsys):
    assert run_command(["jitter", "--max", "0.3", "--no-cosim", "--runs", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["latency_fine_steps"] == [0, 1, 2, 3] and data["seeds"] == []
    assert data["mean_square_K_max_N_per_m"] == mean_square_boundary(LoopParams(), uniform(3, 10))
    assert data["constant_delay_at_worst_K_max_N_per_m"] == pytest.approx(
        delayed_pole_boundary(LoopParams(), 0.3e-3), rel=1e-9)
    assert run_command(["jitter", "--max", "0.55", "--no-cosim"]) == 2
    assert capsys.readouterr().err.strip() == (
        "hapticfmu: error: --max 0.55: not a whole number of the DAC's fine steps (10 a sample "
        "in built-in scenario 'paper-jitter')")
