"""The readings of J: the paper's 12-25 Hz band as a weight, the dB mismatch on a stated
grid and band, and how deep each reading's minimum is."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import integrate

from hapticfmu.analysis import LoopParams, index_frequency_domain, sampled_data_loop
from hapticfmu.analysis.transparency import band_index_discrete, db_mismatch
from hapticfmu.analysis.weight import Weight

from helpers.cli import in_process

BAND = Weight.parse("band:12-25")
PROPOSED = LoopParams(dob=True, Bc=3.0)


def _eq10(p: LoopParams, w: float) -> complex:
    """Eq. 10 written out again: P / (1 + ZOH P (V + C))."""
    s = 1j * w
    P = 1 / (p.m * s + p.b)
    return P / (1 + (1 - np.exp(-s * p.T)) / (s * p.T) * P * ((p.K + p.B * s) / s + p.Bc))


def test_the_band_weight_is_the_integral_over_the_band_only():
    """(1/pi) int_{2 pi 12}^{2 pi 25} |Yv - Yt|^2 d omega, by an independent quadrature, for
    Yt of Eq. 10 and for the exact sampled-data Yt (python-control's own frequency response)."""
    yv = lambda w: 1j * w / (PROPOSED.B * 1j * w + PROPOSED.K)  # noqa: E731
    lo, hi = 2 * math.pi * 12, 2 * math.pi * 25
    continuous = integrate.quad(lambda w: abs(yv(w) - _eq10(PROPOSED, w)) ** 2, lo, hi)[0]
    assert index_frequency_domain(PROPOSED, weight=BAND) == pytest.approx(
        continuous / math.pi, rel=1e-9)
    loop = sampled_data_loop(PROPOSED)[1, 0]  # F_h -> v
    sampled = integrate.quad(lambda w: abs(yv(w) - complex(loop(np.exp(1j * w * PROPOSED.T))))
                             ** 2, lo, hi, limit=200)[0]
    assert index_frequency_domain(PROPOSED, weight=BAND, model="sampled") == pytest.approx(
        sampled / math.pi, rel=1e-6)


def test_bands_add_up_and_differ_from_the_low_pass():
    parts = [index_frequency_domain(PROPOSED, weight=Weight("band", lo, hi))
             for lo, hi in ((12, 18), (18, 25))]
    assert sum(parts) == pytest.approx(index_frequency_domain(PROPOSED, weight=BAND), rel=1e-8)
    assert index_frequency_domain(PROPOSED, weight=BAND) < 0.1 * index_frequency_domain(PROPOSED)
    assert index_frequency_domain(PROPOSED, weight=Weight("lowpass", 0, 60)) == \
        index_frequency_domain(PROPOSED, weight_hz=60.0)


@pytest.mark.parametrize("spec, message", [
    ("band:25-12", "0 <= LOW < HIGH"), ("bnd:12-25", "expected lowpass:HZ or band:LOW-HIGH"),
    ("lowpass:-1", "expected 0 < HZ"), ("band:12", "expected lowpass:HZ or band:LOW-HIGH")])
def test_a_bad_weight_is_refused_by_name(spec, message):
    with pytest.raises(ValueError, match=message):
        Weight.parse(spec)


def test_the_db_mismatch_is_the_log_frequency_mean_on_its_stated_grid():
    """Mean of (20 log10 |Yt/Yv|)^2 over 2000 log-spaced points = (1/ln(hi/lo)) int d^2 dln w
    (the grid's quadrature error is O(1/points))."""
    p = PROPOSED
    loop = sampled_data_loop(p)[1, 0]

    def d2(u: float) -> float:
        w = math.exp(u)
        yt = complex(loop(np.exp(1j * w * p.T)))
        return (20 * math.log10(abs(yt) / abs(1j * w / (p.B * 1j * w + p.K)))) ** 2

    for band in ((1.0, 100.0), (10.0, 60.0)):
        exact = integrate.quad(d2, *np.log(band), limit=400)[0] / math.log(band[1] / band[0])
        assert db_mismatch(p, band) == pytest.approx(exact, rel=2e-3)
    with pytest.raises(ValueError, match="dB band 1-5000 rad/s"):
        db_mismatch(p, (1.0, 5000.0))


def test_the_depth_of_a_parabola_is_its_10_percent_basin():
    from orchestrator.studies.optimize import depth

    xs = np.linspace(0.0, 10.0, 101)
    curve = [(float(x), 1.0 + (x - 3.0) ** 2) for x in xs]
    d = depth(curve, (3.0, 1.0))
    assert d.basin == pytest.approx((3 - math.sqrt(0.1), 3 + math.sqrt(0.1)), abs=3e-3)
    assert d.ratio == pytest.approx(1 / 10.0) and d.open_ends == (False, False)
    flat = depth([(0.0, 1.0), (5.0, 1.001), (10.0, 1.002)], (0.0, 1.0))
    assert flat.basin == (0.0, 10.0) and flat.open_ends == (True, True)


@pytest.mark.slow
def test_each_readings_minimum_and_its_depth(fmus):
    """The dB mismatch has an interior minimum near Bc = 5.45 (1-100 rad/s); over 0..40 its
    10 % basin is interior and J there is 1.1 J_min, evaluated directly; Eq. 12 with the band
    weight falls to the end of the range."""
    from orchestrator.studies.optimize import index_curves

    # 21 points: the basin's edge, interpolated between them, is still 1.1 J_min to 3e-4
    curves = index_curves("paper-proposed", "controller.Bc", (0.0, 40.0), points=21,
                          weight=BAND, cosim=False)
    x, j = curves.minima["dB mismatch"]
    assert x == pytest.approx(5.45, abs=0.02) and curves.notes["dB mismatch"] == ""
    basin = curves.depths["dB mismatch"]
    assert basin.open_ends == (True, False)  # J(0) is within 10 % of J_min
    assert db_mismatch(LoopParams(dob=True, Bc=basin.basin[1])) == pytest.approx(1.1 * j,
                                                                                rel=2e-3)
    assert curves.minima["Eq. 12 (continuous Yt)"][0] == 40.0


def test_the_band_weight_through_the_fmus_is_the_exact_loops(fmus):
    """The error's transfer function measured from a pulse through the FMUs, integrated over
    12-25 Hz, equals the exact discrete loop's (1e-9)."""
    from orchestrator.studies.optimize import cosim_index

    measured, exact = cosim_index("paper-proposed", ["controller.Bc=3"], "wall", BAND)
    assert exact == pytest.approx(band_index_discrete(PROPOSED, BAND), rel=1e-12)
    assert measured == pytest.approx(exact, rel=1e-9)


@pytest.mark.slow  # seconds of exact loops and scipy minimizers, in this process
def test_optimize_takes_the_band_and_the_db_band(fmus, tmp_path):
    proc = in_process("optimize", "--weight", "band:12-25", "--db-band", "10", "60",
                          "--points", "2", "--no-cosim", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["weight"] == "band:12-25" and report["db_band_rad_per_s"] == [10.0, 60.0]
    row = report["rows"][0]
    assert row["J Eq.12 continuous"] == pytest.approx(
        index_frequency_domain(LoopParams(dob=True), weight=BAND), rel=1e-12)
    assert row["dB mismatch"] == pytest.approx(db_mismatch(LoopParams(dob=True), (10.0, 60.0)),
                                               rel=1e-12)


@pytest.mark.parametrize("args, message", [
    (("--weight", "band:12-600"), "--weight band:12-600: the band ends above the Nyquist"),
    (("--weight", "band:12-25", "--weight-hz", "60"), "give one of them"),
    (("--weight", "hann:3"), "--weight 'hann:3': expected lowpass:HZ or band:LOW-HIGH"),
    (("--db-band", "100", "10"), "--db-band 100 10: expected 0 < LOW < HIGH"),
])
def test_optimize_refuses_a_bad_weight_in_one_line(fmus, tmp_path, args, message):
    """In this process: the refusal's line and code are run_command's (test_optimize_readings
    refuses --db-grid through the real entry point)."""
    proc = in_process("optimize", *args, "--no-cosim", "--points", "2", cwd=tmp_path)
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert message in line
