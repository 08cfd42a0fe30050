"""What keeps `hapticfmu run`'s start-up short (benchmarks/startup.py times it): the run path
imports none of the analysis stack, and what one process learnt about an FMU, later ones
reuse. Not timed: each test checks what was imported or parsed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

import pytest
from fmpy import read_model_description

from orchestrator.supply import description_cache

# Modules a run of cached FMUs has no use for; lxml and pythonfmu read and build FMUs,
# elftools checks what they were built into (orchestrator.supply.glibc).
UNUSED_BY_RUN = ("scipy", "control", "matplotlib", "pandas", "dask", "lxml", "pythonfmu",
                 "mcap", "foxglove", "rich.table", "hapticfmu.analysis", "orchestrator.studies",
                 "elftools")

PROBE = """
import json, sys
import orchestrator.cli
code = sys.modules["orchestrator.cli.app"].run_command(sys.argv[1:])
print(json.dumps([code, sorted(sys.modules)]))
"""


def _imported_by(*args: str) -> tuple[int, set[str]]:
    proc = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True,
                          env=os.environ.copy(), timeout=120, check=True)
    code, modules = json.loads(proc.stdout.splitlines()[-1])
    return code, set(modules)


@pytest.mark.slow
def test_run_imports_no_analysis_stack(fmus, tmp_path):
    args = ("run", "paper-proposed", "--stop-time", "0.01", "-o", str(tmp_path / "r.mcap"))
    code, modules = _imported_by(*args)
    if "lxml" in modules:  # it parsed the descriptions (a cold cache): once more, kept ones
        assert code == 0
        code, modules = _imported_by(*args)
    assert code == 0
    unused = {m for m in modules for name in UNUSED_BY_RUN
              if m == name or m.startswith(name + ".")}
    assert not unused
    # each FMU's models are its own (hapticfmu_loader.py); the host imports none of them
    assert "hapticfmu.models.plant" not in modules and "orchestrator" in modules


def _cached_copy(fmus, tmp_path, monkeypatch):
    """A copy of the wall FMU where a private FMU cache keeps its built FMUs."""
    monkeypatch.setenv("HAPTICFMU_CACHE", str(tmp_path / "cache"))
    fmu = tmp_path / "cache" / "fmus" / "wall-0" / "HapticWall.fmu"
    fmu.parent.mkdir(parents=True)
    fmu.write_bytes(fmus["wall"].read_bytes())
    return fmu


def test_a_description_is_parsed_once_per_file_version(fmus, tmp_path, monkeypatch):
    fmu = _cached_copy(fmus, tmp_path, monkeypatch)
    parsed = []

    def parse():
        parsed.append(1)
        return read_model_description(str(fmu))

    first = description_cache.description(fmu, parse)
    again = description_cache.description(fmu, parse)
    assert len(parsed) == 1 and again.guid == first.guid
    assert [v.name for v in again.modelVariables] == [v.name for v in first.modelVariables]
    st = fmu.stat()
    with zipfile.ZipFile(fmus["wall"]) as src, zipfile.ZipFile(fmu, "w") as dst:
        for item in src.infolist():  # rewritten in place, its mtime put back: a new version
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'modelName="', b'modelName="X', 1)
            dst.writestr(item, data)
    os.utime(fmu, ns=(st.st_atime_ns, st.st_mtime_ns))
    changed = description_cache.description(fmu, parse)
    assert len(parsed) == 2 and changed.modelName.startswith("X")


def test_a_damaged_kept_description_is_parsed_again(fmus, tmp_path, monkeypatch):
    fmu = _cached_copy(fmus, tmp_path, monkeypatch)
    description_cache.description(fmu, lambda: read_model_description(str(fmu)))
    description_cache.entry(fmu).write_bytes(b"not a pickle")
    md = description_cache.description(fmu, lambda: read_model_description(str(fmu)))
    assert md.coSimulation.modelIdentifier == "HapticWall"


def test_an_fmu_outside_the_cache_is_parsed_in_every_process(fmus, tmp_path):
    fmu = tmp_path / "wall.fmu"
    fmu.write_bytes(fmus["wall"].read_bytes())
    parsed = []
    for _ in range(2):
        description_cache.description(fmu, lambda: parsed.append(1) or read_model_description(
            str(fmu)))
    assert len(parsed) == 2 and not description_cache.entry(fmu).exists()
