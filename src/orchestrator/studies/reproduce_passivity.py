"""The report's passivity sections: Colgate & Schenkel against the energy test through the
FMUs, which Bc are passive for each velocity, and what velocity filtering and computation delay
change."""

from __future__ import annotations

import math
from dataclasses import replace

from hapticfmu.analysis import LoopParams

from ..core.changes import Changes
from .measure import loop_params
from .report_text import markdown_table


def _paper(values: dict[str, bool | float]) -> Changes:
    return Changes(values, origin="reproduce")


PASSIVITY_OMEGAS = [2 * math.pi / (n * 1e-3) for n in (600, 20, 6, 3, 2.5)]


def passivity_section() -> str:
    from hapticfmu.analysis.passivity import (
        colgate_schenkel,
        colgate_schenkel_margin,
        passivity_margin,
    )

    from .passivity import energy_test

    lines = ["## Passivity", "",
             "The energy test moves the handle through the FMUs (x = 1 mm sin(w t), 20 cycles at "
             "w = " + ", ".join(f"{w:.0f}" for w in PASSIVITY_OMEGAS) + " rad/s, the DOB off) and "
             "measures the energy the hand puts in per cycle; negative means the display is "
             "active. It is compared with Colgate & Schenkel's condition for the sampled loop "
             "(frequency form, margin in N s/m), which for a backward-difference velocity is the "
             "classic b > KT/2 + |B + Bc| and for the sampled velocity K < 2b/T.", ""]
    rows = []
    for scheme, bc in (("paper-typical", 0.0), ("paper-proposed", 3.0)):
        p = loop_params(scheme, _paper({"controller.Bc": bc}))
        for filtered in (False, True):
            extra = _paper({"wall.velocity_from_position": True,
                            "controller.velocity_from_position": True} if filtered else {})
            energy = min(r.energy_per_cycle for r in energy_test(scheme, PASSIVITY_OMEGAS, extra))
            margin = colgate_schenkel_margin(p, filtered)
            test_passive, condition_passive = energy >= 0, margin >= 0
            condition = ("b > KT/2 + |B + Bc|" if colgate_schenkel(p) else
                         "b < KT/2 + |B + Bc|") if filtered else (
                "K < 2b/T" if p.K < 2 * p.b / p.T else "K > 2b/T")
            rows.append([scheme, "backward difference" if filtered else "sampled v",
                         f"{'passive' if margin >= 0 else 'not passive'}: {condition}",
                         f"{margin:.3f}",
                         f"{energy:.3e}", "passive" if test_passive else "active",
                         "yes" if test_passive == condition_passive else "NO"])
    lines += markdown_table(["scheme", "velocity", "Colgate & Schenkel, for that velocity",
                             "C&S margin [N s/m]",
                             "min energy per cycle [J]", "energy test", "agree"], rows)
    lines += ["", "The sinusoidal energy balance is weaker than Colgate & Schenkel's condition "
              f"(e.g. typical, backward difference: {passivity_margin(LoopParams(), True):.3f} vs "
              f"{colgate_schenkel_margin(LoopParams(), True):.3f} N s/m): the condition covers "
              "every motion. With an encoder velocity the paper's Bc = 3 makes the display "
              "active; with the device's sampled velocity it stays passive.", ""]
    return "\n".join(lines + filter_and_delay_section())


def filter_and_delay_section() -> list[str]:
    """Velocity filtering and computation delay, which the paper leaves open (analysis only:
    both are checked against the FMUs in the tests)."""
    from hapticfmu.analysis.passivity import largest_passive_bc
    from hapticfmu.analysis.stability import pole_boundary

    cutoffs, periods = (0.0, 200.0, 100.0, 60.0), (5e-4, 1e-3, 2e-3)
    def encoder(T: float, fc: float) -> LoopParams:
        return LoopParams(T=T, wall_bd=True, controller_bd=True, wall_fc=fc, controller_fc=fc)

    rows = [[f"{T * 1e3:g}", *(f"{largest_passive_bc(encoder(T, fc), True):.3f}"
                                  for fc in cutoffs)] for T in periods]
    lines = ["## Velocity filtering and computation delay", "",
             "Is Bc = 3 passive with an encoder? Only with its velocity low-passed. The largest "
             "passive Bc (Colgate & Schenkel) for a backward-difference velocity low-passed at "
             "f_c in wall and controller (`velocity_cutoff`), by sample period:", ""]
    lines += markdown_table(["T [ms]", *(f"f_c = {fc:g} Hz" if fc else "no filter"
                                    for fc in cutoffs)], rows)
    delays = [[f"{B:g}", *(f"{pole_boundary(LoopParams(B=B, delay=d)):.0f}" for d in (0, 1, 2))]
              for B in (0.0, 1.0)]
    lines += ["", "A computation delay of d samples (`zoh.delay`) shrinks the Z-width to "
              "K_max ~ (b + B)/(T/2 + d T); the exact discrete-pole boundary [N/m]:", ""]
    lines += markdown_table(["B [N s/m]", "no delay", "1 sample", "2 samples"], delays)
    return lines + [""]


def bc_passive(p: LoopParams) -> float:
    """The classic passivity bound on Bc, for a backward-difference velocity:
    b > KT/2 + |B + Bc| (Bc >= 0)."""
    return p.b - p.K * p.T / 2 - abs(p.B)


def passivity_of_bc(p: LoopParams) -> str:
    """Which Bc keep the display passive, for each velocity estimate (Colgate & Schenkel)."""
    from hapticfmu.analysis.passivity import colgate_schenkel_margin

    sampled_every_bc = all(colgate_schenkel_margin(replace(p, Bc=bc), False) >= 0.0
                           for bc in (0.0, 3.0, 10.0, 100.0))
    return (f"Passivity (Colgate & Schenkel) depends on the velocity the wall and controller "
            f"use. With the backward difference of the encoder's position, b > KT/2 + |B + Bc| "
            f"(the controller's damping adding to the wall's) holds only for Bc < "
            f"{bc_passive(p):.3f} N s/m: the paper's Bc = 3 is outside it, and J minimized "
            f"subject to passivity sits at that bound. With the device's sampled velocity (our "
            f"default) the condition is K < 2b/T = {2 * p.b / p.T:.0f} N/m, "
            + ("whatever Bc: Bc = 3 is passive." if sampled_every_bc else
               "which this loop does not meet.")
            + " The energy test through the FMUs agrees (table below).")
