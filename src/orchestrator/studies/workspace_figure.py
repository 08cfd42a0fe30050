"""The workspace map drawn: per axis, the Z-width at the wall's B over the poses."""

from __future__ import annotations

import math
from pathlib import Path

from hapticfmu.models.axis_names import axis_unit

from .workspace import WorkspaceMap


def plot_workspace(result: WorkspaceMap, out: Path) -> None:
    """One panel per axis analysed: at each reachable pose, the change from home of the stable
    K by the locked reduction (dots) and the free one (crosses; both against the locked home)
    and of the passivity bound (squares), the axis's worst pose in red; the poses along the
    bottom, by name."""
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
        home = result.poses[0].axes[axis]

        def change(reduction: str, name: str, axis: str = axis, home=home) -> list[float]:
            base = getattr(home["locked"], name)
            return [100.0 * (getattr(p.axes[axis][reduction], name) / base - 1.0)
                    for p in result.poses]

        ax.plot(index, change("locked", "K_stable"), "o", color="C0", markersize=4,
                label="stable K, other axes locked (the diagonal)")
        ax.plot(index, change("free", "K_stable"), "x", color="C1", markersize=4,
                label="stable K, other axes free")
        ax.plot(index, change("locked", "K_passive"), "s", color="C2", markersize=3,
                label="passive K (Colgate & Schenkel), locked")
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        worst = result.worst(axis)
        i = result.poses.index(worst)
        ax.plot([i], [100.0 * (result.loss(worst, axis) - 1.0)], "o", color="red",
                markersize=8, fillstyle="none", label="worst pose (least stable K)")
        unit = axis_unit("N/m", axis)
        ax.set_title(f"{axis}: home stable below {home['locked'].K_stable:.5g}, passive below "
                     f"{home['locked'].K_passive:.4g} {unit}\nworst {worst.pose.name} "
                     f"({result.loss(worst, axis) - 1:+.1%})", fontsize="small")
        ax.set_ylabel("change from home [%]")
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
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.7 / fig.get_figheight()))
    fig.savefig(out, dpi=120)
    plt.close(fig)
