"""The Z-width of Colgate & Brown as a stability map: for each wall damping B, the stiffness K
where the co-simulated loop turns unstable, against the exact discrete-pole boundary and the
passivity condition of Colgate & Schenkel for the wall's own velocity estimate (the backward
difference: b > K T / 2 + |B|; the sampled velocity: K < 2 b / T, whatever B)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.passivity import passivity_boundary
from hapticfmu.analysis.stability import pole_boundary

from ..core.changes import as_changes
from ..core.roles import Role, component
from ..runner import prepare
from .progress import task
from .sweep import Point, SweepJob, first_error, run_sweep
from .zwidth import ZWidth, draw_zwidth


@dataclass(frozen=True)
class Boundary:
    B: float
    cosim_stable_K: float  # largest grid K below the first unstable one (nan: none stable)
    cosim_unstable_K: float  # first grid K whose co-simulation is unstable (nan: none)
    pole_K: float  # where the sampled loop's spectral radius reaches 1
    passivity_K: float  # passive below it, for the wall's velocity estimate (0: never)


def stability_map(scenario: str, base: LoopParams, Ks: Sequence[float], Bs: Sequence[float],
                  *, assignments: Sequence[str] = (), stop_time: float = 2.0,
                  jobs: int = 1) -> list[Boundary]:
    """The co-simulated stability of every (K, B) of the grid against the pole boundary.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario file or built-in name; its wall is found by role.
    base : LoopParams
        The loop whose pole boundary and passivity bound are drawn (``measure.loop_params``).
    Ks, Bs : sequence of float
        The wall stiffnesses [N/m] and dampings [N s/m] co-simulated.
    assignments : sequence of str
        ``--set`` changes to the scenario under the grid's.
    stop_time : float
        Each run's length [s].
    jobs : int
        Points at a time (see ``sweep.run_sweep``).

    Returns
    -------
    list of Boundary
        For each B: the co-simulated stable and unstable K either side of the boundary, the
        exact pole boundary and the passivity bound.
    """
    wall = component(prepare(scenario, changes=as_changes(assignments)), Role.WALL,
                     "stability")

    def point(K: float, B: float) -> Point:
        return Point((f"{wall}.K={K!r}", f"{wall}.B={B!r}"))

    points = [point(K, B) for B in Bs for K in Ks]
    advance = task(f"{scenario}: Z-width map, co-simulations", len(points))
    swept = run_sweep(SweepJob(scenario, tuple(assignments), stop_time), points, jobs=jobs,
                      on_done=lambda _: advance())
    failed = first_error(swept)
    if failed:
        raise failed  # a point that did not run is neither stable nor unstable
    results = {r.point: r for r in swept}
    boundaries = []
    for B in Bs:
        stable = [results[point(K, B)].metrics["stable"] > 0.5 for K in Ks]
        first = next((i for i, ok in enumerate(stable) if not ok), None)
        boundaries.append(Boundary(
            B=B,
            cosim_stable_K=float(Ks[first - 1]) if first not in (None, 0) else
            (float(Ks[-1]) if first is None else math.nan),
            cosim_unstable_K=float(Ks[first]) if first is not None else math.nan,
            pole_K=pole_boundary(replace(base, B=B)),
            # the wall's law on the device: not what a device behind a coupling feels
            passivity_K=(passivity_boundary(replace(base, B=B), base.wall_bd)
                         if base.coupling is None else math.nan),
        ))
    return boundaries


def plot_map(boundaries: Sequence[Boundary], out, title: str = "",
             backward_difference: bool = False, zwidth: ZWidth | None = None) -> None:
    """Draw the map as a PNG at ``out``; the passivity line is labelled with the velocity
    estimate it is for (``backward_difference``, the wall's). With ``zwidth``, a second panel
    draws the Z-width over B up to the damping edge, the map's co-simulated points on it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    B = [b.B for b in boundaries]
    fig, axes = plt.subplots(1, 2 if zwidth else 1, figsize=(14 if zwidth else 7, 4.5),
                             squeeze=False)
    ax = axes[0, 0]
    ax.plot(B, [b.pole_K for b in boundaries], "k-", label="exact discrete poles")
    ax.plot(B, [b.cosim_unstable_K for b in boundaries], "rv", label="co-simulation: unstable")
    ax.plot(B, [b.cosim_stable_K for b in boundaries], "g^", label="co-simulation: stable")
    ax.plot(B, [max(b.passivity_K, 0.0) for b in boundaries], "b--",
            label="passive below (Colgate & Schenkel): " + (
                "b > KT/2 + |B|, backward-difference velocity" if backward_difference
                else "K < 2b/T, sampled velocity"))
    ax.set_xlabel("wall damping B [N s/m]")
    ax.set_ylabel("wall stiffness K [N/m]")
    ax.set_title(title or "Z-width: stability boundary of the virtual wall")
    ax.grid(True, alpha=0.3)
    ax.legend()
    if zwidth:
        marks = [(b.B, K, ok) for b in boundaries for K, ok in
                 ((b.cosim_stable_K, True), (b.cosim_unstable_K, False)) if math.isfinite(K)]
        draw_zwidth(axes[0, 1], [zwidth], marks)
        axes[0, 1].set_title(f"over B up to the damping edge {zwidth.edge_B:.1f} N s/m "
                             f"(2m/T = {2 * zwidth.loop.m / zwidth.loop.T:.1f})")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
