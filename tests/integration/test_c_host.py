"""Our FMUs in a host that is not a Python process: a plain C program, no libpython preloaded.

The runtime starts a Python itself (fmus/runtime/python_embed.c). Tried as a stranger would:
under ``env -i``, with a bare ``PATH``, from an FMU whose builder's libpython does not exist
here, with every other CPython installed on this machine, and with no usable Python at all.
"""

from __future__ import annotations

import functools
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestrator.supply.build import BUILTIN_FMUS

from helpers import TESTS

HERE = TESTS
STEPS, H = 200, 1e-3
BUILDER = f"{sys.version_info.major}.{sys.version_info.minor}"
# The environments a stranger's host may start with (None: this test process's, minus Python's).
ENVIRONMENTS = {"env -i": {}, "bare PATH": {"PATH": "/usr/bin:/bin"}, "inherited": None}


def _installed_pythons() -> dict[str, tuple[str, str]]:
    """Every shared CPython 3.9+ found beside this one (pyenv's versions folder) or in the
    system's library folders: "version at prefix" -> (version, prefix)."""
    found = {}
    near = Path(sys.base_prefix).parent
    for library in sorted(glob.glob(f"{near}/*/lib/libpython3.*.so.1.0")
                          + glob.glob("/usr/lib/*/libpython3.*.so.1.0")):
        match = re.search(r"libpython(3\.(\d+))\.so", library)
        if match and int(match[2]) >= 9:
            prefix = Path(library).parent.parent
            prefix = prefix.parent if prefix.name == "lib" else prefix  # /usr/lib/<arch>
            found[f"{match[1]} at {prefix}"] = (match[1], str(prefix))
    return found


INSTALLED_PYTHONS = _installed_pythons()


@functools.cache  # (each FMU is run by a C host in many tests)
def _description(path: Path):
    return read_model_description(str(path))


def _inputs(md) -> tuple[list[int], list[float]]:
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    return [v.valueReference for v in inputs], [0.3 + 0.1 * i for i in range(len(inputs))]


def _outputs(md) -> list[int]:
    return [v.valueReference for v in md.modelVariables if v.causality == "output"]


def _with_fmpy(path: Path, tmp: Path, in_vrs, in_values, out_vrs) -> list[float]:
    md = _description(path)
    unzipped = tmp / "fmpy"
    zipfile.ZipFile(path).extractall(unzipped)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmpy")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(STEPS):
        if in_vrs:
            fmu.setReal(in_vrs, in_values)
        fmu.doStep(k * H, H)
    values = fmu.getReal(out_vrs)
    fmu.terminate()
    fmu.freeInstance()
    return values


def _fmt(values) -> str:
    return ",".join(repr(float(v)) for v in values) or "-"


def run_c_host(c_host: Path, path: Path, where: Path, env: dict | None, *, log: bool = False,
               prefix: tuple[str, ...] = (), manifest_edit=None):
    """Run the C host on a fresh extraction of ``path`` (no __pycache__ from an earlier run)."""
    md = _description(path)
    zipfile.ZipFile(path).extractall(where)
    if manifest_edit:
        manifest = where / "resources" / "hapticfmu_runtime.txt"
        manifest.write_text(manifest_edit(manifest.read_text()))
    binary = where / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    in_vrs, in_values = _inputs(md)
    if env is None:
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("PYTHON", "HAPTICFMU_PYTHON", "LD_"))}
    args = [*prefix, str(c_host), str(binary), str(where), md.guid, str(STEPS), repr(H),
            _fmt(in_vrs), _fmt(in_values), _fmt(_outputs(md)), *(["log"] if log else [])]
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=1200)


@functools.cache  # once per FMU: the C host runs each in several environments
def _fmpy_outputs(path: Path) -> list[float]:
    """The outputs of ``path`` in fmpy (this process) after the C host's steps and inputs."""
    md = _description(path)
    in_vrs, in_values = _inputs(md)
    with tempfile.TemporaryDirectory(prefix="c-host-fmpy-") as tmp:
        return _with_fmpy(path, Path(tmp), in_vrs, in_values, _outputs(md))


def _matches_fmpy(proc, path: Path) -> None:
    assert proc.returncode == 0, proc.stderr  # and no abort at exit
    c_values = [float(line) for line in proc.stdout.split()]
    np.testing.assert_allclose(c_values, _fmpy_outputs(path), rtol=1e-12, atol=1e-12)


def _started(proc) -> str:
    """The version of the Python the runtime said it started (logging on)."""
    match = re.search(r"hapticfmu: started Python (3\.\d+)\.\S* from (\S+)", proc.stderr)
    assert match, proc.stderr
    return match[1]


# No FMU imports numpy at run time (plant6 runs its C kernel): a numpy-importing pythonfmu FMU
# makes a C host abort at exit (free(): corrupted unsorted chunks), so the exit status counts.
@pytest.mark.parametrize("environment", ENVIRONMENTS)
@pytest.mark.parametrize("key", sorted(BUILTIN_FMUS))
def test_fmu_runs_in_a_c_host_in_any_environment_and_matches_fmpy(fmus, c_host, key, tmp_path,
                                                                   environment):
    proc = run_c_host(c_host, fmus[key], tmp_path / "fresh", ENVIRONMENTS[environment])
    _matches_fmpy(proc, fmus[key])


@pytest.mark.parametrize("key", sorted(BUILTIN_FMUS))
def test_an_fmu_from_another_machine_finds_this_machines_python(fmus, c_host, key, tmp_path):
    """Its builder's libpython does not exist here: the same version by soname serves."""
    def elsewhere(text: str) -> str:
        return re.sub(r"^libpython .*$", "libpython /opt/builder/lib/libpython3.11.so.1.0",
                      text, flags=re.M)

    proc = run_c_host(c_host, fmus[key], tmp_path / "fresh", {}, log=True,
                      manifest_edit=elsewhere)
    _matches_fmpy(proc, fmus[key])
    assert _started(proc) == BUILDER


@pytest.mark.parametrize("python", sorted(INSTALLED_PYTHONS))
@pytest.mark.parametrize("key", ["wall", "dob6", "plant6"])
def test_every_installed_cpython_runs_the_fmus(fmus, c_host, key, python, tmp_path):
    """HAPTICFMU_PYTHON names a Python prefix: that Python, whatever version, runs the FMU."""
    version, prefix = INSTALLED_PYTHONS[python]
    proc = run_c_host(c_host, fmus[key], tmp_path / "fresh", {"HAPTICFMU_PYTHON": prefix},
                      log=True)
    _matches_fmpy(proc, fmus[key])
    assert _started(proc) == version


def test_the_override_may_name_the_library_itself(fmus, c_host, tmp_path):
    library = next(iter(glob.glob(f"{sys.base_prefix}/lib/libpython3.*.so.1.0")), None)
    if library is None:
        pytest.skip("no shared libpython beside this Python")
    proc = run_c_host(c_host, fmus["wall"], tmp_path / "fresh", {"HAPTICFMU_PYTHON": library},
                      log=True)
    _matches_fmpy(proc, fmus["wall"])
    assert library in proc.stderr


def test_python_is_isolated_from_the_environment_unless_asked(fmus, c_host, tmp_path):
    """PYTHONPATH with a module that shadows the standard library's json, and a PYTHONHOME that
    does not exist: ignored, unless HAPTICFMU_PYTHON_USE_ENVIRONMENT=1 lets them in."""
    shadow = tmp_path / "shadow"
    shadow.mkdir()
    (shadow / "json.py").write_text("raise ImportError('the environment\\'s json')\n")
    env = {"PYTHONPATH": str(shadow), "PATH": "/usr/bin:/bin"}
    isolated = run_c_host(c_host, fmus["wall"], tmp_path / "a", env)
    _matches_fmpy(isolated, fmus["wall"])
    let_in = run_c_host(c_host, fmus["wall"], tmp_path / "b",
                        {**env, "HAPTICFMU_PYTHON_USE_ENVIRONMENT": "1"})
    assert let_in.returncode == 4 and "the environment's json" in let_in.stderr
    home = run_c_host(c_host, fmus["wall"], tmp_path / "c", {"PYTHONHOME": "/nonexistent"})
    _matches_fmpy(home, fmus["wall"])


def test_an_override_that_is_not_a_python_is_reported(fmus, c_host, tmp_path):
    proc = run_c_host(c_host, fmus["wall"], tmp_path / "fresh",
                      {"HAPTICFMU_PYTHON": "/nonexistent/python"})
    assert proc.returncode == 4  # fmi2Instantiate returned NULL
    assert ("hapticfmu: no usable Python found; tried: HAPTICFMU_PYTHON=/nonexistent/python; "
            "/nonexistent/python: no such file. Set HAPTICFMU_PYTHON") in proc.stderr


def _loader_libpythons() -> list[str]:
    out = subprocess.run(["/sbin/ldconfig", "-p"], capture_output=True, text=True).stdout
    return sorted({line.split(" => ")[1].strip() for line in out.splitlines()
                   if "libpython3." in line and " => " in line})


def test_with_no_usable_python_the_log_names_every_candidate(fmus, c_host, tmp_path):
    """Every libpython the dynamic loader knows is hidden (a private mount namespace) and the
    builder's library does not exist: instantiate returns NULL and says what it tried."""
    if shutil.which("unshare") is None:
        pytest.skip("unshare is needed to hide this machine's libpython")
    empty = tmp_path / "empty.so"
    empty.write_bytes(b"")
    hide = " && ".join(f"mount --bind {empty} {lib}" for lib in _loader_libpythons()) or "true"
    probe = subprocess.run(["unshare", "-m", "sh", "-c", f"{hide} && true"],
                           capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a mount namespace here: {probe.stderr.decode()[:200]}")

    def nowhere(text: str) -> str:
        return re.sub(r"^libpython .*$", "libpython /opt/builder/lib/libpython3.11.so.1.0",
                      text, flags=re.M)

    script = f'{hide} && exec "$@"'
    proc = run_c_host(c_host, fmus["wall"], tmp_path / "fresh", {},
                      prefix=("unshare", "-m", "sh", "-c", script, "sh"), manifest_edit=nowhere)
    assert proc.returncode == 4, proc.stderr
    said = proc.stderr
    assert "hapticfmu: no usable Python found; tried: " in said
    assert "/opt/builder/lib/libpython3.11.so.1.0: no such file" in said
    assert f"libpython{BUILDER}.so.1.0" in said and "libpython3.9.so.1.0" in said
    assert "Set HAPTICFMU_PYTHON to a libpython3.X.so or a Python prefix" in said
    assert len(said.strip().splitlines()) == 2  # the log line, then the host's own


@pytest.mark.parametrize("missing, said", [
    ("resources/hapticfmu_runtime.txt", "hapticfmu: cannot read {path}"),
    ("resources/hapticfmu_loader.py", "No such file or directory: '{path}'"),
    ("resources/slavemodule.txt", "{path}: missing from the FMU's resources"),
    ("resources/hapticfmu_slave.py", "{path}: missing from the FMU's resources"),
])
def test_a_broken_fmu_is_reported_by_what_it_lacks(fmus, c_host, tmp_path, missing, said):
    path = fmus["wall"]
    md = _description(path)
    zipfile.ZipFile(path).extractall(tmp_path)
    (tmp_path / missing).unlink()
    binary = tmp_path / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    proc = subprocess.run([str(c_host), str(binary), str(tmp_path), md.guid, "1", "0.001", "-",
                           "-", "-"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 4  # fmi2Instantiate returned NULL
    assert said.format(path=tmp_path / missing) in proc.stderr


def _extract(path: Path, where: Path) -> list[str]:
    """(binary, folder, GUID) of a fresh extraction, as the threads host takes them."""
    md = _description(path)
    zipfile.ZipFile(path).extractall(where)
    return [str(where / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"),
            str(where), md.guid]


def test_threads_that_instantiate_at_once_all_get_their_instance(fmus, threads_host, tmp_path):
    """Four threads of a host that is not Python instantiate at the same moment: one FMU, two
    extractions of it, and another FMU; Python is started once, every instance works."""
    args = [*_extract(fmus["wall"], tmp_path / "a"), *_extract(fmus["wall"], tmp_path / "b"),
            *_extract(fmus["plant6"], tmp_path / "c")]
    for run in range(3):
        proc = subprocess.run([str(threads_host), "4", "200", *args], capture_output=True,
                              text=True, env={}, timeout=1200)
        assert proc.returncode == 0, (run, proc.stdout, proc.stderr)
        assert proc.stdout.count(": ok ") == 5


def test_threads_save_and_restore_their_states_at_once(fmus, threads_host, tmp_path):
    """FMU state from four threads of a host that is not Python: each call takes the GIL."""
    args = [*_extract(fmus["dob"], tmp_path / "a"), *_extract(fmus["plant6"], tmp_path / "b")]
    proc = subprocess.run([str(threads_host), "4", "200", *args], capture_output=True,
                          text=True, env={"HOST_STATE": "1"}, timeout=120)
    assert proc.returncode == 0, (proc.stdout, proc.stderr)
    assert proc.stdout.count(": ok ") == 5


@pytest.mark.parametrize("key", ["dob", "zoh6", "plant6"])
def test_a_c_host_restores_a_serialized_state_and_repeats_to_the_bit(fmus, c_host, key,
                                                                     tmp_path):
    proc = run_c_host(c_host, fmus[key], tmp_path / "fresh", {"C_HOST_STATE": "1"})
    _matches_fmpy(proc, fmus[key])
    assert re.search(r"state: \d+ bytes, repeated", proc.stderr), proc.stderr


def test_the_binary_exports_only_the_fmi_functions(fmus, tmp_path):
    binary = _extract(fmus["wall"], tmp_path)[0]
    out = subprocess.run(["nm", "-D", "--defined-only", binary], capture_output=True,
                         text=True, check=True).stdout
    exported = {line.split()[-1] for line in out.splitlines() if line.split()[1] in "TDBR"}
    assert exported and all(name.startswith("fmi2") for name in exported), exported


def test_an_fmu_under_a_path_that_is_not_ascii(fmus, c_host, tmp_path):
    """A C host never set its locale: Python still reads the FMU's UTF-8 path (UTF-8 mode)."""
    proc = run_c_host(c_host, fmus["plant6"], tmp_path / "ünï cøde" / "fmu", {})
    _matches_fmpy(proc, fmus["plant6"])
