"""Time-domain passivity (hapticfmu.models.passivity_control, scenario paper-tdpa): the model
against an independent loop written here in numpy, and through the FMUs at B = 1, T = 1 ms, no
delay, where the plain loop's Z-width is 5126 N/m (backward-difference wall velocity)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.stability import pole_boundary
from hapticfmu.models import PassivityControl
from orchestrator.core.master import simulate_to_arrays
from orchestrator.errors import DivergenceError
from orchestrator.runner import prepare
from orchestrator.studies import tdpa

M, B_DEV, T = 0.6576, 1.566, 1e-3
ZWIDTH = 5126.245662  # pole_boundary(LoopParams(wall_bd=True)), checked below


def reference_loop(K: float, mode: int, n: int = 3000, push: float = 1.5):
    """The device (exact ZOH step), a backward-difference wall (B = 1) and the observer and
    controller as the module's docstring defines them, written out afresh: (x, F, E)."""
    a = B_DEV / M
    e = math.exp(-a * T)
    c_xv, c_xu, c_vu = (1 - e) / a, (T - (1 - e) / a) / B_DEV, (1 - e) / B_DEV
    x = v = x_prev = f_prev = 0.0
    stored = 0.0
    xs, fs, es = [], [], []
    for k in range(n):
        if k:
            stored += -f_prev * (x - x_prev) + (B_DEV * (x - x_prev) ** 2 / T if mode == 2 else 0)
        vel = (x - x_prev) / T if k else 0.0
        f_env = -K * x - 1.0 * vel
        h = T if k else 0.0
        deficit = stored - f_env * vel * h
        alpha = -deficit / (h * vel * vel) if mode and deficit < 0 and vel != 0 else 0.0
        f = f_env - alpha * vel
        xs.append(x), fs.append(f), es.append(stored - f * vel * h)
        x_prev, f_prev = x, f
        x, v = x + c_xv * v + c_xu * (f + push), e * v + c_vu * (f + push)
    return np.array(xs), np.array(fs), np.array(es)


def model_loop(K: float, mode: int, n: int = 3000, push: float = 1.5):
    model = PassivityControl(PassivityControl.Params(mode=mode, velocity_from_position=True))
    model.reset(0.0)
    a = B_DEV / M
    e = math.exp(-a * T)
    x = v = x_prev = 0.0
    xs, fs, es = [], [], []
    for k in range(n):
        vel = (x - x_prev) / T if k else 0.0
        u = (x, v, -K * x - vel)
        f, energy, _ = model.outputs(k * T, u)
        model.advance(k * T, T, u)
        xs.append(x), fs.append(f), es.append(energy)
        x_prev = x
        x, v = (x + (1 - e) / a * v + (T - (1 - e) / a) / B_DEV * (f + 1.5),
                e * v + (1 - e) / B_DEV * (f + 1.5))
    return np.array(xs), np.array(fs), np.array(es)


def test_the_zwidth_the_claims_are_measured_against():
    assert pole_boundary(LoopParams(wall_bd=True)) == pytest.approx(ZWIDTH, abs=1e-5)
    assert pole_boundary(LoopParams()) == pytest.approx(5134.04, abs=0.01)


@pytest.mark.parametrize("mode", [1, 2])
def test_the_model_is_the_observer_and_controller_written_out_independently(mode):
    ours, theirs = model_loop(20000.0, mode), reference_loop(20000.0, mode)
    for a, b in zip(ours, theirs):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-15)
    assert np.max(np.abs(ours[0])) < 1e-3  # held, where the plain loop diverges
    assert np.max(np.abs(reference_loop(20000.0, 0)[0])) > 1.0


def test_off_the_controller_passes_the_force_and_still_observes():
    model = PassivityControl(PassivityControl.Params(mode=0))
    model.reset(0.0)
    model.advance(0.0, T, (0.0, 0.0, -1.0))
    f, energy, alpha = model.outputs(T, (1e-3, 0.5, 3.0))
    assert (f, alpha) == (3.0, 0.0)
    assert energy == pytest.approx(1.0 * 1e-3 - 3.0 * 0.5 * T, rel=1e-15)  # -F_k dx, less F v T


def test_the_remedies_bound_the_damping_and_the_stored_energy():
    p = PassivityControl.Params(mode=1, alpha_max=50.0, E_max=1e-4)
    model = PassivityControl(p)
    model.reset(0.0)
    model.advance(0.0, T, (0.0, 0.0, -10.0))  # 10 N held against +x motion: energy in
    f, energy, alpha = model.outputs(T, (1e-3, 1e-3, 10.0))
    assert alpha == 0.0 and energy == pytest.approx(1e-4 - 10.0 * 1e-3 * T)  # capped
    model.advance(T, T, (1e-3, 1e-3, 10.0))
    f, energy, alpha = model.outputs(2 * T, (1.1e-3, 0.1, 10.0))
    assert alpha == 50.0 and energy < 0.0  # the deficit carried, the damping bounded
    idle = PassivityControl(PassivityControl.Params(mode=1, v_min=1.0))
    idle.reset(0.0)
    idle.advance(0.0, T, (0.0, 0.0, 0.0))
    assert idle.outputs(T, (0.0, 0.5, 10.0))[2] == 0.0


def bins_above(force: np.ndarray, cutoff: float) -> float:
    """Chatter the other way: the two-sided DFT's power above the cutoff (Parseval)."""
    spectrum = np.fft.fft(force)
    hz = np.abs(np.fft.fftfreq(len(force), T))
    return math.sqrt(np.sum(np.abs(spectrum[hz > cutoff]) ** 2)) / len(force)


def yv_velocity(K: float, B: float, force: np.ndarray) -> np.ndarray:
    """The wall's Yv = s/(Bs + K) driven by the held force, discretized by scipy (ZOH)."""
    num, den, _ = signal.cont2discrete(([1.0, 0.0], [B, K]), T, method="zoh")
    return signal.lfilter(np.ravel(num), den, force)


@pytest.fixture(scope="module")
def walls():
    """Through the FMUs: the plain loop and both modes on a wall 3x past the Z-width."""
    return {mode: run(3.0 * ZWIDTH, mode) for mode in (0, 1, 2)}


def run(K: float, mode: int, master: str | None = None):
    try:
        return simulate_to_arrays(prepare("paper-tdpa", [f"wall.K={K}", f"tdpa.mode={mode}"],
                                          master=master))
    except DivergenceError:
        return None


def test_the_plain_loop_diverges_3x_past_the_zwidth_and_both_modes_hold_it(walls):
    assert walls[0] is None
    for mode in (1, 2):
        y, t = walls[mode]
        assert t[-1] == pytest.approx(5.0)
        assert np.max(np.abs(y["plant.x_true"])) < 1e-3
        # the push held: the wall's mean force over the last second is the 2 N to 1 %
        last = t >= 4.0
        assert np.mean(y["tdpa.F"][last]) == pytest.approx(-2.0, rel=0.01)


def test_observed_energy_never_below_zero_and_the_true_port_energy_bounded(walls):
    for mode in (1, 2):
        y, _ = walls[mode]
        assert np.min(y["tdpa.E"]) >= -1e-9
        x = y["plant.x_true"]
        work = -np.cumsum(y["zoh.F"][:-1] * np.diff(x))  # the plant's own states
        own = -np.cumsum(y["tdpa.F"][:-1] * np.diff(x))
        if mode == 1:  # what the observer sees is the true work: >= 0 to round-off
            assert np.min(own) >= -1e-9
        # energy bounding gives back at most what the device's damping dissipated
        dissipated = np.cumsum(B_DEV * y["plant.v"][:-1] ** 2 * T)
        assert np.min(own + dissipated) > -1e-5
        assert np.max(np.abs(work)) < 2e-3  # the display's whole exchange, DOB included


def test_the_studys_readings_are_the_independent_computations(walls):
    for mode in (1, 2):
        y, t = walls[mode]
        reading = tdpa.read("paper-tdpa", [f"wall.K={3.0 * ZWIDTH}", f"tdpa.mode={mode}"])
        force, push = y["tdpa.F"], y["operator.F"]
        assert reading.held and reading.observed_min == np.min(y["tdpa.E"])
        x = y["plant.x_true"]
        assert reading.display_energy_min == pytest.approx(
            min(0.0, np.min(-np.cumsum(y["zoh.F"][:-1] * np.diff(x)))), rel=1e-12, abs=1e-18)
        assert reading.chatter == pytest.approx(bins_above(force[len(force) // 2:], 50.0),
                                                rel=1e-9)
        assert reading.force_error == pytest.approx(np.mean((force + push)[t >= 4.0]),
                                                    rel=1e-12)
        v_v = yv_velocity(3.0 * ZWIDTH, 1.0, push)
        assert reading.J == pytest.approx(np.sum((v_v - y["plant.v"]) ** 2) * T, rel=1e-6)


def test_under_jacobi_the_observer_pairs_the_wrong_force_and_the_loop_diverges():
    """Jacobi's extra samples: the force the controller computes at t_k reaches the plant
    steps later, so the observer's held-force work is not the work that moved the handle."""
    assert run(2000.0, 1, master="jacobi") is None
    assert run(2000.0, 1) is not None


def test_the_linear_analysis_and_the_runs_verdict_refuse_the_energy_dependent_damper():
    from orchestrator.run_io.linear_verdict import linear_verdict
    from orchestrator.studies.analysable import analysis_refusal

    system = prepare("paper-tdpa")
    assert linear_verdict(system) is None
    assert "has a passivity controller" in (analysis_refusal(system) or "")


def test_hapticfmu_tdpa_prints_the_three_modes_and_refuses_a_loop_without_one(fmus, tmp_path):
    import json

    from helpers.cli import in_process

    proc = in_process("tdpa", "--K", "20000", "--stop-time", "1", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)["rows"]
    assert [(r["mode"], r["held"]) for r in rows] == [(0, False), (1, True), (2, True)]
    assert all(r["observed_energy_min_J"] >= -1e-9 for r in rows[1:])
    proc = in_process("tdpa", "paper-typical", cwd=tmp_path)
    assert proc.returncode == 2
    assert "no passivity controller (a component built from the tdpa FMU)" in proc.stderr
