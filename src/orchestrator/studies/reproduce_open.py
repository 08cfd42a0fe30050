"""The report's sections on what the paper leaves open: virtual coupling as a fourth scheme,
the human hand on the handle, and an encoder's quantization with Coulomb friction."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from hapticfmu.analysis import LoopParams, index_frequency_domain, sampled_data_admittance
from hapticfmu.analysis.coupling import coupling_margin
from hapticfmu.analysis.hand import hand_index
from hapticfmu.analysis.passivity import colgate_schenkel_margin
from hapticfmu.analysis.quantization import abbott_okamura_bound
from hapticfmu.analysis.stability import pole_boundary

from ..core.master import simulate_to_arrays
from ..runner import prepare
from .measure import loop_params
from .quantization import hunting_test
from .report_text import markdown_table

SCHEMES = ("paper-typical", "paper-dob", "paper-proposed", "paper-coupling")
FRICTION = ["plant.f_coulomb=0.05", "plant.resolution=1e-4"]


def _peak(p: LoopParams) -> tuple[float, float]:
    w = np.geomspace(1.0, 1000.0, 4000)
    y = np.abs(sampled_data_admittance(p, w))
    i = int(np.argmax(y))
    return float(w[i]), float(y[i] * math.hypot(p.B * w[i], p.K) / w[i])  # |Yt| / |Yv|


def _passive(p: LoopParams) -> str:
    if p.coupling is not None:
        return f"{coupling_margin(p, False):+.3f} (the coupling's)"
    return f"{colgate_schenkel_margin(p, False):+.3f}"


Runs = Mapping[str, Mapping[str, np.ndarray]]  # a scheme's run as it is: "comp.var" -> values


def schemes_section(runs: Runs | None = None) -> list[str]:
    """The four schemes side by side; ``runs`` has those already run as they are."""
    rows = []
    for scheme in SCHEMES:
        p = loop_params(scheme)
        y = runs[scheme] if runs and scheme in runs else simulate_to_arrays(prepare(scheme))[0]
        w, ratio = _peak(p)
        rows.append([scheme, f"{-y['wall.F'][-1]:.3f}", f"{y['plant.x'][-1] * 1e3:.3f}",
                     f"{index_frequency_domain(p, model='sampled'):.3e}", f"{w:.1f}",
                     f"{ratio:.2f}", f"{pole_boundary(p, K_high=1e6):.0f}", _passive(p)])
    lines = ["## Virtual coupling: a fourth scheme", "",
             "Adams & Hannaford's coupling (K_vc = 1000 N/m, B_vc = 1 N s/m, a 50 g virtual "
             "tool) between the device and the wall, with the DOB on and Bc = 0. J is Eq. 12 "
             "on the exact sampled-data Yt (wall reading, 60 Hz weight); the peak is |Yt|/|Yv| "
             "at the largest |Yt| over 1-1000 rad/s; the Z-width is the stiffness at which the "
             "exact loop turns unstable (B = 1); the margin is Colgate & Schenkel's for the "
             "sampled velocity [N s/m], the coupling's alone for the coupled scheme.", ""]
    lines += markdown_table(["scheme", "wall force at 5 s [N]", "final x [mm]", "J (Eq. 12)",
                             "peak at [rad/s]", "peak |Yt|/|Yv|", "Z-width K [N/m]",
                             "passivity margin"], rows)
    lines += ["", "The coupling keeps the device side passive with any passive environment "
              "behind it (its own margin b - K_vc T/2 > 0), and the operator feels the wall "
              "and the coupling in series "
              "(x = 2 N (1/K + 1/K_vc) = 12 mm, not 10 mm). The Z-width does not grow: the wall "
              "acts on the virtual tool once a sample, as a separate FMU, so the limit moves to "
              "the virtual side, near 2 (B_vc + B)/T, where the tool and wall go unstable on "
              "their own. Adams & Hannaford's guarantee assumes a discrete-time passive "
              "environment, which an explicitly sampled spring is not past that bound.", ""]
    return lines


def hand_section() -> list[str]:
    p = loop_params("paper-hand")
    hand = p.hand
    assert hand is not None
    y, _ = simulate_to_arrays(prepare("paper-hand"))
    expected = 2.0 / (p.K + hand.k_a * (1.0 + p.K / hand.k_g))
    rows = []
    for Bc in (0.0, 3.0, 10.0):
        bare = replace(p, Bc=Bc, hand=None)
        rows.append([f"{Bc:g}", f"{pole_boundary(bare):.0f}",
                     f"{pole_boundary(replace(p, Bc=Bc), K_high=1e6):.0f}",
                     f"{index_frequency_domain(bare, model='sampled'):.4g}",
                     f"{hand_index(replace(p, Bc=Bc)):.4g}"])
    lines = ["## The human hand", "",
             f"A hand of {hand.m_h:g} kg holds the handle through a grasp of {hand.k_g:g} N/m and "
             f"{hand.b_g:g} N s/m, its arm {hand.k_a:g} N/m and {hand.b_a:g} N s/m "
             "(representative values, see docs/fmus.md), pushing with an intended 2 N step "
             f"(`paper-hand`, the proposed scheme). It settles at x = {y['plant.x'][-1] * 1e3:.4f} "
             f"mm through the FMUs, against {expected * 1e3:.4f} mm where the wall, grasp and arm "
             "springs balance. The paper assumes the passive operator does not affect the "
             "stability; the exact loop with the hand says it widens it:", ""]
    lines += markdown_table(["Bc [N s/m]", "Z-width K, ideal force source [N/m]",
                             "Z-width K, with the hand [N/m]", "J (Eq. 12), ideal force source",
                             "J as the hand feels it"], rows)
    lines += ["", "J as the hand feels it compares v/F* of the exact loop with the hand with "
              "that of the same hand holding the ideal wall Yv (60 Hz weight, up to Nyquist). "
              "Like Eq. 12 on the wall reading it falls all the way to Bc = 10: with the hand "
              "too, no interior optimum near Bc = 3 comes out.", ""]
    return lines


def quantization_section() -> list[str]:
    p = loop_params("paper-typical")
    bound = abbott_okamura_bound(p.b, p.T, 0.05, 1e-4)
    rows = []
    for factor in (0.9, 1.1, 2.0):
        r = hunting_test("paper-typical", factor * bound, FRICTION)
        rows.append([f"{r.K:.0f}", f"{r.push:.4f}", "rests" if r.rests else "hunts",
                     f"{r.moving_fraction:.0%}", f"{r.peak_to_peak:.2e}"])
    lines = ["## Quantization and Coulomb friction", "",
             "An encoder of 0.1 mm and 0.05 N of Coulomb friction: Abbott & Okamura's bound "
             f"K <= min(2b/T, 2 f_c/Delta) = min({2 * p.b / p.T:.0f}, {2 * 0.05 / 1e-4:.0f}) = "
             f"{bound:.0f} N/m. Through the FMUs the operator pushes the handle into a spring "
             "wall (B = 0) with a force halfway between two counts, the case friction finds "
             "hardest to hold:", ""]
    lines += markdown_table(["K [N/m]", "push [N]", "last second", "moving", "x peak-to-peak [m]"],
                            rows)
    lines += ["", "Below the bound friction holds the handle at a count; past it neither count "
              "can be held and the handle hunts across the boundary for as long as the push "
              "lasts (a limit cycle).", ""]
    return lines


def open_questions_section(runs: Runs | None = None) -> str:
    return "\n".join([*schemes_section(runs), *hand_section(), *quantization_section()])
