"""Shared fixtures: the FMUs are built once per test run, into a private cache."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory) -> Path:
    """A build cache private to this test run, shared by in-process and CLI tests."""
    cache = Path(os.environ.get("HAPTICFMU_TEST_CACHE") or tmp_path_factory.mktemp("fmu-cache"))
    os.environ["HAPTICFMU_CACHE"] = str(cache)
    return cache


@pytest.fixture(scope="session")
def fmus(fmu_cache) -> dict[str, Path]:
    from orchestrator.build import build_all

    return build_all()


@pytest.fixture(scope="session")
def run_cli(fmus):
    """Run the real ``hapticfmu`` entry point in a subprocess."""

    def run(*args: str, cwd: Path | None = None, timeout: float = 120):
        return subprocess.run(
            [sys.executable, "-m", "orchestrator.cli", *args],
            capture_output=True, text=True, cwd=cwd, timeout=timeout, env=os.environ.copy(),
        )

    return run


@pytest.fixture(scope="session")
def simulate_scenario(fmus):
    """Run a scenario in-process and return (arrays keyed comp.var, time [s], result)."""
    import numpy as np

    from orchestrator import prepare, simulate
    from orchestrator.master import ArrayRecorder

    def run(scenario="paper-proposed", *assignments: str, observers=(), **experiment):
        system = prepare(scenario, list(assignments), **experiment)
        recorder = ArrayRecorder()
        result = simulate(system, [recorder, *observers])
        return recorder.arrays(), np.asarray(recorder.time_ns) * 1e-9, result

    return run
