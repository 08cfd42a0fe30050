"""The figures of `hapticfmu reproduce` (see reproduce.py): responses, admittances and the
index J of Fig. 12. They draw the numbers they are given and compute none of their own."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hapticfmu.analysis import (
    LoopParams,
    continuous_admittance,
    sampled_data_admittance,
    virtual_admittance,
)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def response_figure(rec, title: str, path: Path) -> None:
    """Wall and operator force, and the handle's position, of one recorded run."""
    plt = _plt()
    fig, (ax_f, ax_x) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax_f.plot(rec.time, -rec["wall.F"], label="virtual wall force, -wall.F")
    ax_f.plot(rec.time, rec["operator.F"], "--", label="operator force F_h")
    ax_f.set_ylabel("force [N]")
    ax_f.legend()
    ax_f.grid(True, alpha=0.3)
    ax_f.set_title(title)
    ax_x.plot(rec.time, rec["plant.x"] * 1e3)
    ax_x.set_ylabel("position x [mm]")
    ax_x.set_xlabel("time [s]")
    ax_x.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def admittance_figure(p: LoopParams, omegas: Sequence[float], measured: np.ndarray, title: str,
                      path: Path) -> None:
    """Bode plot of the loop's admittances, magnitude in dB re 1 m/(N s) as haptics papers
    draw it, with the stepped-sine points measured at omegas."""
    plt = _plt()
    w = np.geomspace(0.5, 1000.0, 1500)
    yt = sampled_data_admittance(p, w)

    def db(y: np.ndarray) -> np.ndarray:
        return 20.0 * np.log10(np.abs(y))

    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax_m.semilogx(w, db(yt), label="Yt, exact sampled-data")
    ax_m.semilogx(w, db(continuous_admittance(p, w)), ":", label="Yt, Eq. 10 (continuous)")
    ax_m.semilogx(w, db(virtual_admittance(p, w)), "--", label="Yv = s/(Bs+K)")
    ax_m.semilogx(omegas, db(measured), "ko", mfc="none", label="co-simulation")
    ax_m.set_ylabel("|Y| [dB re 1 m/(N s)]")
    ax_m.set_title(title)
    ax_m.legend(fontsize="small")
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.semilogx(w, np.degrees(np.angle(yt)))
    ax_p.semilogx(omegas, np.degrees(np.angle(measured)), "ko", mfc="none")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_p.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass(frozen=True)
class JCurve:
    """One reading of J: its values on the Bc grid, and (Bc, J) where it is least."""

    label: str
    values: np.ndarray
    minimum: tuple[float, float]


# within a panel no two curves share colour, line style or marker; the markers shrink with
# the index, so curves that coincide stay visible as nested rings
_STYLES = [("-", "o"), ("--", "s"), ("-.", "^"), (":", "D"), ((0, (6, 2, 1, 2, 1, 2)), "v"),
           ((0, (1, 1)), "P")]


def _draw_curve(ax, k: int, curve: JCurve, bc: np.ndarray, twin: JCurve | None) -> None:
    finite = np.isfinite(curve.values) & (curve.values > 0)
    if not finite.any():
        return
    first = int(np.argmax(finite))
    ref = float(curve.values[first])
    linestyle, marker = _STYLES[k % len(_STYLES)]
    at = f" at Bc = {bc[first]:g} (J = {curve.values[0]:g} at Bc = {bc[0]:g})" if first else ""
    edge = " (end of range)" if curve.minimum[0] in (bc[0], bc[-1]) else ""
    label = (f"{curve.label}\n    J\u2080 = {ref:.6g}{at}" + ("\n    " if at else ", ")
             + f"least at Bc = {curve.minimum[0]:.4g}{edge}")
    if twin is not None:
        label += f"\n    equal to \u2018{twin.label}\u2019 (to 1e-9)"
    style: dict[str, Any] = dict(color=f"C{k}", linestyle=linestyle, marker=marker,
                                 markersize=9 - k, markerfacecolor="none", linewidth=1.4)
    ax.plot(bc[finite], 100 * (curve.values[finite] / ref - 1), label=label, gid=curve.label,
            **style)
    ax.plot([curve.minimum[0]], [100 * (curve.minimum[1] / ref - 1)], linestyle="none",
            marker="*", markersize=15, color=f"C{k}", markeredgecolor="k", zorder=5,
            gid=f"minimum {curve.label}", label="_minimum")


def j_figure(panels: Sequence[tuple[str, Sequence[JCurve]]], bc: np.ndarray, bc_passive: float,
             path: Path):
    """Fig. 12: J(Bc) under each reading, one panel per group of readings.

    Each curve is drawn as its change from its first finite value J0, in percent, so that curves
    of very different levels share a panel; J0 and the minimum are in the legend, beside the
    panel, and the minimum is starred. Returns the (closed) matplotlib figure.
    """
    plt = _plt()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    heights = [max(4, len(curves)) for _, curves in panels]  # room for each legend
    fig, axes = plt.subplots(len(panels), 1, figsize=(13, 1.2 + 0.55 * sum(heights)),
                             sharex=True, squeeze=False, layout="constrained",
                             gridspec_kw=dict(height_ratios=heights))
    for ax, (title, curves) in zip(axes[:, 0], panels):
        ax.axvspan(bc[0], bc_passive, color="tab:green", alpha=0.15, linewidth=0)
        ax.axvline(3.0, color="r", alpha=0.5, linewidth=1.2)
        for k, curve in enumerate(curves):
            twin = next((c for c in curves[:k] if np.allclose(c.values, curve.values, rtol=1e-9,
                                                               atol=0.0)), None)
            _draw_curve(ax, k, curve, bc, twin)
        ax.set_title(title, loc="left", fontsize="medium", fontweight="bold")
        ax.set_ylabel("J / J\u2080 \u2212 1 [%]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small",
                  frameon=False, handlelength=3.5, labelspacing=0.6)
    axes[-1, 0].set_xlabel("Bc [N s/m]")
    axes[-1, 0].set_xlim(bc[0] - 0.2, bc[-1] + 0.2)
    keys = [Patch(color="tab:green", alpha=0.15,
                  label=f"passive with a backward-difference velocity: b > KT/2 + |B + Bc|, "
                        f"Bc < {bc_passive:.3f} (with the sampled velocity: every Bc)"),
            Line2D([], [], color="r", alpha=0.5, label="the paper's Bc = 3"),
            Line2D([], [], linestyle="none", marker="*", markersize=13, color="0.6",
                   markeredgecolor="k", label="each curve's minimum over Bc in 0..10")]
    fig.legend(handles=keys, loc="outside lower center", ncol=3, frameon=False)
    fig.suptitle("Fig. 12: the transparency index J(Bc) under each reading, each curve relative "
                 "to J\u2080, its value at Bc = 0 (or its first finite value)", fontsize="large")
    fig.savefig(path, dpi=110, bbox_inches="tight")  # the legends beside the panels, whole
    plt.close(fig)
    return fig
