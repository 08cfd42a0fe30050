"""identify's nominal scenario (its -o file): it keeps the user's changes, and its
TOML holds any path."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from orchestrator import prepare
from orchestrator.core.changes import Changes
from orchestrator.core.scenario import load_scenario

from helpers.cli import in_process


def _result(base=()):
    from orchestrator.studies.identify import Identification

    empty = np.zeros(0)
    return Identification("x", 3.25, 1.5, -0.5, 0.01, (5.0, 40.0), 17, empty, empty, empty,
                          tuple(base))


def test_identify_o_writes_the_users_changes_into_the_nominal_scenario(fmus, tmp_path):
    out = tmp_path / "nominal.toml"
    proc = in_process("identify", "--axis", "x", "--duration", "1", "--omega-min", "5",
                      "--omega-max", "40", "--set", "plant.platform_mass=3.0", "-o", str(out),
                      cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    system = prepare(str(out))
    assert system.components["plant"].parameters["platform_mass"] == 3.0
    # the nominal model was identified on the heavier plant the file describes
    assert system.components["dob"].parameters["M_n_x"] > 3.0


def test_write_nominal_keeps_replacements_experiment_and_typed_values(fmus, tmp_path):
    from hapticfmu.models import Waveform
    from orchestrator.studies.identify import write_nominal

    base = [Changes({"operator.waveform_x": Waveform.SINE, "plant.platform_mass": 3.0},
                    stop_time=1.5, master="jacobi", origin="study"),
            Changes(replace={"zoh": "zoh6"}, origin="study")]
    out = tmp_path / "nominal.toml"
    write_nominal(_result(base), "paper6-typical", out)
    spec = load_scenario(out).spec
    assert spec.experiment.stop_time == 1.5 and spec.experiment.master == "jacobi"
    assert spec.components["operator"].parameters["waveform_x"] == int(Waveform.SINE)
    assert spec.components["plant"].parameters["platform_mass"] == 3.0
    assert spec.components["dob"].parameters["M_n_x"] == 3.25
    assert spec.components["dob"].parameters["B_n_x"] == 1.5


@pytest.mark.parametrize("folder", ['quote"d', "back\\slash", "new\nline", "tab\tand#hash"])
def test_write_nominal_extends_a_scenario_whose_path_needs_escaping(fmus, tmp_path, folder):
    from orchestrator.studies.identify import write_nominal

    where = tmp_path / folder
    where.mkdir()
    base = where / 'my "6dof".toml'
    base.write_text('extends = "paper6-typical"\n[components.wall]\nparameters = { K_x = 321.0 }\n')
    out = tmp_path / "nominal.toml"
    write_nominal(_result(["plant.platform_mass=3.0"]), str(base), out)
    data = tomllib.loads(out.read_text(encoding="utf-8"))
    assert data["extends"] == str(base.resolve())
    spec = load_scenario(out).spec
    assert spec.components["wall"].parameters["K_x"] == 321.0  # from the extended file
    assert spec.components["plant"].parameters["platform_mass"] == 3.0
    assert spec.components["dob"].parameters["M_n_x"] == 3.25
