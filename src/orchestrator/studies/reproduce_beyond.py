"""The report's sections on the studies beyond the paper (issue 25): time-domain passivity, the
position ISE's optimum, the dB mismatch on a linear grid, where ``passivity`` says the loop
turns unstable, the Z-width guaranteed over a hand range, Llewellyn's test of the coupling,
coupling-design, the fractional delay, jitter (``reproduce_jitter``) and the 6-DOF device
away from home (``reproduce_workspace``). Each number with the command that gives it; the
costly searches (the whole hand box, the FMU-measured ISE, the longer tdpa runs) as their
command and where docs/analysis.md has their figures. Each section costs well under 2 s of
CPU (the small matrices on one BLAS thread)."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np

from hapticfmu.analysis import LoopParams

from .measure import loop_params
from .report_text import markdown_table
from .reproduce_jitter import jitter_section
from .reproduce_workspace import workspace_section

HAND_BOX = {"hand.k_g": (500.0, 5000.0), "hand.m_h": (0.1, 0.6), "hand.b_g": (1.0, 10.0)}
DELAYS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0)  # [samples]
TDPA_STOP = 2.0  # [s]: the report's runs; docs/analysis.md's table takes 5 s
MODES = {0: "plain", 1: "PO/PC", 2: "energy bounding"}


def _vary(box: dict[str, tuple[float, float]]) -> str:
    return " ".join(f"--vary {k}={lo:g}:{hi:g}" for k, (lo, hi) in box.items())


def tdpa_section() -> list[str]:
    """Three 2 s runs through the FMUs at 3x the Z-width: plain, PO/PC, energy bounding."""
    from hapticfmu.analysis.stability import pole_boundary

    from . import tdpa

    zwidth = pole_boundary(LoopParams(wall_bd=True))
    K = 10.0 * math.ceil(0.3 * zwidth)  # 3x, rounded up to 10 N/m
    rows = []
    for mode, name in MODES.items():
        r = tdpa.read("paper-tdpa", [f"wall.K={K:g}", f"tdpa.mode={mode}"], stop_time=TDPA_STOP)
        rows.append([name, "yes" if r.held else "no: diverges", *(
            [f"{v:.3g}" for v in (r.observed_min, r.display_energy_min,
                                  r.controller_energy_min, r.J, r.force_error, r.chatter)]
            if r.held else ["–"] * 6)])
    lines = ["## Time-domain passivity (`paper-tdpa`)", "",
             "A passivity observer/controller (Hannaford & Ryu) or energy bounding (Kim & Ryu) "
             f"between the wall and the force path, B = 1 N s/m, T = 1 ms: the plain loop's "
             f"Z-width with the backward-difference velocity is {zwidth:.0f} N/m; a wall of "
             f"{K:g} N/m (3x) through the FMUs, the 2 N step for {TDPA_STOP:g} s "
             f"(`hapticfmu tdpa --K {K:g} --stop-time {TDPA_STOP:g}`). E is the observer's "
             "energy, W the true port energy from the plant's own x_true (display: the "
             "actuator's force; controller: the tdpa output's), J Eq. 11 on the run, the force "
             "error the mean of F + F_h over the last second, chatter the RMS of the force "
             "above 50 Hz over the run's second half.", ""]
    lines += markdown_table(["mode", "held", "E observed min [J]", "display W min [J]",
                             "controller W min [J]", "J [m^2/s]", "force error [N]",
                             "chatter [N]"], rows)
    return lines + ["", "Walls of 5000 to 50000 N/m (9.75x) over 5 s and the remedies "
                    "(`alpha_max`, `v_min`, `E_max`): `hapticfmu tdpa --K 5000,15380,20000,50000`"
                    ", figures in docs/analysis.md, \"Time-domain passivity\".", ""]


def optimum_section() -> list[str]:
    """The position ISE's optimum over Bc (exact, Eq. 10) and the dB mismatch on both grids,
    by scipy's bounded Brent."""
    from scipy.optimize import minimize_scalar

    from hapticfmu.analysis.position_ise import position_ise
    from hapticfmu.analysis.transparency import db_mismatch

    p = loop_params("paper-proposed")

    def argmin(objective, xatol: float) -> float:
        found = minimize_scalar(objective, bounds=(0.0, 10.0), method="bounded",
                                options={"xatol": xatol})
        return float(found.x)

    ise = {model: argmin(lambda bc, m=model: position_ise(replace(p, Bc=bc), 2.0, m), 1e-4)
           for model in ("sampled", "continuous")}
    db = {spacing: argmin(lambda bc, b=band, s=spacing: db_mismatch(replace(p, Bc=bc), b,
                                                                    spacing=s), 1e-2)
          for spacing, band in (("log", (1.0, 100.0)), ("linear", (0.1, 100.0)))}
    rows = [["position ISE of the 2 N step, exact sampled loop", f"{ise['sampled']:.4f}",
             "`hapticfmu optimize --no-cosim --json`"],
            ["position ISE of the 2 N step, Eq. 10", f"{ise['continuous']:.4f}", "the same"],
            ["dB mismatch, 2000 log-spaced over 1-100 rad/s", f"{db['log']:.2f}",
             "`hapticfmu optimize --no-cosim`"],
            ["dB mismatch, 2000 equally spaced over 0.1-100 rad/s", f"{db['linear']:.2f}",
             "`hapticfmu optimize --no-cosim --db-grid linear --db-band 0.1 100`"]]
    lines = ["## Optima over Bc off the grid", "",
             "The paper's proposed loop, Bc in 0..10, each optimum by scipy's bounded Brent "
             "(to 1e-4 N s/m for the ISE and 1e-2 for the dB mismatch, as `optimize` does), "
             "not a grid point (the grid's Bc = 9 above):", ""]
    lines += markdown_table(["reading", "optimum Bc [N s/m]", "command"], rows)
    return lines + ["", "Through the FMUs the ISE is the exact loop's to 1e-9 (`hapticfmu "
                    "optimize --json`, its \"ISE co-sim\" curve, a run per point: too long "
                    "for this report; docs/analysis.md, \"Readings of J\"). The linear grid "
                    "weighs the band's top decade most and moves the optimum.", ""]


def unstable_bc_section() -> list[str]:
    from hapticfmu.analysis.passivity import largest_passive_bc
    from hapticfmu.analysis.stability import bc_stability_edge

    p = loop_params("paper-proposed")
    passive = largest_passive_bc(p, False)
    return ["## Where the loop turns unstable in Bc", "",
            "`hapticfmu passivity --json`: `largest_passive_Bc_Ns_per_m` is Colgate & "
            f"Schenkel's for the sampled velocity, {passive:g} (the frequency condition does "
            "not bound Bc); beside it `unstable_above_Bc_Ns_per_m`, where the exact loop "
            f"(K = 200 N/m, DOB on) turns unstable: {bc_stability_edge(p):.1f} N s/m, by "
            "bisection on its spectral radius.", ""]


def hand_range_section() -> list[str]:
    """The Z-width at the hand box's corners, where the robust search finds its worst."""
    from hapticfmu.analysis.stability import pole_boundary

    p = loop_params("paper-hand")
    assert p.hand is not None
    rows = []
    for B in (0.0, 1.0):
        corners = {c: pole_boundary(replace(p, B=B, hand=replace(p.hand, **{
            k.split(".")[1]: v for k, v in zip(HAND_BOX, c)}))) for c in
            itertools.product(*HAND_BOX.values())}
        worst = min(corners, key=lambda c: corners[c])
        rows.append([f"{B:g}", f"{pole_boundary(replace(p, B=B)):.0f}",
                     f"{corners[worst]:.0f}",
                     ", ".join(f"{k.split('.')[1]} = {v:g}" for k, v in zip(HAND_BOX, worst))])
    lines = ["## The Z-width guaranteed over a hand range", "",
             "`paper-hand` (the proposed scheme held by a hand), T = 1 ms, over hands from a "
             "light pinch to a firm grasp: " + ", ".join(
                 f"{k.split('.')[1]} {lo:g}..{hi:g}" for k, (lo, hi) in HAND_BOX.items()) +
             " (the hand model's defaults inside). The least K_max of the exact sampled loop "
             "at the box's 8 corners:", ""]
    lines += markdown_table(["B [N s/m]", "K_max, the scenario's hand [N/m]",
                             "least K_max at the corners [N/m]", "at the hand"], rows)
    return lines + ["", "The guarantee over the whole box, `hapticfmu stability paper-hand "
                    f"{_vary(HAND_BOX)} --B 0,1 --json` (a grid of 5 per parameter, bounded "
                    "Nelder-Mead from its worst point, a confirming local grid of 9: 853 "
                    "evaluations, some 30 s), finds nothing below the corner: the same "
                    "values, docs/analysis.md, \"Guarantees over hand ranges\".", ""]


def coupling_section() -> list[str]:
    """Llewellyn's test of the paper's coupling and of a stiffer one; coupling-design."""
    from hapticfmu.analysis.two_port import llewellyn

    from .coupling_design import design

    p = loop_params("paper-coupling")
    assert p.coupling is not None
    rows = []
    for K_vc in (p.coupling.K_vc, 4 * p.coupling.K_vc):
        t = llewellyn(replace(p, coupling=replace(p.coupling, K_vc=K_vc)))
        rows.append([f"{K_vc:g}", f"{p.coupling.B_vc:g}", f"{t.re_y11:.3g}", f"{t.re_y22:.3g}",
                     f"{t.cross:.3g} at {t.at:.0f} rad/s",
                     "yes" if t.absolutely_stable else "no"])
    Ks, Bs = list(np.linspace(500.0, 8000.0, 6)), [0.0, 1.0, 2.0, 4.0]
    c = design("paper-coupling", ["wall.K=3000"], Ks, Bs)
    lines = ["## The coupling's two-port: Llewellyn and coupling-design", "",
             "Adams & Hannaford's two-port of `paper-coupling` (device, loop, coupling and "
             "tool between the hand's and the environment's held forces), Llewellyn's "
             "conditions on 4000 frequencies up to Nyquist (`hapticfmu coupling-design "
             f"--K-vc {p.coupling.K_vc:g} --B-vc {p.coupling.B_vc:g} --json`: "
             "`llewellyn_least_cross`; a coupling that fails is refused):", ""]
    lines += markdown_table(["K_vc [N/m]", "B_vc [N s/m]", "min Re y11", "min Re y22",
                             "least third condition", "absolutely stable"], rows)
    lines += ["", "`hapticfmu coupling-design --set wall.K=3000 --K-vc 500:8000:6 --B-vc "
              f"0,1,2,4`: K_vc = {c.K_vc:g} N/m, B_vc = {c.B_vc:g} N s/m, the wall displayed "
              f"as {c.displayed_K:.0f} N/m in series; {c.admissible} of {c.candidates} "
              "couplings admissible" + (", the grid's stiffest" if c.at_grid_end else "") +
              ". For every hand of the box above, the loop's stability alone (`hapticfmu "
              "coupling-design paper-coupling-hand --set wall.K=3000 --K-vc 4000,16000,32000 "
              f"--B-vc 2 {_vary(HAND_BOX)} --no-llewellyn`, some 3 s): docs/analysis.md, "
              "\"The coupling's two-port\".", ""]
    return lines


def fractional_delay_section() -> list[str]:
    from hapticfmu.analysis.fractional_delay import delayed_pole_boundary

    loops = {"B = 0": LoopParams(B=0.0), "B = 1, sampled velocity": LoopParams(),
             "B = 1, backward difference": LoopParams(wall_bd=True)}
    rows = [[name, *(f"{delayed_pole_boundary(p, d * p.T):.0f}" for d in DELAYS)]
            for name, p in loops.items()]
    lines = ["## K_max against a fractional delay", "",
             "The computation delay in seconds, tau = (d + alpha) T, exact (the modified "
             "z-transform of the device's hold), the DOB off, T = 1 ms; K_max [N/m] "
             "(`python -c 'from hapticfmu.analysis import LoopParams; from "
             "hapticfmu.analysis.fractional_delay import delayed_pole_boundary; "
             "print(delayed_pole_boundary(LoopParams(), 0.5e-3))'`):", ""]
    lines += markdown_table(["delay [samples]", *(f"{d:g}" for d in DELAYS)], rows)
    return lines + ["", "Between samples K_max follows (b + B)/(T/2 + tau): the hold's half "
                    "sample and the delay add.", ""]


def beyond_section() -> str:
    """Every section above, its small matrices on one BLAS thread."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return "\n".join(["# Beyond the paper", "", *tdpa_section(), *optimum_section(),
                          *unstable_bc_section(), *hand_range_section(), *coupling_section(),
                          *fractional_delay_section(), *jitter_section(),
                          *workspace_section()])
