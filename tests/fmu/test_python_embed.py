"""The runtime's use of the CPython API (fmus/runtime/python_embed.c), checked against CPython.

PyConfig's layout changes with each minor version and the runtime includes no Python header:
its table of field offsets is compared with every installed version's own header. And the
functions it binds are public API, each of them used.
"""

from __future__ import annotations

import glob
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ROOT

RUNTIME = ROOT / "fmus" / "runtime"
EMBED = (RUNTIME / "python_embed.c").read_text()


def _headers() -> dict[int, Path]:
    """Minor version -> include directory of every CPython 3.9-3.13 found beside this one."""
    found = {}
    near = Path(sys.base_prefix).parent
    for header in sorted(glob.glob(f"{near}/*/include/python3.*/Python.h")
                         + glob.glob("/usr/include/python3.*/Python.h")):
        minor = int(re.search(r"python3\.(\d+)", header)[1])
        if 9 <= minor <= 13:
            found.setdefault(minor, Path(header).parent)
    return found


PROBE = r"""
#include <Python.h>
#include <stddef.h>
#include <stdio.h>
int main(void) {
    printf("%zu %zu %zu %zu\n", offsetof(PyConfig, home), offsetof(PyConfig, program_name),
           offsetof(PyConfig, install_signal_handlers), sizeof(PyConfig));
    return 0;
}
"""


def _table() -> dict[int, tuple[int, int]]:
    rows = re.findall(r"\{(\d+), (\d+)\}, /\* 3\.(\d+) \*/", EMBED)
    return {int(minor): (int(home), int(program)) for home, program, minor in rows}


def test_the_table_covers_every_version_before_pep_741():
    assert sorted(_table()) == [9, 10, 11, 12, 13]


@pytest.mark.parametrize("minor", sorted(_headers()))
def test_pyconfig_offsets_match_the_header_of_that_version(minor, tmp_path):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed")
    include = _headers()[minor]
    source = tmp_path / "probe.c"
    source.write_text(PROBE)
    subprocess.run(["gcc", "-I", str(include), "-o", str(tmp_path / "probe"), str(source)],
                   check=True, capture_output=True)
    home, program, signals, size = map(int, subprocess.run(
        [str(tmp_path / "probe")], capture_output=True, text=True, check=True).stdout.split())
    assert (home, program) == _table()[minor]
    assert signals == int(re.search(r"#define PYCONFIG_INSTALL_SIGNAL_HANDLERS (\d+)", EMBED)[1])
    assert size <= int(re.search(r"#define PYCONFIG_SIZE (\d+)", EMBED)[1])


def test_the_api_the_runtime_binds_is_public_and_used():
    bound = re.findall(r'BIND\((\w+), "(\w+)"\)', EMBED)
    assert len(bound) > 20
    runtime = (RUNTIME / "hapticfmu_runtime.c").read_text()
    for field, symbol in bound:
        assert not symbol.startswith("_"), symbol  # CPython's private names stay out
        assert f"py.{field}(" in runtime + EMBED, f"{symbol} is bound but never called"
    looked_up = re.findall(r'dlsym\([^,]+, "(\w+)"\)', EMBED + runtime)
    assert all(not name.startswith("_") for name in looked_up), looked_up
