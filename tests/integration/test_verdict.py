"""A run's verdict on its loop: unstable only when a velocity grows as an unstable loop's does;
stable loops driven hard are stable; what cannot be judged says so."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hapticfmu.results import summarize
from hapticfmu.results.growth import growth

from helpers import cli

T = 1e-3
t = np.arange(5000) * T


@pytest.mark.parametrize("samples", [5000, 1000], ids=["5s", "1s"])
def test_a_steady_sampled_sine_does_not_grow(samples):
    """At any frequency up to near Nyquist its sampled extrema wander with the sampling phase
    (most of all near whole numbers of samples a period); that is not growth."""
    for omega in np.linspace(5.0, 3140.0, 1500):
        assert not growth(0.03 * np.sin(omega * t[:samples] + 0.3)).growing, omega


def test_a_resonance_building_up_levels_off():
    """A lightly damped mode (zeta 0.1 at 17 rad/s) driven at resonance grows, then settles."""
    w, zeta = 17.4, 0.1
    envelope = 1.0 - np.exp(-zeta * w * t)
    assert not growth(envelope * np.sin(w * t)).growing


def test_a_chirp_into_a_resonance_is_not_an_instability():
    """The response grows as the chirp nears the resonance, but its period shrinks with it."""
    phase = 2 * np.pi * (0.2 * t + 0.25 * t**2)  # 0.2 Hz up to 2.7 Hz
    frequency = 0.2 + 0.5 * t
    gain = 1.0 / np.abs(2.77**2 - frequency**2 + 0.2j * frequency)
    assert not growth(gain * np.sin(phase)).growing


@pytest.mark.parametrize("rate", [0.5, 3.0])
def test_an_exponentially_growing_oscillation_grows(rate):
    seen = growth(1e-3 * np.exp(rate * t) * np.sin(50.0 * t))
    assert seen.growing and seen.how == "oscillation"
    # the largest |v| of the first and last of six blocks over the last three quarters: their
    # ends are 5/8 of the run apart
    assert seen.last / seen.first == pytest.approx(math.exp(rate * t[-1] * 5 / 8), rel=0.1)


def test_a_held_signal_is_read_at_its_changes():
    """A plant stepping every 2 ms holds its velocity over two base steps: the same growth."""
    v = 1e-3 * np.exp(1.0 * t[::2]) * np.sin(50.0 * t[::2])
    assert growth(np.repeat(v, 2)).growing


def test_a_runaway_without_oscillation_grows_and_an_approach_does_not():
    assert growth(np.expm1(2.0 * t)).how == "runaway"
    assert not growth(1.0 - np.exp(-2.0 * t)).growing


def _verdict(run_cli, tmp_path, *args):
    out = tmp_path / "run.mcap"
    proc = run_cli("run", *args, "-o", str(out))
    return proc, summarize(out)["metadata"]["hapticfmu.run"]["verdict"]


@pytest.fixture
def in_process(fmus, tmp_path):
    """``hapticfmu`` run in this process (tests/helpers/cli.py): the verdict is the run's, not
    the process's (test_run_summary.py runs a diverged one through the real entry point)."""
    return lambda *args: cli.in_process(*args, cwd=tmp_path)


@pytest.mark.parametrize("omega", ["61", "100", "150"])
def test_a_stable_loop_driven_by_a_sine_is_stable(in_process, tmp_path, omega):
    proc, verdict = _verdict(in_process, tmp_path, "paper-proposed", "--set", "operator.waveform=1",
                             "--set", f"operator.omega={omega}", "--set",
                             "operator.amplitude=1")
    assert verdict == "stable" and "warning" not in proc.stderr, proc.stderr


def test_a_chirp_through_the_resonance_of_a_stable_loop_is_stable(in_process, tmp_path):
    _, verdict = _verdict(in_process, tmp_path, "paper-typical", "--set", "operator.waveform=3",
                          "--set", "operator.omega=1", "--set", "operator.omega_end=18")
    assert verdict == "stable"


def test_an_unstable_loop_whose_plant_steps_slower_is_unstable(in_process, tmp_path):
    scenario = tmp_path / "slow_plant.toml"
    scenario.write_text('extends = "paper-typical"\n[components.plant]\nstep = 0.002\n')
    proc, verdict = _verdict(in_process, tmp_path, str(scenario), "--set", "wall.K=4000",
                             "--set", "wall.B=0", "--stop-time", "3")
    assert verdict.startswith("unstable: plant.v oscillates with a growing amplitude"), verdict
    assert "warning: the loop is unstable" in proc.stderr


def test_an_unstable_axis_of_a_six_dof_loop_is_found(in_process, tmp_path):
    """K_ry = 40 N m/rad with no damping is past the ry axis's Z-width (2 b_ry / T = 33); the
    x axis, where the step acts, stays bounded."""
    _, verdict = _verdict(in_process, tmp_path, "paper6-typical", "--set", "wall.K_ry=40",
                          "--set", "wall.B_ry=0", "--stop-time", "3")
    assert verdict.startswith("unstable: plant.v_"), verdict
    assert not verdict.startswith("unstable: plant.v_x")


def test_what_cannot_be_judged_says_so(in_process, tmp_path):
    _, short = _verdict(in_process, tmp_path, "paper-typical", "--stop-time", "0.01")
    assert short == "not judged: fewer than 16 steps recorded"
    proc, failed = _verdict(in_process, tmp_path, "paper-typical", "--set", "wall.K=1e9")
    assert proc.returncode == 4 and failed.startswith("unstable: diverged")


def test_a_sweep_records_the_runs_verdict(in_process, tmp_path):
    """The sweep's stable column is the run's verdict, and each recorded point carries it."""
    proc = in_process("sweep", "paper-typical", "--set-grid", "wall.K=200,8000", "--mcap-dir",
                   str(tmp_path), "-o", str(tmp_path / "sweep.csv"))
    assert proc.returncode == 0, proc.stderr
    rows = (tmp_path / "sweep.csv").read_text().splitlines()
    header = rows[0].split(",")
    stable = [float(r.split(",")[header.index("stable")]) for r in rows[1:]]
    assert stable == [1.0, 0.0]
    verdicts = sorted(summarize(p)["metadata"]["hapticfmu.run"]["verdict"]
                      for p in tmp_path.glob("wall.K*.mcap"))
    assert verdicts[0] == "stable" and verdicts[1].startswith("unstable: plant.v")


def test_a_mode_growing_from_under_a_decaying_transient_of_another_period_is_unstable():
    """The virtual coupling at 1.4 times its Z-width: the 2 N step's slow ring decays while a
    fast mode grows from far below it (found with `hapticfmu stability paper-coupling`, whose
    map called K = 5600 stable). Over the last three quarters the period changes; over the
    last half the growing mode alone is seen."""
    t = np.arange(2000) * 1e-3
    ring = 0.08 * np.exp(-t / 1.0) * np.sin(36.0 * t)
    assert growth(ring + 1e-5 * np.exp(t / 0.131) * np.sin(362.0 * t)).growing
    assert not growth(ring).growing


@pytest.mark.parametrize("t0, sigma", [(0.0, 0.5), (1.0, 0.1), (1.0, 0.3), (1.0, 0.5),
                                       (2.0, 0.1), (2.0, 0.3)])
def test_a_resonance_building_up_late_in_the_run_is_not_growth(t0, sigma):
    """A stable loop driven at its resonance from t0: 1 - e^{-sigma (t - t0)} levels off. The
    second look over the last half (for a mode taking over) once called these unstable."""
    t = np.arange(5000) * 1e-3
    envelope = np.where(t >= t0, 1.0 - np.exp(-sigma * (t - t0)), 0.0)
    assert not growth(envelope * np.sin(67.5 * t)).growing


def test_a_long_run_is_judged_over_its_last_window_and_keeps_a_bounded_trace(fmus):
    """An open-ended paced run must not keep every velocity: past ``window`` points the
    watch trims its trace and judges the last ``window`` points, as growth() would."""
    from orchestrator import prepare, simulate
    from orchestrator.core.master import ArrayRecorder
    from orchestrator.run_io.verdict import StabilityWatch

    watch, rec = StabilityWatch(window=1000), ArrayRecorder()
    result = simulate(prepare("paper-typical", stop_time=4.5), [watch, rec])
    assert all(1000 <= len(s) <= 2000 for s in watch._samples)
    v = rec.arrays()["plant.v"]
    assert len(v) == 4501
    assert np.array_equal(np.frombuffer(watch._samples[0], dtype=float)[-1000:], v[-1000:])
    expected = "stable" if not growth(v[-1000:]).growing else "unstable"
    assert result.verdict.startswith(expected) and result.verdict == watch.verdict("completed")


def test_a_mode_the_run_hardly_excites_is_found_by_the_linear_model(in_process, tmp_path):
    """K = 4451 behind the virtual coupling: the exact loop's spectral radius is 1.0020 (a
    52 Hz mode grows 1.65x every 0.25 s) while 2 s of the step response show no growth. The
    run says both, and which to trust; the model is numpy alone (tests/fmu/test_startup.py)."""
    proc, verdict = _verdict(in_process, tmp_path, "paper-coupling", "--set", "wall.K=4451",
                             "--stop-time", "2")
    assert proc.returncode == 0, proc.stderr
    assert verdict.startswith("unstable by the linear model (spectral radius 1.0020: a 52.5 "
                              "Hz mode grows 1.65x every 0.25 s), though the recording shows "
                              "no growth yet"), verdict
    assert verdict.endswith("Trust the model: it is this loop's exact sampled-data equations")
    assert f"hapticfmu: warning: the loop is {verdict}" in proc.stderr
    assert "linear model: spectral radius 1.0020" in proc.stdout
    assert "verdict: stable" not in proc.stdout


def test_where_both_agree_the_verdict_stands_and_the_model_is_beside_it(in_process, tmp_path):
    out = tmp_path / "run.mcap"
    proc = in_process("run", "paper-coupling", "--stop-time", "2", "-o", str(out))
    run = summarize(out)["metadata"]["hapticfmu.run"]
    assert run["verdict"] == "stable" and "verdict: stable" in proc.stdout
    assert run["linear_verdict"].startswith("spectral radius 0.9981: its slowest mode decays "
                                            "to half in 0.373 s")
    # a 6-DOF loop is not one the analysis models: no linear model
    out6 = tmp_path / "six.mcap"
    in_process("run", "paper6-typical", "--stop-time", "0.1", "-o", str(out6))
    assert summarize(out6)["metadata"]["hapticfmu.run"]["linear_verdict"] == ""


def test_hunting_below_one_count_of_the_encoder_is_said_as_such():
    from orchestrator.run_io.linear_verdict import hunting

    t = np.arange(4000) * 1e-3
    v = 2e-7 * np.sin(2 * np.pi * 7 * t)  # a limit cycle: it never decays
    x_true = 0.01 + 4e-10 * np.cos(2 * np.pi * 7 * t)  # 0.8 nm peak to peak
    said = hunting(v, x_true, 1e-6, "plant.v")
    assert said is not None and said.startswith("stable, hunting: plant.v keeps oscillating")
    assert "below one count of the encoder (1e-06 m)" in said and "moves 8e-10 m" in said
    assert hunting(v * np.exp(-t), x_true, 1e-6, "plant.v") is None  # decaying: settling
    assert hunting(v, x_true, 1e-10, "plant.v") is None  # more than a count: not hunting
    assert hunting(v, x_true, 0.0, "plant.v") is None  # an ideal sensor
