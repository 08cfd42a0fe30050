"""benchmarks/master_overhead.py: it refuses a multi-rate scenario (the floor would do unequal
work) and runs a scenario at the scenario's own step."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from helpers import ROOT

BENCHMARK = ROOT / "benchmarks" / "master_overhead.py"


def _benchmark():
    spec = importlib.util.spec_from_file_location("master_overhead", BENCHMARK)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow  # the benchmark in a subprocess
def test_the_overhead_benchmark_refuses_a_multi_rate_scenario(fmus, tmp_path):
    scenario = tmp_path / "mr.toml"
    scenario.write_text('extends = "paper-proposed"\n[components.dob]\nstep = 0.003\n')
    proc = subprocess.run([sys.executable, str(BENCHMARK), str(scenario), "--steps", "10",
                           "--repeat", "1"], capture_output=True, text=True, timeout=1200)
    assert proc.returncode != 0 and proc.stdout == ""
    assert proc.stderr.strip().splitlines() == [
        "master_overhead: scenario 'mr' is multi-rate (dob every 3 steps): the floor steps "
        "every FMU every step, so it would compare unequal work"]


@pytest.mark.slow  # the benchmark in a subprocess
def test_the_overhead_benchmark_runs_the_scenarios_own_step(fmus, tmp_path):
    scenario = tmp_path / "slow.toml"
    scenario.write_text('extends = "paper-typical"\n[experiment]\nstep = 0.002\n'
                        'start_time = 0.5\n')
    system = _benchmark().benchmarked(str(scenario), 50)
    assert system.experiment.stop_time == pytest.approx(0.5 + 50 * 0.002)
    proc = subprocess.run([sys.executable, str(BENCHMARK), str(scenario), "--steps", "50",
                           "--repeat", "1"], capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr
    assert "master / floor" in proc.stdout
