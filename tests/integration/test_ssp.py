"""SSP export: a standard archive that validates and runs to the same results."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd

from hapticfmu.results import read

from helpers.cli import in_process


@pytest.fixture(scope="module")
def exported(run_cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp") / "system.ssp"
    proc = run_cli("export-ssp", "paper-proposed", "--set", "wall.K=300", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def test_exported_ssp_validates_against_the_ssp_schema(exported):
    ssd = read_ssd(str(exported), validate=True)  # fmpy's SSP 1.0 XSD
    names = {e.name for e in ssd.system.elements}
    assert names == {"operator", "plant", "wall", "controller", "dob", "zoh"}
    assert len(ssd.system.connections) == 12
    wall = next(e for e in ssd.system.elements if e.name == "wall")
    (pset,) = wall.parameterBindings[0].parameterValues
    assert {p.name: p.value for p in pset.parameters}["K"] == "300.0"
    text = zipfile.ZipFile(exported).read("SystemStructure.ssd").decode()
    assert 'baseStepSize="0.001"' in text  # the step size, as libcosim's OSP annotation


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_running_the_ssp_gives_the_scenarios_results(exported, tmp_path, master):
    a, b = tmp_path / "scenario.mcap", tmp_path / "ssp.mcap"
    common = ["--stop-time", "1", "--master", master]
    # the runs through the command line's function in this process: the recordings are the
    # claim (docs/fmus.md runs an archive through the real command line)
    assert in_process("run", "paper-proposed", "--set", "wall.K=300", *common, "-o",
                      str(a)).returncode == 0
    proc = in_process("run", str(exported), *common, "-o", str(b))
    assert proc.returncode == 0, proc.stderr
    ra, rb = read(a), read(b)
    assert set(ra) == set(rb)
    for key in ra:
        np.testing.assert_array_equal(ra[key], rb[key])


def test_broken_ssp_archives_are_refused_in_one_line(run_cli, exported, tmp_path, capsys):
    from orchestrator.cli.app import run_command

    not_zip = tmp_path / "a.ssp"
    not_zip.write_text("nope")
    no_ssd = tmp_path / "b.ssp"
    with zipfile.ZipFile(no_ssd, "w") as z:
        z.writestr("other.txt", "x")
    invalid = tmp_path / "c.ssp"
    with zipfile.ZipFile(exported) as src, zipfile.ZipFile(invalid, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b"<ssd:Elements>", b"<ssd:Elementz>", 1)
            dst.writestr(item, data)
    for path, fragment in ((not_zip, "not a zip"), (no_ssd, "no SystemStructure.ssd"),
                           (invalid, "not a valid SSP archive")):
        capsys.readouterr()  # the command line's function in this process
        assert run_command(["check", str(path)]) == 2
        stderr = capsys.readouterr().err
        assert len(stderr.strip().splitlines()) == 1 and "Traceback" not in stderr
        assert fragment in stderr and path.name in stderr
    proc = run_cli("check", str(invalid))  # and once the real command line
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "not a valid SSP archive" in proc.stderr and "Traceback" not in proc.stderr
