"""Our master, the command line and the exports with FMI 3.0 FMUs: the same hot path, the same
numbers as FMI 2.0 bit for bit."""

from __future__ import annotations

import json
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from orchestrator import prepare, simulate
from orchestrator.core.master import ArrayRecorder, simulate_to_arrays
from orchestrator.errors import FmuError
from orchestrator.supply.build import BUILTIN_FMUS, ensure_fmu

from helpers.cli import in_process

MULTI_RATE = """extends = "paper-proposed"
[experiment]
stop_time = 0.3
[components.controller]
step = 0.002
[components.dob]
step = 0.003
"""


def _versions(scenario: str, **experiment) -> list[dict[str, np.ndarray]]:
    runs = []
    for fmi in (2, 3):
        system = prepare(scenario, fmi=fmi, **experiment)
        assert {c.model_description.fmiVersion for c in system.components.values()} == \
            {f"{fmi}.0"}
        runs.append(simulate_to_arrays(system)[0])
    return runs


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("scenario", ["paper-proposed", "paper6-proposed", "multi-rate"])
@pytest.mark.parametrize("native", ["1", "0"])  # the stepper in C, the Python loop
def test_an_fmi3_run_records_what_the_fmi2_run_does_bit_for_bit(fmus3, monkeypatch, tmp_path,
                                                                scenario, master, native):
    monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", native)
    if scenario == "multi-rate":
        scenario = str(tmp_path / "multi.toml")
        Path(scenario).write_text(MULTI_RATE)
    fmi2, fmi3 = _versions(scenario, stop_time=0.6, master=master)
    assert fmi2.keys() == fmi3.keys()
    for name in fmi2:
        assert np.array_equal(fmi2[name], fmi3[name]), name
    assert np.ptp(fmi3["plant.x" if "plant.x" in fmi3 else "plant.x_x"]) > 1e-3


def test_the_scenario_key_and_the_option_choose_the_version(run_cli, fmus3, tmp_path):
    scenario = tmp_path / "three.toml"
    scenario.write_text('extends = "paper-proposed"\n[experiment]\nfmi = 3\nstop_time = 0.2\n')
    system = prepare(str(scenario))
    assert {c.fmu_path for c in system.components.values()} == \
        {ensure_fmu(k, fmi=3) for k in ("operator", "plant", "zoh", "dob", "wall", "controller")}
    assert prepare(str(scenario), fmi=2).components["plant"].fmu_path == ensure_fmu("plant")
    # the runs and the scenario's refusal in this process (run_command); --fmi 4 through the
    # real entry point
    proc = in_process("run", str(scenario), "-o", str(tmp_path / "three.mcap"),
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    from hapticfmu.results import read

    versions = read(tmp_path / "three.mcap").metadata["hapticfmu.run"]["fmi_versions"].split()
    assert len(versions) == 6 and all(v.endswith("=3.0") for v in versions)
    for fmi in ("3", "2"):
        twin = in_process("run", "paper-proposed", "--fmi", fmi, "--stop-time", "0.2", "-o",
                              str(tmp_path / f"fmi{fmi}.mcap"), cwd=tmp_path)
        assert twin.returncode == 0, twin.stderr
        assert proc.stdout.splitlines()[1] == twin.stdout.splitlines()[1]  # the final values
    two, three = read(tmp_path / "fmi2.mcap"), read(tmp_path / "fmi3.mcap")
    assert np.array_equal(two.time_ns, three.time_ns) and two.keys() == three.keys()
    for name in two:  # the recordings, read back from the files
        assert np.array_equal(two[name], three[name]), name
    bad = run_cli("run", "--fmi", "4", "-o", str(tmp_path / "x.mcap"))
    assert bad.returncode == 2 and "--fmi" in bad.stderr
    scenario.write_text('extends = "paper-proposed"\n[experiment]\nfmi = "3"\n')
    bad = in_process("check", str(scenario), cwd=tmp_path)
    assert bad.returncode == 2 and "'experiment.fmi'" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_build_writes_every_fmi3_fmu_and_keeps_one_cache_entry_per_version(fmus, tmp_path):
    # the command's function in this process (the docs run `hapticfmu build` for real)
    proc = in_process("build", "--fmi", "3", "-o", str(tmp_path / "fmus"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    written = sorted((tmp_path / "fmus").glob("*.fmu"))
    assert len(written) == len(BUILTIN_FMUS)
    assert {read_model_description(str(f)).fmiVersion for f in written} == {"3.0"}
    for key in BUILTIN_FMUS:
        three = ensure_fmu(key, fmi=3)
        assert three.parent != fmus[key].parent and three.name == fmus[key].name
        stamp = three.stat().st_mtime_ns
        assert ensure_fmu(key, fmi=3) == three and three.stat().st_mtime_ns == stamp


STOPPING = """extends = "paper-typical"
name = "stopping"
[experiment]
stop_time = 1.0
[components.stop]
fmu = "{fmu}"
parameters = {{ stop_time = 0.3 }}
[connections]
"dob.F" = ["stop.u"]
"stop.y" = ["zoh.F_in"]
"""


def test_an_fmi3_fmu_asking_to_stop_stops_the_run_from_c_and_from_python(
        fmus, stop_fmu3, tmp_path, monkeypatch):
    """FMI 2 FMUs and a foreign FMI 3 FMU in one run, whose fmi3DoStep asks to terminate."""
    scenario = tmp_path / "stopping.toml"
    scenario.write_text(STOPPING.format(fmu=stop_fmu3))
    messages = []
    for native in ("1", "0"):
        monkeypatch.setenv("HAPTICFMU_NATIVE_LOOP", native)
        recorder = ArrayRecorder()
        with pytest.raises(FmuError) as caught:
            simulate(prepare(str(scenario)), [recorder])
        messages.append(str(caught.value))
        assert recorder.time_ns[-1] == 300_000_000  # the point the step left from was kept
    assert messages[0] == messages[1]
    assert messages[0].startswith("component 'stop': fmi3DoStep returned ok and asked to "
                                  "terminate the simulation at t = 0.3 s")


def test_a_saved_fmi3_run_continues_on_the_fmi3_fmus_only(fmus3, tmp_path):
    state = tmp_path / "three.hfstate"
    proc = in_process("run", "--fmi", "3", "--stop-time", "0.2", "-o",
                          str(tmp_path / "a.mcap"), "--save-state", str(state), "--at", "0.1",
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads(zipfile.ZipFile(state).read("manifest.json"))
    assert manifest["experiment"]["fmi"] == 3
    assert {c["guid"] for c in manifest["components"].values()} == \
        {read_model_description(str(ensure_fmu(k, fmi=3))).guid
         for k in ("operator", "plant", "zoh", "dob", "wall", "controller")}
    # (test_run_state refuses states through the real command line)
    bad = in_process("run", "--from-state", str(state), "--fmi", "2", "-o",
                     str(tmp_path / "b.mcap"), cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stderr.strip().endswith("--fmi 2: the state was saved from a run of the FMI 3 FMUs")


@pytest.mark.parametrize("array", ["y", "u"])
def test_an_fmi3_array_the_run_would_exchange_is_refused_in_one_line(stop_fmu3, tmp_path, array):
    fmu = tmp_path / "arrays.fmu"
    with zipfile.ZipFile(stop_fmu3) as src, zipfile.ZipFile(fmu, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                tag = f'<Float64 name="{array}" '.encode()
                head, _, tail = data.partition(tag)
                element, _, rest = tail.partition(b"/>")
                data = head + tag + element + b'><Dimension start="2"/></Float64>' + rest
            dst.writestr(item, data)
    scenario = tmp_path / "arrays.toml"
    scenario.write_text(STOPPING.format(fmu=fmu))
    from orchestrator.errors import ScenarioError

    with pytest.raises(ScenarioError, match=rf"component 'stop': .*arrays.fmu: "
                                            rf"(output|input) '{array}' is an array"):
        prepare(str(scenario))


@pytest.fixture(scope="module")
def exported3(fmus3, tmp_path_factory):
    """An export in this process (run_command): the archive is what these tests are about."""
    def export(command: str, scenario: str, suffix: str) -> Path:
        out = tmp_path_factory.mktemp(command) / f"{scenario}.{suffix}"
        proc = in_process(command, scenario, "--fmi", "3", "-o", str(out), cwd=out.parent)
        assert proc.returncode == 0, proc.stderr
        return out

    return export


@pytest.mark.parametrize("master", ["gauss-seidel", "jacobi"])
def test_an_fmi3_ssp_runs_as_the_scenario_it_came_from(exported3, master):
    from fmpy.ssp.ssd import read_ssd

    archive = exported3("export-ssp", "paper-proposed", "ssp")
    read_ssd(str(archive), validate=True)
    with zipfile.ZipFile(archive) as ssp:
        fmus = [n for n in ssp.namelist() if n.endswith(".fmu")]
        assert len(fmus) == 6 and all(_fmi3(ssp, n) for n in fmus)
    from_ssp = simulate_to_arrays(prepare(str(archive), stop_time=0.5, master=master))[0]
    direct = simulate_to_arrays(prepare("paper-proposed", stop_time=0.5, master=master,
                                        fmi=3))[0]
    assert from_ssp.keys() == direct.keys()
    for name in direct:
        assert np.array_equal(from_ssp[name], direct[name]), name


def _fmi3(ssp: zipfile.ZipFile, name: str) -> bool:
    import io

    with zipfile.ZipFile(io.BytesIO(ssp.read(name))) as fmu:
        return b'fmiVersion="3.0"' in fmu.read("modelDescription.xml")


@pytest.mark.parametrize("scenario", ["paper-proposed", "paper6-proposed"])
def test_the_loop_as_one_fmi3_fmu_is_our_jacobi_run(exported3, scenario):
    loop = exported3("export-fmu", scenario, "fmu")
    assert validate_fmu(str(loop)) == []
    md = read_model_description(str(loop))
    assert md.fmiVersion == "3.0" and all(not u.dependencies for u in md.outputs)
    outputs = {v.name: v.unit for v in md.modelVariables if v.causality == "output"}
    assert all(outputs.values()) and outputs["wall.F" if "wall.F" in outputs else "wall.F_x"] == "N"
    with zipfile.ZipFile(loop) as archive:
        inner = [n for n in archive.namelist() if n.startswith("resources/")
                 and "/binaries/" in n]
        assert inner and all("/binaries/x86_64-linux/" in n for n in inner)
    check = subprocess.run(["fmutool", "-input", str(loop), "-check"], capture_output=True,
                           text=True, timeout=120)
    assert check.returncode == 0 and "No semantic error against the FMI-3" in check.stdout + \
        check.stderr
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    stop = 0.3  # the push, the wall's contact and the overshoot (plant.x peaks at 0.2 s)
    times = np.arange(0.0, stop + 5e-4, 1e-3)
    force = np.zeros(len(times), dtype=[("time", float)] + [(n, float) for n in inputs])
    force["time"] = times
    force[inputs[0]] = 2.0
    theirs = simulate_fmu(str(loop), stop_time=stop, output_interval=1e-3, input=force)
    recorder = ArrayRecorder()
    simulate(prepare(scenario, stop_time=stop, master="jacobi", fmi=3), [recorder])
    expected = recorder.arrays()
    compared = [n for n in theirs.dtype.names if n != "time"]
    assert len(compared) == len(outputs)
    for name in compared:
        assert np.array_equal(theirs[name], expected[name]), name
    assert np.abs(expected["plant.x" if "plant.x" in expected else "plant.x_x"]).max() > 1e-3
