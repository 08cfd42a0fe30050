"""The engine's fixes after the second review: plans of coprime rates, replaced components'
earlier changes, and typed Changes validated and named as ``--set`` is."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from orchestrator import McapRecorder, prepare, simulate
from orchestrator.core import plans as loop_module
from orchestrator.core.changes import Changes
from orchestrator.core.master import simulate_to_arrays
from orchestrator.errors import ScenarioError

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


def test_replacing_a_component_drops_its_earlier_changes_and_records(fmus, tmp_path):
    from hapticfmu.results import read

    # the reviewer's repro: plant.m was set for the plant the motion FMU replaces
    system = prepare("paper-typical", ["plant.m=5", "wall.K=300"], stop_time=0.05,
                     changes=Changes({"plant.amplitude": 1e-3}, replace={"plant": "motion"},
                                     origin="energy_test"))
    assert dict(system.scenario.overridden) == {"wall.K": "--set",
                                                "plant.amplitude": "energy_test"}
    assert "m" not in system.components["plant"].parameters
    out = tmp_path / "replaced.mcap"
    result = simulate(system, [McapRecorder(out)])
    run = read(out).metadata["hapticfmu.run"]
    assert result.outcome == run["outcome"] == "completed"
    assert run["changes"] == "wall.K=300.0 plant.amplitude=0.001"


def test_a_later_parameter_on_the_replaced_component_still_applies(fmus):
    system = prepare("paper-typical", changes=[
        Changes(replace={"plant": "motion"}, origin="study"),
        Changes({"plant.amplitude": 2e-3}, origin="study")])
    assert system.components["plant"].parameters["amplitude"] == 2e-3
    assert dict(system.scenario.overridden) == {"plant.amplitude": "study"}


def test_a_relative_replacement_resolves_against_the_current_directory(fmus, tmp_path,
                                                                      monkeypatch):
    import shutil

    shutil.copy(fmus["motion"], tmp_path / "mine.fmu")
    monkeypatch.chdir(tmp_path)
    system = prepare("paper-typical", changes=Changes(replace={"plant": "mine.fmu"}))
    assert system.components["plant"].fmu_path == tmp_path / "mine.fmu"
    monkeypatch.chdir(tmp_path.parent)
    with pytest.raises(ScenarioError) as info:
        prepare("paper-typical", changes=Changes(replace={"plant": "mine.fmu"},
                                                 origin="my study"))
    message = str(info.value)
    assert message.startswith("my study: cannot replace 'plant': fmu 'mine.fmu'")
    assert "current directory" in message and "built-in scenario" not in message
    assert "\n" not in message


def test_a_typed_stop_time_error_names_its_origin(fmus):
    with pytest.raises(ScenarioError) as info:
        prepare("paper-typical", changes=Changes(stop_time=-1, origin="my study"))
    assert str(info.value) == ("my study stop_time=-1: stop_time (-1.0) must be greater than "
                               "start_time (0.0)")
    with pytest.raises(ScenarioError) as info:
        prepare("paper-typical", stop_time=-1.0)  # the command line's --stop-time
    assert str(info.value).startswith("--stop-time: stop_time (-1.0) must be greater")


@pytest.mark.parametrize(("target", "value"), [("wall.K", "abc"), ("dob.order", "2.0"),
                                               ("wall.B", None)])
def test_a_typed_value_that_is_not_a_number_is_refused_as_set_refuses_it(fmus, target, value):
    with pytest.raises(ScenarioError) as set_info:
        prepare("paper-typical", [f"{target}=abc"])
    assert str(set_info.value) == f"--set {target}=abc: 'abc' is not a number or true/false"
    with pytest.raises(ScenarioError) as info:
        prepare("paper-typical", changes=Changes({target: value}, origin="my study"))
    assert str(info.value) == (f"my study {target}={value!r}: {value!r} is not a number or "
                               f"true/false")


def test_a_typed_target_without_a_dot_is_refused(fmus):
    with pytest.raises(ScenarioError) as info:
        prepare("paper-typical", changes=Changes({"wall": 1.0}, origin="my study"))
    assert str(info.value) == "my study wall=1.0: expected COMPONENT.PARAMETER"


def test_typed_values_still_reach_the_fmus_checked(fmus):
    from hapticfmu.models import Waveform

    system = prepare("paper-typical", changes=Changes(
        {"operator.waveform": Waveform.SINE, "dob.order": np.int64(3), "wall.K": np.float64(5)},
        origin="study"))
    assert system.components["operator"].parameters["waveform"] == int(Waveform.SINE)
    assert system.components["dob"].parameters["order"] == 3
    assert system.components["wall"].parameters["K"] == 5.0
    with pytest.raises(ScenarioError, match=r"^study dob.order=0: parameter 'dob.order'"):
        prepare("paper-typical", changes=Changes({"dob.order": 0}, origin="study"))


def test_grid_assignments_can_name_their_option():
    with pytest.raises(ScenarioError, match=r"^--set-grid wall.K=x: 'x' is not a number"):
        Changes.from_assignments(["wall.K=x"], origin="--set-grid")
    assert Changes.from_assignments(["wall.K=1"], origin="--set-grid").origin == "--set-grid"
