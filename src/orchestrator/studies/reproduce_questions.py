"""The report's sections on the questions the paper leaves open (#16): each reading of J with
its optimum and how deep it is, the Z-width up to large damping for each velocity estimate,
delay and filter, and passivity to the hand with the DOB on. Each states the paper's claim
beside what the model gives, and under which assumption."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from hapticfmu.analysis import LoopParams

from ..core.changes import Changes
from .optimize import depth
from .report_text import markdown_table

PAPER_BC = 3.0


def readings_section(curves: dict[str, np.ndarray], minima: dict, grid: np.ndarray) -> list[str]:
    """Each reading's optimum over the grid and how deep it is (``optimize.depth``)."""
    rows = []
    for label, values in curves.items():
        minimum = minima[label]
        if minimum is None:
            rows.append([label, "undefined", "", "", ""])
            continue
        d = depth([(float(x), float(j)) for x, j in zip(grid, values)], minimum[:2])
        at_paper = float(np.interp(PAPER_BC, grid, values))
        ends = " (to the range's ends)" if all(d.open_ends) else ""
        ratio = f"{d.ratio:.4f}" if math.isfinite(values[0]) else "J(0) infinite"
        rows.append([label, f"{minimum[0]:.3g}", ratio,
                     f"{d.basin[0]:.3g}..{d.basin[1]:.3g}{ends}",
                     f"{100 * (at_paper / minimum[1] - 1):.2f} %"])
    lines = ["## Readings of J: each optimum and how deep it is", "",
             "The paper: \"when B_c is set to 3 [Nsec/m], the admittance error is minimized\" "
             "(Fig. 12), with w1 a 40-80 Hz low-pass because the operator's force lies in "
             "12-25 Hz. The model, over Bc in 0..10 on the grid of Fig. 12: the optimum of "
             "each reading, its depth J_min / J(Bc = 0), the basin where J stays within 10 % "
             "of J_min (linearly interpolated between the grid's points; a basin that spans "
             "the whole range means the reading hardly prefers any Bc) and how far above its "
             "minimum J is at the paper's Bc = 3. The band reading weighs |Yv - Yt|^2 by 1 over "
             "12-25 Hz and 0 elsewhere (`hapticfmu optimize --weight band:12-25`); the dB "
             "mismatch is the mean of (20 log10 |Yt/Yv|)^2 over 2000 log-spaced frequencies "
             "from 1 to 100 rad/s (`--db-band`).", ""]
    lines += markdown_table(["reading", "optimum Bc", "J_min / J(0)", "within 10 % for Bc in",
                             "J(3) above J_min"], rows)
    near = [label for label, m in minima.items() if m is not None and abs(m[0] - PAPER_BC) < 0.5]
    finite = [(float(r[2]), r[0]) for r in rows if r[2] and r[2] != "J(0) infinite"]
    deepest = min(finite, default=(math.nan, "none"))
    return lines + ["", ("Readings with their optimum within 0.5 of Bc = 3: " + "; ".join(near)
                         if near else "No reading puts its optimum within 0.5 of Bc = 3.")
                    + f" Of those finite at Bc = 0 the deepest optimum is {deepest[1]}'s, "
                    f"{100 * (1 - deepest[0]):.1f} % below J(0); the Eq. 12 readings, the "
                    "band's included, fall by under 1 % over the range.", ""]


def _zwidth_loops() -> dict[str, LoopParams]:
    base = LoopParams()
    loops = {}
    for bd in (False, True):
        for delay in (0, 1):
            for fc in (0.0, 100.0):
                name = ("backward difference" if bd else "sampled v") + (
                    f", f_c {fc:g} Hz" if fc else "") + (f", delay {delay}" if delay else "")
                loops[name] = replace(base, wall_bd=bd, delay=delay, wall_fc=fc)
    return loops


def zwidth_section(out: Path) -> list[str]:
    """The Z-width over B up to the damping edge for each velocity estimate, delay and filter
    (figure ``zwidth.png``), and the edge checked through the FMUs."""
    from .sweep import SweepJob, grid_points, run_sweep
    from .zwidth import zwidth

    curves = {name: zwidth(p, points=20) for name, p in _zwidth_loops().items()}
    rows = [[name, f"{z.edge_B:.1f}", f"{z.points[0].pole_K:.0f}",
             f"{max(r.pole_K for r in z.points):.3g}", f"{z.points[0].passive_K:.0f}",
             f"{max((r.B for r in z.points if r.passive_K > 0), default=0.0):.3g}",
             f"{z.closure_B:.4g}"]
            for name, z in curves.items()]
    edge = curves["sampled v"].edge_B
    swept = run_sweep(SweepJob("paper-typical", ("plant.load=0", "wall.K=100"), stop_time=1.0),
                      grid_points([f"wall.B={0.98 * edge},{1.02 * edge}"]))
    stable = [r.metrics["stable"] > 0.5 for r in swept]
    _zwidth_figure(curves, out / "zwidth.png")
    p = LoopParams()
    lines = ["## The Z-width up to large damping (`zwidth.png`)", "", "![zwidth.png](zwidth.png)",
             "",
             "The paper cites the Z-width (Colgate & Brown) as \"the dynamic range of "
             "achievable impedances\" and gives no numbers for its device. The model, m = "
             "0.6576 kg, b = 1.566 N s/m, T = 1 ms, wall alone: the exact pole boundary K_max(B) "
             "from B = 0 to the damping edge, where large damping alone turns the loop unstable, "
             "and the region where Colgate & Schenkel's condition for the wall's velocity "
             "holds, clipped to the stable one.", ""]
    lines += markdown_table(["velocity, filter, delay", "damping edge B [N s/m]",
                             "K_max at B = 0 [N/m]", "largest K_max [N/m]",
                             "passive K at B = 0 [N/m]", "largest B of the grid with a passive K",
                             "exact closure: largest B with a passive K [N s/m]"],
                            rows)
    lines += ["", f"For the sampled velocity the edge is b coth(bT/2m) = {edge:.2f} N s/m "
              f"(2m/T = {2 * p.m / p.T:.1f}), where the velocity's pole reaches -1, and "
              "K_max(B) falls off a cliff there; through the FMUs a wall K = 100 N/m is "
              f"{'stable' if stable[0] else 'UNSTABLE'} at B = {0.98 * edge:.0f} and "
              f"{'STABLE' if stable[1] else 'unstable'} at B = {1.02 * edge:.0f}. A sample "
              "of delay halves the edge (about m/T); a velocity filter moves it. The passive "
              "region of the backward difference, b > KT/2 + B, closes at B = b; that of the "
              "sampled velocity, K < 2b/T, is the frequency condition met by sinusoidal "
              "motions and is drawn only where the loop is also stable.", ""]
    return lines


def _zwidth_figure(curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .zwidth import draw_zwidth

    fig, axes = plt.subplots(1, 2, figsize=(14, 5), sharey=True)
    for ax, bd in zip(axes, (False, True)):
        draw_zwidth(ax, [z for z in curves.values() if z.loop.wall_bd == bd])
        ax.set_title("Z-width, " + ("backward-difference" if bd else "sampled") + " velocity")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _dob_cases() -> dict[str, dict[str, bool | float]]:
    encoder: dict[str, bool | float] = {"wall.velocity_from_position": True,
                                        "controller.velocity_from_position": True}
    return {"DOB off, sampled v": {"dob.enabled": False},
            "DOB on (the paper's), sampled v": {},
            "DOB on, encoder v in wall and controller": encoder,
            "DOB on, encoder v in the DOB too": {**encoder, "dob.velocity_from_position": True},
            "DOB on, B_n = 0 (friction taken for a disturbance)": {"dob.B_n": 0.0},
            "DOB on, M_n = m/2": {"dob.M_n": 0.3288}}


def dob_passivity_section() -> list[str]:
    """Passivity to the hand with the DOB on, against the energy through the FMUs."""
    from hapticfmu.analysis.passivity import (
        hand_energy_per_cycle,
        hand_port_margin,
        largest_passive_bc_hand,
    )

    from .measure import loop_params
    from .passivity import hand_energy_test
    from .reproduce_passivity import PASSIVITY_OMEGAS

    rows = []
    for name, values in _dob_cases().items():
        changes = Changes(values, origin="reproduce")
        p = loop_params("paper-proposed", changes)
        margin, at = hand_port_margin(p)
        bc = largest_passive_bc_hand(p)
        bc_text = "none" if math.isnan(bc) else "any" if math.isinf(bc) else f"{bc:.4g}"
        if not math.isfinite(margin):
            rows.append([name, "not stable", "", bc_text, "", ""])
            continue
        energy = hand_energy_test("paper-proposed", PASSIVITY_OMEGAS, changes)
        worst = min(energy, key=lambda r: r.energy_per_cycle)
        error = max(abs(r.energy_per_cycle / hand_energy_per_cycle(p, r.omega, 1.0) - 1)
                    for r in energy)
        rows.append([name, f"{margin:.4g} at {at:.3g} rad/s", "passive" if margin >= 0
                     else "active", bc_text, f"{worst.energy_per_cycle:.3e} at "
                     f"{worst.omega:.0f} rad/s", f"{error:.1e}"])
    lines = ["## Passivity with the DOB on", "",
             "The paper assumes the operator passive and does not discuss the passivity of the "
             "DOB loop. The model: the DOB's force depends on the measured hand force, so "
             "Colgate & Schenkel's force law of the motion does not cover it. With the hand's "
             "force held over each step (as the co-simulation and the force sensor have it), "
             "the hand's work over step k is F_h[k] (x[k+1] - x[k]) and the loop is passive to "
             "the hand when it is stable and Re Z_h(e^{jwT}) >= 0 up to Nyquist, Z_h = F_h / "
             "mean velocity over the step (at low frequency b + B + Bc - KT/2). The paper's "
             "proposed scheme (Bc = 3), the energy a 1 N sine force puts in per cycle through "
             "the FMUs at w = " + ", ".join(f"{w:.0f}" for w in PASSIVITY_OMEGAS) + " rad/s:",
             ""]
    lines += markdown_table(["loop", "min Re Z_h [N s/m]", "to the hand",
                             "largest passive Bc [N s/m]", "least energy per cycle [J]",
                             "FMUs vs analysis (rel.)"], rows)
    return lines + ["", "A DOB whose nominal model matches the plant estimates the zero "
                    "disturbance of the linear loop exactly and leaves the hand's port as it "
                    "is: passive for every Bc up to the damping edge. It does not cancel the "
                    "physical damping b (that would take B_n = 0, which here lowers the margin "
                    "by b). What makes it active is a nominal inverse fed a velocity it was not "
                    "built for (the encoder's backward difference) or a mass error. This is "
                    "passivity against a held-force hand; against a hand that imposes any motion "
                    "(Colgate & Schenkel, DOB off) the encoder velocity is active already above "
                    "Bc = 0.466.", ""]
