"""The Z-width as haptics papers draw it (Colgate & Brown): over the wall damping B from 0 to
where large damping alone turns the loop unstable (``damping_edge``, about 2m/T), the exact
pole boundary K_max(B) and, beside it, the region where Colgate & Schenkel's condition holds
for the wall's own velocity estimate, with the DAC's delay and any velocity filter.

The condition's margin is affine in (K, B) at each frequency, so its region is convex: along B
it is one interval, and the curve stops once the region has closed. Where the condition holds
but the loop is not stable (the sampled velocity near the damping edge: the condition is the
frequency form, met by sinusoidal motions) the display is not passive: the region drawn is
the condition's, clipped to the stable one, and ``condition_K`` keeps it unclipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.bisection import narrow
from hapticfmu.analysis.passivity import passivity_boundary
from hapticfmu.analysis.stability import damping_edge, pole_boundary


@dataclass(frozen=True)
class ZPoint:
    B: float  # [N s/m]
    pole_K: float  # [N/m] stable below it
    condition_K: float  # [N/m] Colgate & Schenkel's condition holds below it (0: nowhere)

    @property
    def passive_K(self) -> float:
        """Passive below it: the condition's bound where the loop is also stable."""
        return min(self.condition_K, self.pole_K)


@dataclass(frozen=True)
class ZWidth:
    loop: LoopParams
    edge_B: float  # [N s/m] above it no K > 0 is stable
    points: list[ZPoint]
    # [N s/m] the largest B with a passive K > 0, exact (bisection between grid points);
    # 0: passive nowhere on the grid
    closure_B: float = 0.0

    @property
    def velocity(self) -> str:
        """The wall's velocity estimate, its filter and the delay, in words."""
        p = self.loop
        words = "backward difference" if p.wall_bd else "sampled velocity"
        if p.wall_fc > 0.0:
            words += f", low-passed at {p.wall_fc:g} Hz"
        return words + (f", delay {p.delay}" if p.delay else "")


def zwidth(p: LoopParams, points: int = 40) -> ZWidth:
    """The Z-width of loop ``p`` over B in [0, its damping edge].

    Parameters
    ----------
    p : LoopParams
        The loop; its ``K`` and ``B`` are the map's axes.
    points : int
        Values of B: 0, then log-spaced from 0.1 N s/m to the edge, and 0.9, 0.99 and 0.999
        of the edge (where the sampled velocity's boundary falls off a cliff).

    Returns
    -------
    ZWidth
        The edge and, at each B, the pole boundary and the passivity condition's bound.
    """
    edge = damping_edge(p)
    top = edge if math.isfinite(edge) else 1e4
    near = [f * top for f in (0.9, 0.99, 0.999)]
    Bs = sorted({0.0, *np.geomspace(min(0.1, top / 10), top, points - 1), *near})
    rows, opened, closed = [], False, False
    for B in Bs:
        q = replace(p, B=float(B))
        condition = 0.0 if closed else passivity_boundary(q, p.wall_bd)
        opened = opened or condition > 0.0
        closed = opened and condition == 0.0  # convex: once closed it stays closed
        rows.append(ZPoint(float(B), pole_boundary(q) if B < edge else 0.0, condition))
    return ZWidth(p, edge, rows, passive_closure(p, rows, edge))


def passive_closure(p: LoopParams, rows: list[ZPoint], edge: float) -> float:
    """The largest B [N s/m] with a passive K > 0: between the grid's last passive B and the
    next by bisection to 1e-9 relative (the region is one interval along B: convex)."""
    passive = [k for k, r in enumerate(rows) if r.passive_K > 0.0]
    if not passive:
        return 0.0
    last = passive[-1]
    if last == len(rows) - 1:
        return rows[last].B

    def holds(B: float) -> bool:
        q = replace(p, B=B)
        return B < edge and min(passivity_boundary(q, p.wall_bd), pole_boundary(q)) > 0.0

    low, high = narrow(holds, rows[last].B, rows[last + 1].B, rtol=1e-9)
    return 0.5 * (low + high)


def draw_zwidth(ax, curves: list[ZWidth], co_simulated=()) -> None:
    """Each curve's pole boundary (solid) and passive region (shaded, dashed edge) on ``ax``,
    B on a symmetric-log axis (linear below 1 N s/m) and K on a log axis; ``co_simulated``
    (B, K, stable) points from the FMUs are marked."""
    for k, z in enumerate(curves):
        B = [r.B for r in z.points]
        colour = f"C{k}"
        ax.plot(B, [max(r.pole_K, 1.0) for r in z.points], "-", color=colour,
                label=f"stable below: {z.velocity} (edge B = {z.edge_B:.1f})")
        passive = [max(r.passive_K, 1.0) for r in z.points]
        ax.fill_between(B, 1.0, passive, color=colour, alpha=0.12, linewidth=0)
        ax.plot(B, passive, "--", color=colour, label=f"passive below: {z.velocity}")
    for B, K, stable in co_simulated:
        ax.plot([B], [K], "g^" if stable else "rv", markersize=5)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_yscale("log")
    ax.set_ylim(bottom=100.0)
    ax.set_xlabel("wall damping B [N s/m]")
    ax.set_ylabel("wall stiffness K [N/m]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="x-small")
