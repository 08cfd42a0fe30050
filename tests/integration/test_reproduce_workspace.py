"""The reproduce report's section on the 6-DOF device away from home: its rows are the 1-DOF
analysis of each pose's mass and damping (read from the report the README tour wrote)."""

from __future__ import annotations

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.poses import axis_models
from hapticfmu.analysis.stability import pole_boundary
from hapticfmu.models.plant6 import Plant6DOFParams, device


def test_the_report_gives_the_x_axis_away_from_home(reproduced):
    text = (reproduced / "report.md").read_text()
    section = text.split("## The 6-DOF device away from home")[1].split("\n## ")[0]
    rows = {line.split(" | ")[0].lstrip("| "): line.split(" | ")
            for line in section.splitlines() if line.startswith("| ") and "---" not in line}
    p = Plant6DOFParams()
    x = axis_models(device(p), p.b_leg, (0.0, 0.0, 0.02, 0.0, 0.0, 0.0))["x"]
    expected = pole_boundary(LoopParams(m=x.m_locked, b=x.b_locked, K=200.0, B=1.0, T=1e-3))
    raised = rows["z+20mm"]
    assert raised[1:5] == [f"{x.m_locked:.4f}", f"{x.b_locked:.4f}", f"{expected:.0f}",
                           "-11.2 %"]
    assert rows["home"][3] == "5134"
    assert "Of these the worst is z+20mm" in section
