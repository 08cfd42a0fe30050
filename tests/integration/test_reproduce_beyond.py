"""The report's "Beyond the paper" sections (studies/reproduce_beyond.py): each number beside
the command that gives it, and the numbers the studies' own tests check against independent
derivations."""

from __future__ import annotations

import re

import pytest
from test_reproduce_report import _tables, table_problems

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.jitter import mean_square_boundary, uniform


@pytest.fixture(scope="module")
def beyond(reproduced) -> str:
    return "\n# Beyond the paper\n" + (reproduced / "report.md").read_text().split(
        "\n# Beyond the paper\n")[1].split("\n## Files\n")[0]


def _sections(text: str) -> dict[str, str]:
    parts = re.split(r"\n## (.+)\n", text)
    return dict(zip(parts[1::2], parts[2::2]))


def test_every_section_gives_its_commands_and_renders(beyond):
    sections = _sections(beyond)
    assert len(sections) == 8 and table_problems(beyond) == []
    for title, body in sections.items():
        assert re.search(r"`(hapticfmu [a-z-]+|python -c) [^`]*`", body), title


def test_the_numbers_are_the_studies(beyond):
    tdpa, optima, hands, llewellyn, delays, jitter, _ = _tables(beyond)  # the last: the
    # workspace's (tests/integration/test_reproduce_workspace.py)
    modes = {cells[0]: cells for _, cells in tdpa[1:]}
    assert modes["plain"][1] == "no: diverges"
    for mode in ("PO/PC", "energy bounding"):  # held, the observed energy never below -1e-9 J
        assert modes[mode][1] == "yes" and float(modes[mode][2]) >= -1e-9
    optimum = {cells[0]: float(cells[1]) for _, cells in optima[1:]}
    assert optimum["position ISE of the 2 N step, exact sampled loop"] == pytest.approx(
        9.010, abs=1e-3)
    assert optimum["dB mismatch, 2000 equally spaced over 0.1-100 rad/s"] == pytest.approx(
        3.47, abs=0.01)
    assert "turns unstable: 1314.2 N s/m" in beyond
    worst = [cells for _, cells in hands[1:]]
    assert [int(c[2]) for c in worst] == [7475, 9115]  # the robust search's, docs/analysis.md
    assert all(c[3] == "k_g = 5000, m_h = 0.6, b_g = 1" for c in worst)
    assert [cells[5] for _, cells in llewellyn[1:]] == ["yes", "no"]  # 1000 and 4000 N/m
    assert "K_vc = 8000 N/m, B_vc = 4 N s/m, the wall displayed as 2182 N/m" in beyond
    head, *rows = [cells for _, cells in delays]
    b_zero = dict(zip(head[1:], rows[0][1:]))
    for samples in ("0.25", "0.5", "0.75", "1.5"):  # (b + B)/(T/2 + tau) within 0.5 %
        assert float(b_zero[samples]) == pytest.approx(
            1.566 / (0.5e-3 + float(samples) * 1e-3), rel=5e-3)
    laws = {cells[0]: cells for _, cells in jitter[1:]}
    assert float(laws["uniform 0..0.5 T"][1]) == pytest.approx(mean_square_boundary(
        LoopParams(), uniform(5, 10)), abs=0.05)  # mean-square, to its one decimal
