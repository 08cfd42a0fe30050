"""The FMUs for real on an older userland: tools/old_linux.py in a Debian 11 root (glibc 2.31,
Python 3.9.2, fmpy from the package registry), in FMI 2.0 and 3.0. Opt-in
(HAPTICFMU_OLD_LINUX=1; as root): the first run makes the root with debootstrap (about a
minute here), later runs reuse it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.supply.build import cache_dir

from helpers import ROOT

TOOL = ROOT / "tools" / "old_linux.py"
# Resolved at import, before the session's private FMU cache is set: the root outlives it.
DEBIAN_ROOT = Path(os.environ.get("HAPTICFMU_OLD_LINUX_ROOT") or cache_dir() / "old-linux"
                   / "debian-11")


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("HAPTICFMU_OLD_LINUX") != "1",
                    reason="opt-in: set HAPTICFMU_OLD_LINUX=1 (as root; takes minutes)")
@pytest.mark.skipif(not sys.platform.startswith("linux") or os.geteuid() != 0,
                    reason="needs root on Linux (debootstrap, chroot)")
def test_every_fmu_loads_on_debian_11_and_ends_where_it_ends_here(fmus):
    proc = subprocess.run([sys.executable, str(TOOL), "--root", str(DEBIAN_ROOT)],
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Debian 11   : Python 3.9" in proc.stdout and "glibc 2.31" in proc.stdout
    table = [line for line in proc.stdout.splitlines() if line.startswith(("fmi2/", "fmi3/"))]
    assert len(table) == 34 and all(line.endswith("  ok") for line in table)  # 17 each
    assert "34 of 34 FMUs load on Debian 11" in proc.stdout
