"""``hapticfmu passivity``: the numbers of Colgate & Schenkel's condition and of the energy
test through the FMUs, as tables and as JSON."""

from __future__ import annotations

import json
import math

import pytest

from helpers.cli import in_process

ENCODER = ["--set", "wall.velocity_from_position=true",
           "--set", "controller.velocity_from_position=true"]


@pytest.mark.slow  # the whole report: the energy tests through the FMUs, the Bc table
def test_passivity_json_for_an_encoder_velocity(fmus, tmp_path):
    """Colgate & Schenkel for the backward difference: margin b - KT/2 - |B| = 0.466 N s/m,
    which is also the largest passive Bc; the least-dissipating motion's energy through the
    FMUs is positive at every frequency, as the condition says."""
    proc = in_process("passivity", "paper-typical", *ENCODER, "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["velocity"] == "backward difference of position"
    assert report["margin_Ns_per_m"] == pytest.approx(1.566 - 0.1 - 1.0, abs=1e-9)
    assert report["largest_passive_Bc_Ns_per_m"] == pytest.approx(0.466, abs=1e-9)
    assert report["passive"] is True
    assert all(e["least_dissipating_J"] > 0 for e in report["energy_test"])
    table = {(row["T_s"], row["velocity_cutoff_Hz"]): row["Bc_Ns_per_m"]
             for row in report["encoder_largest_passive_Bc"]}
    assert table[(1e-3, 0.0)] == pytest.approx(0.466, abs=1e-9)
    assert table[(1e-3, 100.0)] > 3.0 > table[(1e-3, 200.0)]


@pytest.mark.slow  # the whole report: the energy tests through the FMUs, the Bc table
def test_passivity_of_the_proposed_scheme_with_an_encoder_is_said_in_words(fmus, tmp_path):
    # in this process: the six-DOF refusal below runs the command through the entry point
    proc = in_process("passivity", "paper-proposed", *ENCODER, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    first = proc.stdout.splitlines()[0]
    assert first.startswith("paper-proposed: not passive (Colgate & Schenkel, backward "
                            "difference of position): margin -2.534 N s/m")
    assert "largest passive controller damping: Bc = 0.466 N s/m" in proc.stdout


@pytest.mark.slow  # the whole report: the energy tests through the FMUs, the Bc table
def test_passivity_with_the_sampled_velocity_and_a_filter(fmus, tmp_path):
    proc = in_process("passivity", "paper-proposed", "--set", "wall.velocity_cutoff=100",
                          "--set", "controller.velocity_cutoff=100", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["velocity"] == "sampled velocity, low-passed at 100 Hz"
    assert report["largest_passive_Bc_Ns_per_m"] == "inf"  # K < 2b/T, whatever Bc
    assert all(e["least_dissipating_J"] is None for e in report["energy_test"])
    assert all(e["sine_J"] > 0 for e in report["energy_test"])
    assert math.isfinite(report["margin_Ns_per_m"])


def test_passivity_refuses_a_six_dof_loop_in_one_line(run_cli):
    proc = run_cli("passivity", "paper6-typical")
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert "passivity: scenario 'paper6-typical' is a 6-DOF loop" in line
