"""Usage errors: one line on stderr naming the culprit, exit 2, no traceback, and no work
started before them (no FMU built, no recording written)."""

from __future__ import annotations

import pytest

from orchestrator.core.scenario import load_scenario
from orchestrator.errors import ScenarioError


def _one_line_exit_2(proc) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hapticfmu: error: "), proc.stderr
    return lines[0]


@pytest.mark.parametrize("body, message", [
    ("[components.wall.parameters]\nK = [1, 2]\n",
     "(line 3): 'components.wall.parameters.K': expected a number or a boolean (got [1, 2])"),
    ("[experiment]\nstoptime = 1\n",
     "(line 3): unknown key 'experiment.stoptime' (did you mean 'stop_time'?)"),
    ("[components.wall]\nparamters = { K = 1 }\n",
     "(line 3): unknown key 'components.wall.paramters' (did you mean 'parameters'?)"),
    ("[experiment]\nstep = \"a\"\n", "(line 3): 'experiment.step': expected a number (got 'a')"),
])
def test_a_scenario_error_names_the_key_what_it_takes_and_the_nearest_key(tmp_path, body,
                                                                          message):
    path = tmp_path / "s.toml"
    path.write_text('extends = "paper-typical"\n' + body)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value) == f"{path} {message}"


def test_a_recording_given_as_a_scenario_is_named_as_one(run_cli, tmp_path):
    mcap = tmp_path / "typical.mcap"
    mcap.write_bytes(b"\x89MCAP0\r\n" + bytes(64))
    line = _one_line_exit_2(run_cli("run", str(mcap), "-o", str(tmp_path / "x.mcap")))
    assert line == (f"hapticfmu: error: {mcap}: not a scenario file (an MCAP recording; a "
                    "scenario is a TOML file: hapticfmu scenarios --show NAME prints one)")
    assert not (tmp_path / "x.mcap").exists()
