"""The workspace map drawn: per axis, the Z-width at the wall's B over the poses."""

from __future__ import annotations

import math
from pathlib import Path

from hapticfmu.models.axis_names import axis_unit

from .workspace import WorkspaceMap


def plot_workspace(result: WorkspaceMap, out: Path) -> None:
    """One panel per axis analysed: the stable K at each reachable pose by the locked
    reduction (dots) and the free one (crosses), the passivity bound (squares), home's stable K
    as a line and the axis's worst pose in red; the poses along the bottom, by name."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = list(result.poses[0].axes)
    columns = min(3, len(axes))
    rows = math.ceil(len(axes) / columns)
    fig, panels = plt.subplots(rows, columns, figsize=(max(8.0, 5.5 * columns),
                                                       1.8 + 3.4 * rows),
                               squeeze=False, sharex=True)
    index = range(len(result.poses))
    for k, axis in enumerate(axes):
        ax = panels[k // columns, k % columns]
        locked = [p.axes[axis]["locked"] for p in result.poses]
        ax.plot(index, [b.K_stable for b in locked], "o", color="C0", markersize=4,
                label="stable below, locked axes (diagonal)")
        ax.plot(index, [p.axes[axis]["free"].K_stable for p in result.poses], "x",
                color="C1", markersize=4, label="stable below, other axes free")
        ax.plot(index, [b.K_passive for b in locked], "s", color="C2", markersize=3,
                label="passive below (Colgate & Schenkel), locked")
        ax.axhline(locked[0].K_stable, color="0.5", linewidth=0.8, label="home, stable")
        worst = result.worst(axis)
        i = result.poses.index(worst)
        ax.plot([i], [worst.axes[axis]["locked"].K_stable], "o", color="red", markersize=7,
                fillstyle="none", label="worst pose")
        unit = axis_unit("N/m", axis)
        ax.set_title(f"{axis}: worst {worst.pose.name} "
                     f"({result.loss(worst, axis) - 1:+.1%} of home)", fontsize="small")
        ax.set_ylabel(f"K [{unit}]")
        ax.grid(True, alpha=0.3)
    for k in range(len(axes), rows * columns):
        panels[k // columns, k % columns].set_visible(False)
    for k in range(max(0, len(axes) - columns), len(axes)):  # each column's lowest panel
        ax = panels[k // columns, k % columns]
        ax.set_xticks(list(index))
        ax.set_xticklabels([p.pose.name for p in result.poses], rotation=90, fontsize=6)
        ax.tick_params(labelbottom=True)
    handles, labels = panels[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=3, fontsize="small",
               bbox_to_anchor=(0.5, 1.0 - 0.55 / fig.get_figheight()))
    loop = result.loops[axes[0]]
    fig.suptitle(f"{result.scenario}: the Z-width at the wall's B over {len(result.poses)} "
                 f"poses, T = {loop.T:g} s\n{len(result.unreachable)} poses beyond the legs' "
                 f"reach (stroke +-{result.stroke * 1e3:g} mm) not drawn", fontsize="medium")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 1.05 / fig.get_figheight()))
    fig.savefig(out, dpi=120)
    plt.close(fig)
