"""`hapticfmu reproduce`: the paper's Figs. 9-14 and a report of the numbers behind them.

Every figure comes from recorded runs (the points each MCAP file holds, kept in memory as they
are written: reading the files back took ~10 % of the command) or from the analysis package;
the admittance figures also carry stepped-sine points measured through the FMUs. Nothing is
drawn by hand, and no formula is tuned to hit the paper's numbers.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hapticfmu.analysis import (
    LoopParams,
    index_frequency_domain,
    sampled_data_admittance,
    virtual_admittance,
)
from hapticfmu.analysis.transparency import db_mismatch, index_time_domain, position_error
from hapticfmu.analysis.weight import Weight
from hapticfmu.results import Recording

from ..core.changes import Changes
from ..core.master import ArrayRecorder, simulate, simulate_to_arrays
from ..core.pool import process_pool
from ..run_io.recorder import McapRecorder
from ..runner import prepare
from .measure import loop_params, measure_admittance
from .optimize import cosim_index
from .progress import each, stage
from .report_text import markdown_table
from .reproduce_beyond import beyond_section
from .reproduce_figures import JCurve, admittance_figure, j_figure, response_figure
from .reproduce_open import open_questions_section
from .reproduce_passivity import bc_passive, passivity_of_bc, passivity_section
from .reproduce_questions import dob_passivity_section, readings_section, zwidth_section

SCHEMES = ("paper-typical", "paper-dob", "paper-proposed")  # built-in: their components are
# named by role (operator, plant, wall, controller, dob, zoh), so the figures read them so
BC_GRID = np.linspace(0.0, 10.0, 11)
BAND = Weight.parse("band:12-25")  # the paper's operator band
SINE_OMEGAS = [1.0, 3.0, 10.0, 15.0, 17.4, 20.0, 30.0, 100.0, 300.0]


def _db_mismatch(p: LoopParams) -> float:
    """Mean squared dB mismatch of |Yt| and |Yv| over 1-100 rad/s, 2000 log-spaced points."""
    return db_mismatch(p, (1.0, 100.0), points=2000)


def _paper(values: dict[str, bool | float]) -> Changes:
    return Changes(values, origin="reproduce")


def _step_errors(bc: float) -> tuple[float, float]:
    """Eq. 11 on the experiment's own input, the 2 N step, co-simulated with the load removed:
    the velocity error, and the position ISE against the wall's own response."""
    changes = _paper({"controller.Bc": bc, "plant.load": 0.0})
    y, _ = simulate_to_arrays(prepare("paper-proposed", changes=changes))
    p = loop_params("paper-proposed", changes)
    return (index_time_domain(p, y["operator.F"], y["plant.v"]),
            position_error(p, y["operator.F"], y["plant.x"]))


def _peak(p: LoopParams) -> tuple[float, float]:
    w = np.geomspace(1.0, 1000.0, 20000)
    y = np.abs(sampled_data_admittance(p, w))
    i = int(np.argmax(y))
    return float(w[i]), float(y[i])


def reproduce(out: Path) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    recs = {}
    for scheme in each("Figs. 10, 11, 13: the three schemes' runs", SCHEMES):
        kept = ArrayRecorder()
        simulate(prepare(scheme), [McapRecorder(out / f"{scheme}.mcap"), kept],
                 pool=process_pool())
        time_ns = np.asarray(kept.time_ns, dtype=np.int64)
        recs[scheme] = Recording(time_ns / 1e9, kept.arrays(), time_ns=time_ns)
    response_figure(recs["paper-typical"], "Fig. 10: typical scheme (wall only)",
                    out / "fig10_typical_response.png")
    response_figure(recs["paper-dob"], "Fig. 11: wall + disturbance observer",
                    out / "fig11_dob_response.png")
    response_figure(recs["paper-proposed"], "Fig. 13: proposed (wall + DOB + Bc = 3)",
                    out / "fig13_proposed_response.png")
    params = {s: loop_params(s) for s in ("paper-typical", "paper-proposed")}
    with stage("Figs. 9, 14"):
        measured = {s: measure_admittance(s, SINE_OMEGAS) for s in params}
    admittance_figure(params["paper-typical"], SINE_OMEGAS, measured["paper-typical"],
                      "Fig. 9: admittance, typical scheme", out / "fig9_admittance_typical.png")
    admittance_figure(params["paper-proposed"], SINE_OMEGAS, measured["paper-proposed"],
                      "Fig. 14: admittance, proposed scheme",
                      out / "fig14_admittance_proposed.png")
    p = params["paper-proposed"]
    with stage("Fig. 12"):
        curves = _j_curves(p)
    minima = _j_minima(curves, p)
    j_figure(_j_panels(curves, minima), BC_GRID, bc_passive(p), out / "fig12_index.png")
    report = out / "report.md"
    with stage("the report's questions"):
        questions = [*readings_section(curves, minima, BC_GRID), *zwidth_section(out),
                     *dob_passivity_section()]
        report.write_text(_report(recs, params, measured, curves, minima,
                                  passivity_section() + "\n" + "\n".join(questions))
                          + "\n" + open_questions_section(recs) + "\n" + beyond_section() + "\n"
                          + "\n".join(_files_section()) + "\n")  # the files at the end
    return report


def _j_curves(p: LoopParams) -> dict[str, np.ndarray]:
    at = lambda bc: replace(p, Bc=float(bc))  # noqa: E731
    step = np.array([_step_errors(float(bc)) for bc in each("the 2 N step at each Bc", BC_GRID)])
    curves = {
        "Eq. 12, Yv = s/(Bs+K), w1 60 Hz, continuous Yt":
            np.array([index_frequency_domain(at(bc)) for bc in BC_GRID]),
        "Eq. 12, same, exact sampled-data Yt":
            np.array([index_frequency_domain(at(bc), model="sampled") for bc in BC_GRID]),
        "Eq. 12, w1 40 Hz": np.array([index_frequency_domain(at(bc), weight_hz=40.0)
                                      for bc in BC_GRID]),
        "Eq. 12, w1 80 Hz": np.array([index_frequency_domain(at(bc), weight_hz=80.0)
                                      for bc in BC_GRID]),
        "Eq. 12, Yv = s/(Bc s+Kc) as printed": np.array(
            [index_frequency_domain(at(bc), reading="paper") for bc in BC_GRID]),
        "Eq. 11 co-simulated, w1 impulse input": np.array(
            [cosim_index("paper-proposed", _paper({"controller.Bc": float(bc)}), "wall",
                         Weight())[0] for bc in each("Eq. 11 co-simulated at each Bc", BC_GRID)]),
        "Eq. 11 co-simulated, the 2 N step": step[:, 0],
        "position ISE of the 2 N step, co-simulated": step[:, 1],
        "dB mismatch |Yt| vs |Yv|, 1-100 rad/s": np.array([_db_mismatch(at(bc))
                                                           for bc in BC_GRID]),
        "Eq. 12, w1 the band 12-25 Hz, continuous Yt": np.array(
            [index_frequency_domain(at(bc), weight=BAND) for bc in BC_GRID]),
        "Eq. 12, w1 the band 12-25 Hz, exact sampled-data Yt": np.array(
            [index_frequency_domain(at(bc), weight=BAND, model="sampled") for bc in BC_GRID]),
    }
    variants: dict[str, dict[str, Any]] = {
        "Eq. 12 sampled, T = 0.5 ms": dict(T=5e-4),
        "Eq. 12 sampled, T = 2 ms": dict(T=2e-3),
        "Eq. 12 sampled, DOB Q at 10 Hz": dict(cutoff=10.0),
        "Eq. 12 sampled, DOB Q at 100 Hz": dict(cutoff=100.0),
        "Eq. 12 sampled, backward-difference velocities": dict(wall_bd=True, controller_bd=True,
                                                               dob_bd=True),
    }
    for label, change in variants.items():
        curves[label] = np.array([index_frequency_domain(replace(at(bc), **change),
                                                         model="sampled") for bc in BC_GRID])
    return curves


# Fig. 12's panels: the readings of J in groups, each curve by its key in _j_curves and its
# name in the panel's legend. Every curve is in a panel (checked by _j_panels).
J_PANELS: tuple[tuple[str, dict[str, str]], ...] = (
    ("Eq. 12 as written, Yv = s/(Bs+K), and Eq. 11 on the weight's impulse response", {
        "Eq. 12, Yv = s/(Bs+K), w1 60 Hz, continuous Yt": "Eq. 12, w1 60 Hz, continuous Yt",
        "Eq. 12, same, exact sampled-data Yt": "Eq. 12, w1 60 Hz, exact sampled-data Yt",
        "Eq. 12, w1 40 Hz": "Eq. 12, w1 40 Hz, continuous Yt",
        "Eq. 12, w1 80 Hz": "Eq. 12, w1 80 Hz, continuous Yt",
        "Eq. 11 co-simulated, w1 impulse input": "Eq. 11 co-simulated, w1's impulse as input"}),
    ("Eq. 12 with the exact sampled-data Yt (w1 60 Hz): sample time, DOB's Q, velocity", {
        "Eq. 12, same, exact sampled-data Yt": "the paper's: T = 1 ms, Q at 30 Hz, sampled v",
        "Eq. 12 sampled, T = 0.5 ms": "T = 0.5 ms",
        "Eq. 12 sampled, T = 2 ms": "T = 2 ms",
        "Eq. 12 sampled, DOB Q at 10 Hz": "DOB Q at 10 Hz",
        "Eq. 12 sampled, DOB Q at 100 Hz": "DOB Q at 100 Hz",
        "Eq. 12 sampled, backward-difference velocities": "backward-difference velocities"}),
    ("Eq. 12 with Yv = s/(Bc s+Kc), as printed (w1 60 Hz, continuous Yt)", {
        "Eq. 12, Yv = s/(Bc s+Kc) as printed": "Eq. 12, Yv = s/(Bc s+Kc)"}),
    ("Readings that weigh the operator's band, the resonance and the low frequencies", {
        "Eq. 12, w1 the band 12-25 Hz, continuous Yt":
            "Eq. 12, w1 = 1 over 12-25 Hz, continuous Yt",
        "Eq. 12, w1 the band 12-25 Hz, exact sampled-data Yt":
            "Eq. 12, w1 = 1 over 12-25 Hz, exact sampled-data Yt",
        "dB mismatch |Yt| vs |Yv|, 1-100 rad/s":
            "mean squared dB mismatch of |Yt| and |Yv|, 1-100 rad/s",
        "Eq. 11 co-simulated, the 2 N step": "Eq. 11 co-simulated, velocity error of the 2 N step",
        "position ISE of the 2 N step, co-simulated":
            "co-simulated, position ISE of the 2 N step against the wall's x_v"}),
)


def _j_minima(curves: dict[str, np.ndarray],
              p: LoopParams) -> dict[str, tuple[float, float, str] | None]:
    """Where each curve is least over the grid: (Bc, J, "end" | "grid" | "interior"), None where
    it is nowhere finite. The dB mismatch's interior minimum is located by scipy's bounded scalar
    minimizer between the grid's neighbours (the other curves have no cheap function of Bc)."""
    from scipy.optimize import minimize_scalar

    refine = {"dB mismatch |Yt| vs |Yv|, 1-100 rad/s":
              lambda bc: _db_mismatch(replace(p, Bc=float(bc)))}
    minima: dict[str, tuple[float, float, str] | None] = {}
    for label, values in curves.items():
        if not np.isfinite(values).any():
            minima[label] = None
            continue
        i = int(np.nanargmin(np.where(np.isfinite(values), values, np.nan)))
        if not 0 < i < len(BC_GRID) - 1:
            minima[label] = (float(BC_GRID[i]), float(values[i]), "end")
        elif label not in refine:
            minima[label] = (float(BC_GRID[i]), float(values[i]), "grid")
        else:
            best = minimize_scalar(refine[label], bounds=(BC_GRID[i - 1], BC_GRID[i + 1]),
                                   method="bounded", options={"xatol": 1e-3})
            minima[label] = (float(best.x), float(best.fun), "interior")
    return minima


def _argmin_text(minimum: tuple[float, float, str] | None) -> str:
    if minimum is None:
        return "undefined"
    bc, _, kind = minimum
    return {"end": f"Bc = {bc:g} (at the end of the range)",
            "grid": f"Bc = {bc:g} (interior minimum, grid)",
            "interior": f"Bc = {bc:.3f} (interior minimum)"}[kind]


def _j_panels(curves: dict[str, np.ndarray],
              minima: dict[str, tuple[float, float, str] | None]) -> list[tuple[str, list[JCurve]]]:
    missing = set(curves) - {key for _, names in J_PANELS for key in names}
    if missing:
        raise ValueError(f"Fig. 12 has no panel for {sorted(missing)}")
    panels = []
    for title, names in J_PANELS:
        drawn = []
        for key, name in names.items():
            minimum = minima[key]
            if minimum is not None:
                drawn.append(JCurve(name, curves[key], (minimum[0], minimum[1])))
        panels.append((title, drawn))
    return panels


def _peak_remains(p: LoopParams) -> str:
    """Fig. 14 against the paper's "the peak has disappeared"."""
    w, height = _peak(p)
    yv = float(np.abs(virtual_admittance(p, np.array([w]))[0]))
    return (f"The paper says that with the controller the peak has disappeared (Fig. 14). "
            f"With Bc = {p.Bc:g} the exact sampled-data |Yt| still peaks at {w:.1f} rad/s, "
            f"{height / yv:.2f} times |Yv| there: lower than without the controller, but a "
            f"peak; the stepped sines measured through the FMUs show it too.")


def _report(recs, params, measured, curves, minima, passivity: str) -> str:
    lines = ["# hapticfmu reproduce: the paper's figures, and what the formulas give", ""]
    lines += ["Paper: Kim, Eom, Suh, Yi, *A Transparency-optimized Control for a 6-DOF "
              "parallel-structured Haptic Device*. Experiment: m = 0.6576 kg, b = 1.566 N s/m, "
              "K = 200 N/m, B = 1 N s/m, 2 N step in +x, T = 1 ms; our load = -0.5 N stands for "
              "gravity.", ""]
    lines += _responses_section(recs)
    lines += _admittance_section(params, measured)
    lines += _index_section(params, curves, minima, passivity)
    return "\n".join(lines) + "\n"


def _responses_section(recs) -> list[str]:
    """Figs. 10, 11 and 13: the step responses through the FMUs."""
    lines: list[str] = []
    lines += ["## Responses (Figs. 10, 11, 13) — co-simulated through the FMUs", ""]
    paper = {"paper-typical": "1.5", "paper-dob": "2.0", "paper-proposed": "2.0"}
    rows = []
    for scheme, rec in recs.items():
        x = rec["plant.x"]
        rows.append([scheme, f"{-rec['wall.F'][-1]:.4f}", paper[scheme], f"{x.max() * 1e3:.3f}",
                     f"{x[-1] * 1e3:.3f}", f"{(x.max() - x[-1]) / x[-1]:.1%}"])
    lines += markdown_table(["scheme", "wall force at 5 s [N]", "paper", "peak x [mm]",
                             "final x [mm]", "overshoot"], rows)
    lines += ["", "The DOB removes the gravity load (1.5 N becomes 2.0 N, as the paper reports); "
              "Bc = 3 damps the oscillation but does not remove it.", "",
              *_figures("fig10_typical_response.png", "fig11_dob_response.png",
                        "fig13_proposed_response.png")]
    return lines


def _admittance_section(params, measured) -> list[str]:
    """Figs. 9 and 14: the resonance peaks and the co-simulation against the exact Yt."""
    lines: list[str] = []
    lines += ["## Admittance (Figs. 9, 14)", ""]
    rows = []
    for scheme, p in params.items():
        w, h = _peak(p)
        exact = sampled_data_admittance(p, np.array(SINE_OMEGAS))
        mag = np.max(np.abs(np.abs(measured[scheme]) / np.abs(exact) - 1))
        ph = np.max(np.abs(np.degrees(np.angle(measured[scheme] / exact))))
        rows.append([scheme, f"{w:.2f} rad/s", f"{h:.4f}",
                     f"max {mag:.1e} in magnitude, {ph:.1e} deg in phase"])
    lines += markdown_table(["scheme", "resonance peak", "height |Yt| [m/(N s)]",
                             "co-simulation vs exact Yt"], rows)
    lines += ["", "The paper reports the typical scheme's peak 'around 10 rad/s'. With its own "
              "numbers the peak is at sqrt(K/m) = 17.4 rad/s (damping ratio "
              f"{(1.566 + 1.0) / (2 * math.sqrt(200 * 0.6576)):.3f}); we report what the formula "
              "gives. With Bc = 3 the peak stays at the same frequency, lower.", "",
              _peak_remains(params["paper-proposed"]), "",
              *_figures("fig9_admittance_typical.png", "fig14_admittance_proposed.png")]
    return lines


def _index_section(params, curves, minima, passivity: str) -> list[str]:
    """Fig. 12: the index J against Bc, its minima, and passivity."""
    lines: list[str] = []
    lines += ["## The index J and Bc (Fig. 12)", "", *_figures("fig12_index.png")]
    lines += markdown_table(
        ["reading", "J at Bc = 0", "J at Bc = 3", "J at Bc = 10", "minimum over Bc in 0..10"],
        [[label, f"{values[0]:.6g}", f"{values[3]:.6g}", f"{values[-1]:.6g}",
          _argmin_text(minima[label])] for label, values in curves.items()])
    p = params["paper-proposed"]
    interior = [label for label, m in minima.items() if m is not None and m[2] != "end"]
    at_end = [label for label, m in minima.items() if m is not None and m[2] == "end"]
    lines += ["", "The paper says Bc = 3 N s/m minimizes J. Under the literal Eq. 12 with its "
              "numbers (Yv = s/(Bs + K), w1 a first-order low-pass anywhere in 40-80 Hz) J falls "
              "monotonically and by well under 1 % over 0..10: there is no interior minimum, "
              "because J is dominated by frequencies above the resonance where Yv tends to 1/B "
              "and Yt to zero, which Bc barely changes. The co-simulated Eq. 11 on the weight's "
              "impulse response behaves the same, and equals Eq. 12 on that input (Parseval, "
              "tested to 1 %). Taking Yv = s/(Bc s + Kc) as printed makes J depend on Bc through "
              "Yv itself. The sample rate and backward-difference velocities change the level "
              "of J but not its shape; the DOB's Q changes nothing at all, since with a nominal "
              "model equal to the plant it estimates the zero disturbance of the linear loop "
              "exactly (rows above). The readings that weigh the resonance or the low "
              "frequencies, where a step's error lies, can have an interior minimum (below). "
              "We did not tune any reading towards Bc = 3.", "",
              "Interior minimum over Bc in 0..10:", "",
              *(f"- {label}" for label in interior or ["none"]), "",
              "At an end of the range:", "", *(f"- {label}" for label in at_end or ["none"]), "",
              passivity_of_bc(p), "", passivity, ""]
    return lines


def _files_section() -> list[str]:
    """What reproduce wrote."""
    lines: list[str] = []
    lines += ["## Files", ""]
    lines += [f"- `{name}`" for name in (
        "fig9_admittance_typical.png", "fig10_typical_response.png", "fig11_dob_response.png",
        "fig12_index.png", "fig13_proposed_response.png", "fig14_admittance_proposed.png",
        "zwidth.png",
        *(f"{s}.mcap" for s in SCHEMES))]
    return lines


def _figures(*names: str) -> list[str]:
    """The figures, embedded where the text discusses them."""
    return [*(f"![{name}]({name})" for name in names), ""]
