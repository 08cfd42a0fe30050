"""An independent engine, libcosim, runs our exported SSP to the values of our Jacobi master."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator import prepare, simulate

pytest.importorskip("libcosimpy")
RUNNER = Path(__file__).parent / "interop" / "run_libcosim.py"


@pytest.mark.parametrize("scenario", ["paper-proposed", "paper6-proposed"])
def test_libcosim_ends_where_our_jacobi_master_does(run_cli, tmp_path, scenario):
    ssp = tmp_path / "system.ssp"
    assert run_cli("export-ssp", scenario, "-o", str(ssp)).returncode == 0
    # Its own process: libcosim runs the FMUs on worker threads and logs to stdout.
    proc = subprocess.run([sys.executable, str(RUNNER), str(ssp), "0.5"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    theirs = json.loads(line.removeprefix("RESULT "))
    ours = simulate(prepare(scenario, stop_time=0.5, master="jacobi"), []).final
    assert set(theirs) == set(ours)
    assert abs(ours["plant.x"] if "plant.x" in ours else ours["plant.x_x"]) > 1e-3  # it moved
    for name, value in ours.items():
        assert theirs[name] == pytest.approx(value, rel=1e-9, abs=1e-9), name
