"""``hapticfmu passivity --json``'s unstable_above_Bc_Ns_per_m: where the loop turns unstable
as Bc grows, beside largest_passive_Bc_Ns_per_m (the condition's alone, inf for the sampled
velocity), against the device's two-state loop written out here."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.stability import bc_stability_edge

from helpers.cli import in_process


def two_state_radius(bc: float, K: float = 200.0, B: float = 1.0, m: float = 0.6576,
                     b: float = 1.566, T: float = 1e-3) -> float:
    """The plant's exact ZOH step closed by the wall and controller on x_k, v_k."""
    a = b / m
    e = math.exp(-a * T)
    phi = np.array([[1.0, (1 - e) / a], [0.0, e]])
    gamma = np.array([(T - (1 - e) / a) / b, (1 - e) / b])
    closed = phi + np.outer(gamma, [-K, -(B + bc)])
    return float(max(abs(np.linalg.eigvals(closed))))


def test_the_edge_is_where_the_two_state_loop_reaches_the_unit_circle():
    expected = brentq(lambda bc: two_state_radius(bc) - 1.0, 1000.0, 2000.0, xtol=1e-10)
    assert bc_stability_edge(LoopParams()) == pytest.approx(expected, rel=1e-9)
    assert bc_stability_edge(LoopParams(dob=True, Bc=3.0)) == pytest.approx(expected, rel=1e-9)
    assert bc_stability_edge(LoopParams(K=7000.0)) == 0.0  # past the Z-width at Bc = 0


@pytest.mark.slow  # the whole report: the energy tests through the FMUs, the Bc table
def test_passivity_json_gives_the_edge_and_keeps_the_conditions_bound(fmus, tmp_path):
    proc = in_process("passivity", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["largest_passive_Bc_Ns_per_m"] == "inf"  # K < 2b/T: the condition alone
    edge = brentq(lambda bc: two_state_radius(bc) - 1.0, 1000.0, 2000.0, xtol=1e-10)
    assert report["unstable_above_Bc_Ns_per_m"] == pytest.approx(edge, rel=1e-9)
    assert report["hand_port"]["largest_passive_Bc_Ns_per_m"] <= edge
