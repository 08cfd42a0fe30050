"""Changes to a scenario (orchestrator.core.changes): a replaced component's earlier changes
dropped and recorded, typed values validated and named as ``--set`` names them."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator import McapRecorder, prepare, simulate
from orchestrator.core.changes import Changes
from orchestrator.errors import ScenarioError


def test_replacing_a_component_drops_its_earlier_changes_and_records(fmus, tmp_path):
    from hapticfmu.results import read

    # plant.m was set for the plant the motion FMU replaces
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
