"""The report's section on the 6-DOF device away from home (#25): the x axis's Z-width at the
wall's B at the poses where it moves most, from each pose's own mass and damping. The whole map,
every axis over 41 poses with identification through the FMUs, is ``hapticfmu workspace``
(about 40 s of CPU, too long for the report; this section's five poses take ~0.5 s)."""

from __future__ import annotations

from hapticfmu.analysis.poses import Pose, pose_name

from .report_text import markdown_table
from .workspace import workspace_map

# The x axis's extremes on the default grid (docs/analysis.md), and home first.
POSES = ((0.0, 0.0, 0.02, 0.0, 0.0, 0.0), (0.0, 0.0, -0.02, 0.0, 0.0, 0.0),
         (0.0, 0.0, 0.0, 0.0, -0.15, 0.0), (0.0, 0.0, 0.0, 0.0, 0.15, 0.0))


def workspace_section(scenario: str = "paper6-typical") -> list[str]:
    """The x axis of ``scenario`` at home and at ``POSES``: mass, damping, stable and passive K."""
    result = workspace_map(scenario, [Pose(pose_name(q), q) for q in POSES], axes=("x",))
    rows = []
    for pose in result.poses:
        x = pose.axes["x"]["locked"]
        rows.append([pose.pose.name, f"{x.m:.4f}", f"{x.b:.4f}", f"{x.K_stable:.0f}",
                     f"{100 * (result.loss(pose, 'x') - 1):+.1f} %", f"{x.K_passive:.0f}",
                     f"{pose.axes['x']['free'].K_stable:.0f}"])
    worst = result.worst("x")
    lines = ["## The 6-DOF device away from home", "",
             "The paper identifies and analyses its device at the home pose only. Its mass and "
             "damping vary over the workspace: at each pose the x axis of `paper6-typical` "
             "(the wall K = 200 N/m, B = 1 N s/m) is the 1-DOF loop with that pose's own "
             "m_xx, b_xx (the diagonal of M(q), B(q): the other axes locked, what "
             "identification measures), and its Z-width at the wall's B is that loop's. "
             "Beside it the stable K with the other axes free (the effective mass "
             "1/(M^-1)_xx).", ""]
    lines += markdown_table(["pose", "m_xx [kg]", "b_xx [N s/m]", "stable below K [N/m]",
                             "vs home", "passive below K [N/m]", "stable K, other axes free"],
                            rows)
    return lines + ["", f"Of these the worst is {worst.pose.name}: raised, the legs stand "
                    "steeper and b_xx falls, and the stable K (about 2(b + B)/T) with it. "
                    "These poses are among the 13 of `hapticfmu workspace --axis x --levels 1 "
                    "--no-corners --no-identify`; over every axis and 41 poses (`hapticfmu "
                    "workspace`, docs/analysis.md) it is the worst pose of the device too, and "
                    "through the FMUs, the other axes locked, the x wall 5 % below its stable "
                    "K there rings down and 5 % above it grows.", ""]
