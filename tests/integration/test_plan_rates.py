"""Plans of a multi-rate loop (orchestrator.core.plans): one plan per period, however many
base steps the period holds, and runs of coprime rates that set up small."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from orchestrator import prepare, simulate
from orchestrator.core import plans as loop_module
from orchestrator.core.master import simulate_to_arrays

MULTI_RATE = """extends = "paper-proposed"
[experiment]
stop_time = 0.4
[components.controller]
step = 0.002
[components.dob]
step = 0.003
[components.wall]
step = 0.002
"""

# 0.1 ms base, components at 2.9, 3.1, 3.7 and 4.1 ms: the decimations' lcm is 1 363 783
COPRIME = """extends = "paper-typical"
[experiment]
step = 0.0001
stop_time = 0.02
[components.controller]
step = 0.0029
[components.dob]
step = 0.0031
[components.wall]
step = 0.0037
[components.zoh]
step = 0.0041
"""


def _scenario(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def _made_plans(monkeypatch) -> list[loop_module.Plans]:
    """Every Plans made from here on, as it is made."""
    made: list[loop_module.Plans] = []
    original = loop_module.Plans.__init__

    def spy(self, calls):
        original(self, calls)
        made.append(self)

    monkeypatch.setattr(loop_module.Plans, "__init__", spy)
    return made


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_per_step_plans_give_the_planned_runs_arrays_bit_for_bit(fmus, tmp_path, monkeypatch,
                                                                 master):
    scenario = _scenario(tmp_path, "mr", MULTI_RATE)
    planned, t_planned = simulate_to_arrays(prepare(scenario, master=master))
    monkeypatch.setattr(loop_module, "PERIOD_CAP", 1)  # every plan picked per base step
    made = _made_plans(monkeypatch)
    per_step, t_per_step = simulate_to_arrays(prepare(scenario, master=master))
    assert {p.period for p in made} == {6} and all(p.by_residue == () for p in made)
    assert np.array_equal(t_planned, t_per_step)
    assert planned.keys() == per_step.keys()
    for key in planned:
        assert np.array_equal(planned[key], per_step[key]), key
    assert planned["plant.x"].std() > 0  # the run did something


def test_plans_of_coprime_rates_keep_no_version_per_residue():
    calls = [(n, loop_module.FmiCall((), print, (n,), None, f"call{n}"))  # type: ignore[arg-type]
             for n in (1, 29, 31, 37, 41)]
    tracemalloc.start()
    try:
        plans = loop_module.Plans(calls)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert plans.period == 29 * 31 * 37 * 41
    assert plans.by_residue == ()
    assert peak < 1_000_000  # bytes (one version per residue took hundreds of MB)
    assert [c.name for c in plans.at(0)] == ["call1", "call29", "call31", "call37", "call41"]
    assert [c.name for c in plans.at(29 * 37)] == ["call1", "call29", "call37"]
    assert [c.name for c in plans.at(5)] == ["call1"]


def test_a_coprime_multi_rate_scenario_sets_up_small_and_runs(fmus, tmp_path, monkeypatch):
    scenario = _scenario(tmp_path, "lcm", COPRIME)
    made = _made_plans(monkeypatch)
    system = prepare(scenario)
    assert sorted(c.decimation for c in system.components.values()) == [1, 1, 29, 31, 37, 41]
    result = simulate(system, [])
    assert result.steps == 200 and result.outcome == "completed"
    assert len(made) == 3
    assert all(p.period == 1_363_783 and len(p.by_residue) <= loop_module.PERIOD_CAP
               for p in made)
