"""The readings of ``hapticfmu optimize`` beyond Eq. 12: the position ISE of the 2 N step over
Bc (exact sampled, continuous, through the FMUs), and the dB mismatch on a linear grid; each
against a computation written here."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import integrate, signal
from scipy.linalg import expm
from scipy.optimize import minimize_scalar

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.admittance import sampled_data_admittance
from hapticfmu.analysis.matrices import loop_matrices
from hapticfmu.analysis.position_ise import position_ise
from hapticfmu.analysis.transparency import db_mismatch

from helpers.cli import in_process


def simulated_ise(bc: float, steps: int = 20000) -> float:
    """The exact loop stepped 20 s from rest under 2 N, against scipy's ZOH of 1/(Bs + K)."""
    p = LoopParams(dob=True, Bc=bc)
    A, B, C = loop_matrices(p, expm=expm)
    z, x = np.zeros(A.shape[0]), np.empty(steps)
    for k in range(steps):
        x[k] = C[0] @ z
        z = A @ z + B[:, 0] * 2.0
    num, den, _ = signal.cont2discrete(([1.0], [p.B, p.K]), p.T, method="zoh")
    x_v = signal.lfilter(np.ravel(num), den, np.full(steps, 2.0))
    return float(p.T * np.sum((x_v - x) ** 2))


def eq10_ise(bc: float) -> float:
    """Parseval on Eq. 10 written out, integrated on a log grid by the trapezoid rule."""
    p = LoopParams(dob=True, Bc=bc)
    w = np.geomspace(1e-4, 1e6, 400001)
    s = 1j * w
    plant = 1.0 / (p.m * s + p.b)
    zoh = -np.expm1(-s * p.T) / (s * p.T)
    yt = plant / (1.0 + zoh * plant * ((p.K + p.B * s) / s + p.Bc))
    integrand = np.abs(2.0 * (s / (p.B * s + p.K) - yt) / s**2) ** 2
    return float(integrate.trapezoid(integrand, w) / math.pi)


@pytest.mark.parametrize("bc", [0.0, 3.0, 9.0])
def test_the_exact_ise_is_the_loop_stepped_out(bc):
    assert position_ise(LoopParams(dob=True, Bc=bc)) == pytest.approx(simulated_ise(bc),
                                                                      rel=1e-9)


@pytest.mark.parametrize("bc", [3.0, 9.0])
def test_the_continuous_ise_is_parseval_on_eq10(bc):
    assert position_ise(LoopParams(dob=True, Bc=bc), model="continuous") == pytest.approx(
        eq10_ise(bc), rel=1e-4)


@pytest.mark.slow  # seconds of exact loops over a grid or an optimizer
def test_the_ise_optimum_over_bc_is_9_010_sampled_and_9_010_continuous(fmus):
    from orchestrator.studies.optimize import index_curves

    # bounds 0.2 wide around it: fewer 20 s loops stepped out in Python than over (8.5, 9.5)
    independent = minimize_scalar(simulated_ise, bounds=(8.9, 9.1), method="bounded",
                                  options={"xatol": 1e-5}).x
    assert independent == pytest.approx(9.0100, abs=1e-4)
    curves = index_curves("paper-proposed", "controller.Bc", (0.0, 10.0), points=3,
                          cosim=False)
    sampled = curves.minima["position ISE (sampled, exact)"]
    assert sampled[0] == pytest.approx(independent, abs=2e-4) and sampled[0] not in (5.0, 10.0)
    assert sampled[1] == pytest.approx(simulated_ise(sampled[0]), rel=1e-9)
    # Eq. 10's ZOH is close to half a sample's delay: the same optimum to 1e-4
    assert curves.minima["position ISE (continuous)"][0] == pytest.approx(9.0101, abs=2e-4)


def test_the_ise_through_the_fmus_is_the_exact_loops(fmus):
    from orchestrator.studies.optimize import cosim_ise

    assert cosim_ise("paper-proposed", ["controller.Bc=9.01"]) == pytest.approx(
        simulated_ise(9.01), rel=1e-9)


def test_the_db_mismatch_on_a_linear_grid_is_the_plain_mean_and_moves_the_optimum():
    p = LoopParams(dob=True, Bc=3.0)
    w = np.linspace(0.1, 100.0, 2000)
    yv = 1j * w / (p.B * 1j * w + p.K)
    expected = np.mean((20 * np.log10(np.abs(sampled_data_admittance(p, w) / yv))) ** 2)
    assert db_mismatch(p, (0.1, 100.0), spacing="linear") == pytest.approx(expected, rel=1e-12)
    best = minimize_scalar(lambda bc: db_mismatch(LoopParams(dob=True, Bc=bc), (0.1, 100.0),
                                                  spacing="linear"),
                           bounds=(0.0, 10.0), method="bounded", options={"xatol": 1e-4}).x
    assert best == pytest.approx(3.47, abs=0.01)


@pytest.mark.slow  # seconds of exact loops over a grid or an optimizer
def test_optimize_takes_the_db_grid_by_option_and_refuses_another(fmus, tmp_path):
    proc = in_process("optimize", "--points", "2", "--no-cosim", "--db-grid", "linear",
                          "--db-band", "0.1", "100", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    minima = {m["curve"]: m for m in report["minima"]}
    assert report["db_grid"] == "linear"
    assert minima["dB mismatch"]["value"] == pytest.approx(3.47, abs=0.02)
    assert minima["position ISE (sampled, exact)"]["value"] == pytest.approx(9.010, abs=1e-3)
    proc = in_process("optimize", "--db-grid", "cubic", "--no-cosim", cwd=tmp_path)
    assert proc.returncode == 2 and "--db-grid cubic: expected 'log' or 'linear'" in proc.stderr
