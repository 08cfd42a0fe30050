"""Every binary we build needs at most glibc 2.17 (manylinux2014's baseline).

A static check: it reads the symbol versions each built library asks of glibc, with binutils'
``objdump -T`` and ``readelf -d`` (readers independent of the build's own check,
orchestrator.supply.glibc), and loads nothing on an older glibc. tools/old_linux.py runs the FMUs
for real on a Debian 11 root (glibc 2.31): tests/integration/test_old_linux.py, opt-in.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import types
import zipfile
from pathlib import Path

import pytest

from orchestrator.core import stepper
from orchestrator.supply import build

BASELINE = (2, 17)
pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux") or shutil.which("objdump") is None
    or shutil.which("readelf") is None, reason="needs Linux and binutils (objdump, readelf)")


def glibc_needs(binary: Path) -> dict[str, str]:
    """Undefined dynamic symbol -> the GLIBC_x.y version it is bound to (objdump -T)."""
    table = subprocess.run(["objdump", "-T", str(binary)], capture_output=True, text=True,
                           check=True).stdout
    needs = {}
    for line in table.splitlines():
        found = re.search(r"\*UND\*\s+\S+\s+\(?(GLIBC_[0-9.]+)\)?\s+(\S+)$", line)
        if found:
            needs[found.group(2)] = found.group(1)
    return needs


def above_baseline(binary: Path) -> list[str]:
    return sorted(f"{name}@{version}" for name, version in glibc_needs(binary).items()
                  if tuple(map(int, version.removeprefix("GLIBC_").split("."))) > BASELINE)


def dependencies(binary: Path) -> list[str]:
    dynamic = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True,
                             check=True).stdout
    return re.findall(r"\(NEEDED\)\s+Shared library: \[(.+)\]", dynamic)


@pytest.fixture(scope="module")
def built_binaries(fmus, fmus3, tmp_path_factory) -> dict[str, Path]:
    """'<FMU file>:<member>' -> the extracted .so, for every .so inside every built FMU (FMI 2
    and FMI 3: the twins share the kernel), and the stepper."""
    where = tmp_path_factory.mktemp("binaries")
    found = {}
    for path in [*fmus.values(), *fmus3.values()]:
        found.update(extracted_binaries(path, where / path.parent.name))
    lib = stepper.library()
    if lib is not None:
        found["the stepper"] = Path(lib._name)
    return found


def test_every_built_binary_needs_at_most_glibc_2_17(built_binaries):
    names = set(built_binaries)
    # the runtime of all seventeen FMUs in both versions, the 6-DOF plant's kernel and the
    # stepper: none missed
    assert sum(n.endswith(".so") and ":binaries/linux64/" in n for n in names) == 17
    assert sum(n.endswith(".so") and ":binaries/x86_64-linux/" in n for n in names) == 17
    assert "HapticPlant6.fmu:resources/hapticfmu/models/_plant6_kernel.so" in names
    assert "the stepper" in names
    too_new = {name: above_baseline(path) for name, path in built_binaries.items()}
    assert {name: symbols for name, symbols in too_new.items() if symbols} == {}
    assert all(glibc_needs(path) for path in built_binaries.values())  # the reader reads


def test_dlopen_bound_to_its_old_version_comes_with_libdl(built_binaries):
    # glibc < 2.34 has dlopen in libdl.so.2 only: a runtime that needs it must name that
    for platform in ("linux64", "x86_64-linux"):  # FMI 2, FMI 3
        runtime = built_binaries[f"HapticWall.fmu:binaries/{platform}/HapticWall.so"]
        assert glibc_needs(runtime)["dlopen"] == "GLIBC_2.2.5"
        assert {"libdl.so.2", "libpthread.so.0"} <= set(dependencies(runtime))


def extracted_binaries(fmu: Path, where: Path) -> dict[str, Path]:
    found = {}
    with zipfile.ZipFile(fmu) as archive:
        for member in archive.namelist():
            if member.endswith(".so"):
                out = where / fmu.stem / member
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_bytes(archive.read(member))
                found[f"{fmu.name}:{member}"] = out
    return found


@pytest.mark.slow
@pytest.mark.parametrize("compiler", ["gcc", "clang"])
def test_the_baseline_holds_with_each_compiler(compiler, tmp_path, monkeypatch):
    """The build's `cc` is gcc, then clang: the plant6 FMU (runtime and kernel) and the
    stepper they build."""
    found = shutil.which(compiler)
    if found is None:
        pytest.skip(f"{compiler} is not installed")
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "cc").symlink_to(found)
    monkeypatch.setenv("PATH", f"{tmp_path / 'bin'}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("HAPTICFMU_CACHE", str(tmp_path / "cache"))
    binaries = extracted_binaries(build.ensure_fmu("plant6", tmp_path / "cache"), tmp_path)
    assert len(binaries) == 2  # the runtime and the kernel
    lib = stepper.library.__wrapped__()  # compiled afresh into this cache
    assert lib is not None and Path(lib._name).is_relative_to(tmp_path)
    binaries["the stepper"] = Path(lib._name)
    assert {name: above_baseline(path) for name, path in binaries.items()
            if above_baseline(path)} == {}
    runtime = binaries["HapticPlant6.fmu:binaries/linux64/HapticPlant6.so"]
    assert glibc_needs(runtime)["dlsym"] == "GLIBC_2.2.5"


def test_the_build_warns_of_a_symbol_above_the_baseline(tmp_path, capsys):
    """A source that calls stat(), which has no version before 2.33, is named with its
    symbol and the glibc it needs; the binary is still built."""
    probe = tmp_path / "stat_probe.c"
    probe.write_text('#include <sys/stat.h>\n'
                     'int probe(const char *p) { struct stat s; return stat(p, &s); }\n')
    out = build.compile_kernel(types.SimpleNamespace(SOURCE=probe), tmp_path / "probe.so")
    assert out is not None
    if "stat" not in glibc_needs(out) or glibc_needs(out)["stat"] != "GLIBC_2.33":
        pytest.skip("this glibc binds stat() to __xstat (older than 2.33): nothing to warn of")
    warning = capsys.readouterr().err
    assert "stat_probe.c needs stat@GLIBC_2.33" in warning
    assert "glibc 2.33 or newer" in warning and len(warning.strip().splitlines()) == 1
