"""``hapticfmu coupling-design``: the stiffest admissible coupling of its grid, checked on a
denser frequency grid, against the grid's stiffer couplings, and through the FMUs."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np

from hapticfmu.analysis.stability import spectral_radius
from hapticfmu.analysis.two_port import llewellyn
from orchestrator.core.master import simulate_to_arrays
from orchestrator.runner import prepare
from orchestrator.studies.coupling_design import design
from orchestrator.studies.measure import loop_params

from helpers.cli import in_process

KS, BS = [500.0, 1000.0, 2000.0, 4000.0, 8000.0], [0.0, 1.0, 4.0]


def test_the_choice_is_admissible_and_no_stiffer_coupling_of_the_grid_is(fmus):
    base = ["wall.K=3000"]
    c = design("paper-coupling", base, KS, BS)
    p = loop_params("paper-coupling", base)

    def admissible(K_vc, B_vc, points=4000):
        q = replace(p, coupling=replace(p.coupling, K_vc=K_vc, B_vc=B_vc))
        return llewellyn(q, points).absolutely_stable and spectral_radius(q) < 1.0

    assert admissible(c.K_vc, c.B_vc, points=20000)
    assert c.displayed_K == 3000.0 * c.K_vc / (3000.0 + c.K_vc)
    assert not any(admissible(K, B) for K in KS if K > c.K_vc for B in BS)
    y, t = simulate_to_arrays(prepare("paper-coupling", [
        *base, f"coupling.K_vc={c.K_vc}", f"coupling.B_vc={c.B_vc}", "plant.load=0"],
        stop_time=3.0))
    v = y["plant.v"]
    assert np.ptp(v[t >= 2.5]) < np.ptp(v[(t >= 2.0) & (t < 2.5)])  # it rings down


def test_coupling_design_json_and_a_scenario_without_a_coupling(fmus, tmp_path):
    proc = in_process("coupling-design", "--K-vc", "1000,4000", "--B-vc", "1,4", "--json",
                      cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert (r["K_vc_N_per_m"], r["B_vc_Ns_per_m"]) == (4000.0, 4.0) and r["at_grid_end"]
    proc = in_process("coupling-design", "paper-typical", cwd=tmp_path)
    assert proc.returncode == 2 and "has no virtual coupling" in proc.stderr
