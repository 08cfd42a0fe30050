"""``--json`` on the analysis commands: the numbers they print, machine-readable, for scripts."""

from __future__ import annotations

import json

import pytest

from helpers.cli import in_process


@pytest.mark.slow  # a stability map and the Z-width, in this process
def test_stability_json_holds_each_boundary(fmus, tmp_path):
    # the two grid points either side of the boundary (3133 N/m) are all the claim needs;
    # in this process, serially (two points need no forked worker)
    proc = in_process("stability", "--K", "3000,3200", "--B", "0", "--stop-time", "1",
                      "--set", "plant.load=0", "-o", str(tmp_path / "map.png"), "--json",
                      "--jobs", "1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    (b,) = json.loads(proc.stdout)["boundaries"]
    assert b["cosim_stable_K_N_per_m"] == 3000.0 and b["cosim_unstable_K_N_per_m"] == 3200.0
    assert b["pole_K_N_per_m"] == pytest.approx(3133.24, abs=0.01)
    assert b["passive_below_K_N_per_m"] == pytest.approx(3132.0, abs=1e-6)  # 2b/T
    assert (tmp_path / "map.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow  # seconds of exact loops and scipy minimizers, in this process
def test_optimize_json_says_what_qualifies_each_minimum(fmus, tmp_path):
    proc = in_process("optimize", "--points", "3", "--no-cosim", "--json", cwd=tmp_path)
    report = json.loads(proc.stdout)
    assert [r["value"] for r in report["rows"]] == [0.0, 5.0, 10.0]
    minima = {m["curve"]: m for m in report["minima"]}
    assert set(minima) == {"Eq. 12 (continuous Yt)", "Eq. 12 (sampled-data Yt)", "dB mismatch",
                           "position ISE (sampled, exact)", "position ISE (continuous)"}
    continuous = minima["Eq. 12 (continuous Yt)"]
    assert continuous["value"] == 10.0 and "no interior minimum" in continuous["note"]
    assert continuous["J"] == report["rows"][-1]["J Eq.12 continuous"]
    assert continuous["J_over_J_at_low"] == pytest.approx(
        continuous["J"] / report["rows"][0]["J Eq.12 continuous"], rel=1e-12)
    assert continuous["basin_within_10pc"] == [0.0, 10.0]  # J varies by 0.3 %: no depth
    assert report["weight"] == "lowpass:60" and report["db_band_rad_per_s"] == [1.0, 100.0]


@pytest.mark.slow  # seconds of exact loops and scipy minimizers, in this process
def test_optimize_json_writes_an_infinite_index_as_text(fmus, tmp_path):
    report = json.loads(in_process("optimize", "--reading", "paper", "--points", "2",
                                       "--no-cosim", "--json", cwd=tmp_path).stdout)
    assert report["rows"][0]["J Eq.12 sampled"] == "inf"  # Yv = s/(Bc s) at Bc = 0


@pytest.mark.slow  # a chirp through the 6-DOF FMUs and the fit, in this process
def test_identify_json_gives_the_axis_mass_and_damping(fmus, tmp_path):
    """The paper's locked-axis identification of x at home: m = 0.6576 kg, b = 1.566 N s/m."""
    proc = in_process("identify", "--axis", "x", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["M"] == pytest.approx(0.6576, rel=0.01)
    assert report["B"] == pytest.approx(1.566, rel=0.05)
    assert report["units"] == {"M": "kg", "B": "N.s/m", "K": "N/m"}
