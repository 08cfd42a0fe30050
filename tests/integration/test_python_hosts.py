"""Our FMUs in a stranger's Python process: fmpy and nothing of ours installed.

Each FMU must run the code it ships, whatever else the process has loaded: the other FMUs (in
any order, their extraction folders deleted in between, several alive at once), another build
of the same FMU from another version, or a ``hapticfmu`` of another version that the host
itself imports. Every result is compared bit for bit with the same FMU run alone in a fresh
process.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ROOT, TESTS

# Every test here runs FMUs in other processes: a fresh venv holding fmpy, hosts, builds.
# One pytest-xdist worker takes them all: split, each worker built the venv and the sixteen
# references again (~3 min of a loaded worker).
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("python_hosts")]

HERE = TESTS
HOST = HERE / "interop" / "fmpy_host.py"


@pytest.fixture(scope="session")
def fmpy_only(tmp_path_factory) -> Path:
    """The interpreter of a fresh virtual environment that sees fmpy and what it needs only:
    the files of the distributions installed here linked into it (installing the same fmpy
    with pip took ~15 s of CPU, most of it unpacking numpy, lxml and cmake again)."""
    venv = tmp_path_factory.mktemp("fmpy-only") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   capture_output=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig."
                                "get_path('purelib'))"], capture_output=True, text=True,
                               check=True).stdout.strip())
    for top in _installed_files("fmpy"):
        (site / top.name).symlink_to(top, target_is_directory=top.is_dir())
    for module in ("fmpy", "numpy", "lxml"):  # there, from the links
        probe = subprocess.run([str(python), "-c", f"import {module}; print({module}.__file__)"],
                               capture_output=True, text=True, env=_without_python_variables())
        assert probe.stdout.startswith(str(site)), probe.stderr
    for module in ("hapticfmu", "orchestrator", "pythonfmu"):  # nothing of ours in it
        probe = subprocess.run([str(python), "-c", f"import {module}"], capture_output=True,
                               env=_without_python_variables())
        assert probe.returncode != 0, module
    return python


def _installed_files(name: str) -> set[Path]:
    """The top-level files and folders that distribution ``name`` and everything it requires
    (extras aside) installed into site-packages."""
    from importlib import metadata

    from packaging.requirements import Requirement  # (pytest's own dependency)

    found: set[Path] = set()
    seen: set[str] = set()
    wanted = [name]
    while wanted:
        dist = metadata.distribution(wanted.pop())
        if dist.metadata["Name"].lower() in seen:
            continue
        seen.add(dist.metadata["Name"].lower())
        for requirement in map(Requirement, dist.requires or []):
            if requirement.marker is None or requirement.marker.evaluate({"extra": ""}):
                wanted.append(requirement.name)
        for file in dist.files or []:  # (scripts and data outside site-packages left out)
            if file.parts[0] not in ("..", "__pycache__"):
                found.add(Path(dist.locate_file(file.parts[0])))
    return found


@pytest.fixture(scope="session")
def stranger_fmus(fmus, tmp_path_factory) -> dict[str, str]:
    """Every built-in FMU copied out of the build cache, as a user would receive them."""
    out = tmp_path_factory.mktemp("received")
    return {key: str(shutil.copy2(path, out / path.name)) for key, path in fmus.items()}


@pytest.fixture(scope="session")
def other_version(tmp_path_factory) -> Path:
    """A copy of the sources as another release of hapticfmu: version 0.0.9, whose plant's
    default mass is 1.0 kg instead of 0.6576 (so its results differ)."""
    root = tmp_path_factory.mktemp("other-version")
    shutil.copytree(ROOT / "src", root / "src", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "fmus", root / "fmus", ignore=shutil.ignore_patterns("__pycache__"))
    init = root / "src" / "hapticfmu" / "__init__.py"
    init.write_text(init.read_text().replace('__version__ = "0.1.0"', '__version__ = "0.0.9"'))
    plant = root / "src" / "hapticfmu" / "models" / "plant.py"
    text = plant.read_text()
    assert "param(0.6576, " in text
    plant.write_text(text.replace("param(0.6576, ", "param(1.0, ", 1))
    return root


@pytest.fixture(scope="session")
def other_version_plant(other_version, tmp_path_factory) -> str:
    """HapticPlant.fmu built from the other version's sources, by its own build code."""
    cache = tmp_path_factory.mktemp("other-version-cache")
    env = {**os.environ, "PYTHONPATH": str(other_version / "src"), "HAPTICFMU_CACHE": str(cache)}
    proc = subprocess.run([sys.executable, "-c", "from orchestrator.supply.build import "
                           "ensure_fmu; print(ensure_fmu('plant'))"], capture_output=True,
                          text=True, env=env, timeout=300, check=True)
    built = Path(proc.stdout.strip())
    assert str(built).startswith(str(cache))
    return str(shutil.copy2(built, tmp_path_factory.mktemp("other-plant") / built.name))


def _without_python_variables() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}


def run_host(python: Path, plan: dict, tmp_path: Path, pythonpath: Path | None = None) -> dict:
    plan_file = tmp_path / f"plan-{len(list(tmp_path.iterdir()))}.json"
    plan_file.write_text(json.dumps(plan))
    env = _without_python_variables()
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    proc = subprocess.run([str(python), str(HOST), str(plan_file)], capture_output=True,
                          text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.splitlines()[-1])


def alone(python, fmus, mode, tmp_path) -> dict[str, str]:
    """Each FMU run alone, each in a fresh process (forked by the host before it loads any
    FMU): name -> SHA-256 of its result."""
    results = run_host(python, {"fmus": fmus, "mode": mode, "runs": sorted(fmus),
                                "fresh": True}, tmp_path)["results"]
    assert [r["name"] for r in results] == sorted(fmus)
    return {r["name"]: r["sha256"] for r in results}


def every_ordered_pair(names: list[str]) -> list[str]:
    """A sequence in which every FMU follows every other exactly once (an Eulerian circuit of
    the complete directed graph, Hierholzer's algorithm)."""
    successors = {a: [b for b in reversed(names) if b != a] for a in names}
    stack, circuit = [names[0]], []
    while stack:
        if successors[stack[-1]]:
            stack.append(successors[stack[-1]].pop())
        else:
            circuit.append(stack.pop())
    return circuit[::-1]


@pytest.fixture(scope="module")
def simulated_alone(fmpy_only, stranger_fmus, tmp_path_factory) -> dict[str, str]:
    """Each FMU simulated alone (``simulate_fmu``), each in a fresh process, once a session."""
    return alone(fmpy_only, stranger_fmus, "simulate_fmu", tmp_path_factory.mktemp("alone"))


def test_the_pair_sequence_has_every_ordered_pair_once():
    names = [f"n{i}" for i in range(15)]
    sequence = every_ordered_pair(names)
    pairs = list(zip(sequence, sequence[1:]))
    assert len(pairs) == 15 * 14 == len(set(pairs))
    assert all(a != b for a, b in pairs)


def test_every_fmu_after_every_other_in_one_python_process(fmpy_only, stranger_fmus,
                                                           simulated_alone, tmp_path):
    reference = simulated_alone
    assert len(set(reference.values())) == len(stranger_fmus)
    sequence = every_ordered_pair(sorted(stranger_fmus))
    first_loads = list(dict.fromkeys(sequence))
    # every ordered pair once in one process; in another the FMUs first loaded in the reverse
    # order (the reversed circuit repeated every pair: 240 more runs for that order alone)
    for runs in (sequence, first_loads[::-1]):
        results = run_host(fmpy_only, {"fmus": stranger_fmus, "mode": "simulate_fmu",
                                       "runs": runs}, tmp_path)["results"]
        assert [r["name"] for r in results] == runs
        for r in results:
            assert r["sha256"] == reference[r["name"]], r["name"]


def test_all_alive_at_once_with_their_folders_deleted(fmpy_only, stranger_fmus,
                                                                tmp_path):
    reference = alone(fmpy_only, stranger_fmus, "alive", tmp_path)
    runs = [*sorted(stranger_fmus), "plant6", "wall"]  # two instances of two of them
    results = run_host(fmpy_only, {"fmus": stranger_fmus, "mode": "alive", "runs": runs},
                       tmp_path)["results"]
    for r in results:
        assert r["sha256"] == reference[r["name"]], r["name"]


def test_a_host_with_another_hapticfmu_imported(fmpy_only, stranger_fmus, other_version,
                                                simulated_alone, tmp_path):
    """The host imports its own hapticfmu (another version) and has modules named like the
    FMUs' own top-level modules on its path, which fail if anything imports them."""
    path = tmp_path / "host-path"
    shutil.copytree(other_version / "src" / "hapticfmu", path / "hapticfmu")
    for name in ("pythonfmu/__init__", "hapticfmu_slave", "hapticfmu_plant", "hapticfmu_wall"):
        (path / f"{name}.py").parent.mkdir(parents=True, exist_ok=True)
        (path / f"{name}.py").write_text(f"raise ImportError('the host\\'s own {name}')\n")
    reference = simulated_alone
    runs = ["plant", "plant6", "wall", "dob", "plant"]
    out = run_host(fmpy_only, {"fmus": stranger_fmus, "mode": "simulate_fmu", "runs": runs,
                               "import": ["hapticfmu", "hapticfmu.models"]}, tmp_path, path)
    assert out["imported"]["hapticfmu"] == str(path / "hapticfmu" / "__init__.py")
    for r in out["results"]:
        assert r["sha256"] == reference[r["name"]], r["name"]


def test_two_builds_of_one_fmu_from_two_versions(fmpy_only, stranger_fmus, other_version_plant,
                                                 tmp_path):
    fmus = {"plant": stranger_fmus["plant"], "plant-0.0.9": other_version_plant}
    reference = alone(fmpy_only, fmus, "simulate_fmu", tmp_path)
    assert reference["plant"] != reference["plant-0.0.9"]  # m = 0.6576 kg against 1.0 kg
    runs = ["plant", "plant-0.0.9", "plant", "plant-0.0.9"]
    for mode in ("simulate_fmu", "alive"):
        expected = reference if mode == "simulate_fmu" else alone(fmpy_only, fmus, mode,
                                                                  tmp_path)
        results = run_host(fmpy_only, {"fmus": fmus, "mode": mode, "runs": runs},
                           tmp_path)["results"]
        for r in results:
            assert r["sha256"] == expected[r["name"]], (mode, r["name"])
