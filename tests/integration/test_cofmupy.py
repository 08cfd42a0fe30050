"""CoFmuPy (pip cofmupy) runs paper-proposed with our FMUs, in its Jacobi mode and its
iterative Jacobi mode, which needs FMU state.

CoFmuPy pins old fmpy and networkx and imports confluent_kafka and plotly at start
(docs: PITFALLS), so it gets a venv of its own, installed from the registry with --no-deps
plus what it imports; without a registry the test is skipped. Its plain Jacobi equals our
Jacobi master to the bit (its row k is the end of its step k: our point k + 1). Its iterative
Jacobi is another algorithm: every step it restores each FMU of the loop and steps it again
with the inputs the last iteration produced, until they change by less than 1e-3 (at most
10 times), so the forces held over a step come from positions at its end. It stays within
a small distance of our Gauss-Seidel run, which a restore that left any memory behind (an
FMU stepped several times a step) would not.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator import prepare, simulate
from orchestrator.core.master import ArrayRecorder

from helpers import INTEROP

# What CoFmuPy 1.0.0 imports, at the versions it pins where it pins them.
NEEDS = ["fmpy==0.3.20", "networkx==3.2.1", "numpy", "pandas", "plotly", "confluent-kafka",
         "dotmap", "matplotlib", "scipy"]
STOP, STEP = 1.0, 1e-3

# Opt-in, as test_old_linux: a venv of ten packages from the registry each session (pandas,
# plotly, confluent-kafka, an old fmpy) and a minute of runs, for a foreign tool's check that a
# change of ours rarely touches; .ci/run runs it.
pytestmark = [pytest.mark.slow, pytest.mark.skipif(
    os.environ.get("HAPTICFMU_COFMUPY") != "1",
    reason="opt-in: set HAPTICFMU_COFMUPY=1 (installs CoFmuPy into a venv; needs the registry)")]


@pytest.fixture(scope="module")
def cofmupy(tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("cofmupy") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True)
    python = venv / "bin" / "python"
    for args in (["--no-deps", "cofmupy==1.0.0"], NEEDS):
        proc = subprocess.run([str(python), "-m", "pip", "install", "-q", *args],
                              capture_output=True, text=True, timeout=1200)
        if proc.returncode != 0:
            pytest.skip(f"cofmupy cannot be installed here: {proc.stderr.strip()[-300:]}")
    return python


def _cofmupy(python: Path, ssp: Path, *mode: str) -> dict:
    proc = subprocess.run([str(python), str(INTEROP / "run_cofmupy.py"), str(ssp), repr(STOP),
                           repr(STEP), *mode], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line.removeprefix("RESULT "))


def _ours(master: str) -> dict[str, np.ndarray]:
    rec = ArrayRecorder()
    simulate(prepare("paper-proposed", stop_time=STOP, master=master), [rec])
    return rec.arrays()


def test_cofmupy_runs_our_fmus_in_its_iterative_jacobi(cofmupy, run_cli, tmp_path):
    ssp = tmp_path / "paper-proposed.ssp"
    assert run_cli("export-ssp", "paper-proposed", "-o", str(ssp)).returncode == 0
    plain, iterative = _cofmupy(cofmupy, ssp), _cofmupy(cofmupy, ssp, "iterative")
    jacobi, gauss_seidel = _ours("jacobi"), _ours("gauss-seidel")
    steps = round(STOP / STEP)
    assert len(plain["time"]) == len(iterative["time"]) == steps
    assert plain["restores"] == 0 and iterative["restores"] > 5 * steps  # five FMUs in the loop
    for key, ours in jacobi.items():
        assert np.array_equal(plain[key], ours[1:steps + 1]), key  # relabelled, to the bit
    x = np.array(iterative["plant.x"])
    assert np.abs(x - gauss_seidel["plant.x"][1:steps + 1]).max() < 2e-4  # peak x ~ 13 mm
    assert np.abs(x - jacobi["plant.x"][1:steps + 1]).max() > 1e-5  # another algorithm
    assert abs(iterative["wall.F"][-1] - gauss_seidel["wall.F"][-1]) < 0.05  # -> -2 N
