"""`hapticfmu reproduce`'s report.md renders as Markdown: every table has exactly the columns its
header promises, as a real CommonMark + GFM-table parser (markdown-it-py) reads it; and Fig. 12
tells its readings of J apart (panels, distinct styles, legends outside the data).

markdown-it pads a body row that has too few cells and drops the cells of one that has too many,
so counting the th/td tokens of a parsed table cannot see a stray ``|`` in a body row; and a
header row whose width differs from its delimiter row is no table at all. The check below
therefore also asks the parser, row by row, how many cells the source line has (the line read as
the header of a table whose delimiter row has the header's width is a table only if the widths
are equal), and that every delimiter row of the source starts a table."""

from __future__ import annotations

import re

import numpy as np
import pytest
from markdown_it import MarkdownIt

MD = MarkdownIt("commonmark").enable("table")
DELIMITER_ROW = re.compile(r"^\|(\s*:?-+:?\s*\|)+\s*$")


def _cell_text(inline) -> str:
    """A cell's text as rendered (code spans in backticks)."""
    return "".join(c.content if c.type == "text" else f"`{c.content}`"
                   for c in inline.children or [] if c.type in ("text", "code_inline"))


def _tables(text: str) -> list[list[tuple[int, list[str]]]]:
    """Each table the parser finds: its rows (header first) as (source line, cell texts)."""
    tables: list[list[tuple[int, list[str]]]] = []
    tokens = MD.parse(text)
    for i, token in enumerate(tokens):
        if token.type == "table_open":
            tables.append([])
        elif token.type == "tr_open":
            tables[-1].append((token.map[0], []))
        elif token.type in ("th_open", "td_open"):
            tables[-1][-1][1].append(_cell_text(tokens[i + 1]))
    return tables


def _is_table(text: str) -> bool:
    return any(t.type == "table_open" for t in MD.parse(text))


def table_problems(text: str) -> list[str]:
    """What breaks the tables of a Markdown text, as rendered; empty when nothing does."""
    lines = text.splitlines()
    problems = []
    tables = _tables(text)
    delimiters = [n for n, line in enumerate(lines) if DELIMITER_ROW.match(line)]
    starts = {rows[0][0] + 1 for rows in tables}  # the delimiter row follows the header
    problems += [f"line {n + 1}: the header has another width than its delimiter row, so the "
                 f"parser sees no table: {lines[n - 1]!r}" for n in delimiters if n not in starts]
    for rows in tables:
        width = len(rows[0][1])
        for line, cells in rows:
            if len(cells) != width:
                problems.append(f"line {line + 1}: {len(cells)} cells, the header has {width}")
            if not _is_table(lines[line] + "\n|" + "---|" * width + "\n"):
                problems.append(f"line {line + 1}: not {width} cells as the header promises, "
                                f"the parser pads or drops some: {lines[line]!r}")
    return problems


BROKEN_HEADER = """| scheme | resonance peak | height |Yt| [m/(N s)] | co-simulation |
|---|---|---|---|
| paper-typical | 17.45 rad/s | 0.4055 | max 4.3e-09 |
"""
BROKEN_ROW = """| reading | J at Bc = 0 | J at Bc = 3 | J at Bc = 10 | minimum over Bc in 0..10 |
|---|---|---|---|---|
| Eq. 12, w1 40 Hz | 71.0586 | 70.8439 | 70.6683 | Bc = 10 (at the end of the range) |
| dB mismatch |Yt| vs |Yv|, 1-100 rad/s | 112.998 | 105.43 | 107.263 | Bc = 5.451 |
"""


@pytest.mark.parametrize("text", [BROKEN_HEADER, BROKEN_ROW], ids=["header", "body-row"])
def test_the_table_check_finds_a_stray_pipe(text):
    """The report's old tables, verbatim: the check must see what a renderer does to them."""
    assert table_problems(text)
    fixed = text.replace("|Yt|", r"\|Yt\|").replace("|Yv|", r"\|Yv\|")
    assert table_problems(fixed) == []


def test_markdown_table_escapes_pipes_and_round_trips_every_cell():
    from orchestrator.studies.reproduce import markdown_table

    header = ["reading", "height |Yt| [m/(N s)]", "J at Bc = 0", "minimum over Bc in 0..10"]
    rows = [["Eq. 12, w1 40 Hz", "0.4055", "71.0586", "Bc = 10 (at the end of the range)"],
            ["dB mismatch |Yt| vs |Yv|, 1-100 rad/s", "0.1830", "112.998",
             "Bc = 5.451 (interior minimum)"],
            ["a `code | span` and a \\ backslash", "|", "||", " padded |Yt| "]]
    text = "\n".join(markdown_table(header, rows)) + "\n"
    assert table_problems(text) == []
    (table,) = _tables(text)
    assert [cells for _, cells in table] == [[c.strip() for c in r] for r in [header, *rows]]


def test_markdown_table_refuses_a_row_of_another_width():
    from orchestrator.studies.reproduce import markdown_table

    with pytest.raises(ValueError, match="3 cells"):
        markdown_table(["a", "b"], [["1", "2", "3"]])


def test_every_table_of_the_report_renders_with_its_header_columns(reproduced):
    text = (reproduced / "report.md").read_text()
    assert table_problems(text) == []
    tables = _tables(text)
    # responses, admittance, J, passivity, velocity filter, delay; readings, Z-width, DOB on;
    # schemes, hand, quantization (then "Beyond the paper": test_reproduce_beyond.py)
    assert len(_tables(text.split("\n# Beyond the paper\n")[0])) == 12
    schemes = {cells[0]: cells for _, cells in tables[9][1:]}
    assert float(schemes["paper-coupling"][2]) == pytest.approx(12.0, abs=1e-3)  # in series
    hand = [cells for _, cells in tables[10][1:]]
    assert all(float(row[2]) > float(row[1]) for row in hand)  # the hand widens the Z-width
    hunting = [cells[2] for _, cells in tables[11][1:]]
    assert hunting == ["rests", "hunts", "hunts"]
    filtered = {cells[0]: cells for _, cells in tables[4][1:]}
    assert float(filtered["1"][1]) == pytest.approx(0.466, abs=1e-3)  # b - KT/2 - |B|
    assert float(filtered["1"][3]) > 3.0  # f_c = 100 Hz: the paper's Bc = 3 is passive
    headers = [cells for rows in tables for _, cells in rows[:1]]
    assert "height |Yt| [m/(N s)]" in headers[1]
    (mismatch,) = [cells for _, cells in tables[2] if cells[0].startswith("dB")]
    assert mismatch[0] == "dB mismatch |Yt| vs |Yv|, 1-100 rad/s"
    assert [float(v) for v in mismatch[1:4]]  # its numbers, in their columns
    assert mismatch[4].endswith("(interior minimum)")


def test_the_report_says_what_its_tables_show(reproduced):
    """Its words follow from its numbers: the minima it lists are the table's, Bc = 3 is called
    passive only with the velocity whose row is passive, and Fig. 14 keeps its peak."""
    text = (reproduced / "report.md").read_text()
    (index_table, passivity_table) = [_tables(text)[i] for i in (2, 3)]
    interior = {cells[0] for _, cells in index_table[1:] if "interior minimum" in cells[4]}
    listed = text.split("Interior minimum over Bc in 0..10:")[1].split("At an end")[0]
    assert {line[2:] for line in listed.splitlines() if line.startswith("- ")} == interior
    # the 2 N step: the velocity error falls to the range's end, the position ISE does not
    rows = {cells[0]: cells for _, cells in index_table[1:]}
    assert rows["Eq. 11 co-simulated, the 2 N step"][4].endswith("(at the end of the range)")
    ise = rows["position ISE of the 2 N step, co-simulated"][4]
    assert "interior minimum" in ise and 7.0 <= float(ise.split()[2]) <= 10.0
    verdicts = {(cells[0], cells[1]): cells[5] for _, cells in passivity_table[1:]}
    assert verdicts[("paper-proposed", "sampled v")] == "passive"
    assert verdicts[("paper-proposed", "backward difference")] == "active"
    assert "Bc < 0.466" in text and "whatever Bc: Bc = 3 is passive" in text
    ratio = float(text.split("times |Yv| there")[0].split(",")[-1])
    assert ratio > 1.5  # 'the peak has disappeared' does not hold at Bc = 3


def test_fig12_is_drawn(reproduced):
    (png,) = reproduced.glob("fig12_*.png")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_fig12_tells_every_reading_apart(tmp_path):
    """Panels by group, no two curves of a panel drawn alike, every legend outside the axes,
    each curve's minimum marked where it is."""
    from orchestrator.studies.reproduce_figures import JCurve, j_figure

    bc = np.linspace(0.0, 10.0, 11)
    flat = 100.0 - 0.01 * bc
    scales = [1.0, 1.0 + 1e-12, 1.0 + 1e-6, 1.0 + 2e-6, 1.0 + 3e-6, 1.0 + 4e-6]
    panels = [("a", [JCurve(f"curve {k}", flat * scale, (10.0, flat[-1] * scale))
                     for k, scale in enumerate(scales)]),
              ("b", [JCurve("bowl", (bc - 5.4) ** 2 + 1, (5.4, 1.0)),
                     JCurve("inf at 0", np.r_[np.inf, 1 / bc[1:]], (10.0, 0.1))])]
    fig = j_figure(panels, bc, 0.466, tmp_path / "fig12.png")
    assert (tmp_path / "fig12.png").read_bytes()[:4] == b"\x89PNG"
    axes = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert len(axes) == 2
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the figure comes back closed, without a canvas of its own
    canvas.draw()
    renderer = canvas.get_renderer()
    for ax, (_, curves) in zip(axes, panels):
        lines = {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}
        drawn = [lines[c.label] for c in curves]
        styles = {(line.get_color(), line.get_linestyle(), line.get_marker()) for line in drawn}
        assert len(styles) == len(curves)  # no two curves of a panel drawn alike
        for curve in curves:
            star = lines[f"minimum {curve.label}"]
            assert list(star.get_xdata()) == [curve.minimum[0]]
            assert star.get_color() == lines[curve.label].get_color()
        legend = ax.get_legend()
        assert [t.get_text().split("\n")[0] for t in legend.get_texts()] == \
            [c.label for c in curves]
        assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))
    (twin,) = [t.get_text() for t in axes[0].get_legend().get_texts() if "equal to" in t.get_text()]
    assert twin.startswith("curve 1") and "\u2018curve 0\u2019" in twin  # within 1e-9
    assert "J = inf at Bc = 0" in axes[1].get_legend().get_texts()[1].get_text()
    for legend in fig.legends:  # the key to the shading, the Bc = 3 line and the stars
        for ax in axes:
            assert not legend.get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))


def test_the_question_sections_state_the_claim_and_the_models_numbers(reproduced):
    """The sections on the paper's open questions: each reading's optimum and depth, the
    Z-width's damping edge and the DOB-on passivity, each beside the paper's claim; the numbers
    are the analysis's."""
    import math

    from hapticfmu.analysis import LoopParams
    from hapticfmu.analysis.passivity import hand_port_margin
    from hapticfmu.analysis.stability import damping_edge

    text = (reproduced / "report.md").read_text()
    readings, zwidth, dob = (_tables(text)[i] for i in (6, 7, 8))
    rows = {cells[0]: cells for _, cells in readings[1:]}
    assert float(rows["dB mismatch |Yt| vs |Yv|, 1-100 rad/s"][1]) == pytest.approx(5.45, abs=0.01)
    band = rows["Eq. 12, w1 the band 12-25 Hz, exact sampled-data Yt"]
    assert band[1] == "10" and band[3].endswith("(to the range's ends)")
    assert "the admittance error is minimized" in text  # the paper's claim, quoted
    edges = {cells[0]: float(cells[1]) for _, cells in zwidth[1:]}
    p = LoopParams()
    assert edges["sampled v"] == pytest.approx(p.b / math.tanh(p.b * p.T / (2 * p.m)), abs=0.05)
    assert edges["sampled v, delay 1"] == pytest.approx(damping_edge(LoopParams(delay=1)),
                                                        abs=0.05)
    assert "a wall K = 100 N/m is stable at B = 1289 and unstable at B = 1342" in text
    verdicts = {cells[0]: cells for _, cells in dob[1:]}
    assert verdicts["DOB on (the paper's), sampled v"][2] == "passive"
    encoder = verdicts["DOB on, encoder v in the DOB too"]
    assert encoder[2] == "active" and float(encoder[4].split()[0]) < 0  # through the FMUs
    assert float(encoder[1].split()[0]) == pytest.approx(hand_port_margin(LoopParams(
        dob=True, Bc=3.0, dob_bd=True, wall_bd=True, controller_bd=True))[0], abs=0.01)
    assert all(float(cells[5]) < 1e-6 for cells in verdicts.values() if cells[5])
    assert (reproduced / "zwidth.png").read_bytes()[:4] == b"\x89PNG"


def test_the_report_embeds_its_figures_and_lists_its_files_last(reproduced):
    text = (reproduced / "report.md").read_text()
    pictures = sorted(p.name for p in reproduced.glob("*.png"))
    assert pictures and all(f"![{name}]({name})" in text for name in pictures)
    last = text[text.rindex("\n## "):]
    assert last.startswith("\n## Files\n")
    assert {line[3:-1] for line in last.splitlines() if line.startswith("- `")} == {
        p.name for p in reproduced.iterdir() if p.suffix in (".png", ".mcap")}
    filtered = [cells for rows in _tables(text) for _, cells in rows[:1] if cells[0] == "T [ms]"]
    assert filtered  # the sample period's unit in its header


def test_the_responses_table_is_what_the_recordings_hold(reproduced):
    """The report and Figs. 10, 11, 13 draw the points kept as they were written: the final
    values in the table are the MCAP file's, read back."""
    from hapticfmu.results import read

    rows = {cells[0]: cells for _, cells in _tables((reproduced / "report.md").read_text())[0][1:]}
    rec = read(reproduced / "paper-proposed.mcap")
    assert rows["paper-proposed"][1] == f"{-rec['wall.F'][-1]:.4f}"
    assert rows["paper-proposed"][3] == f"{rec['plant.x'].max() * 1e3:.3f}"
    assert rows["paper-proposed"][4] == f"{rec['plant.x'][-1] * 1e3:.3f}"


def test_the_fmus_admittance_is_the_exact_sampled_data_yt(reproduced):
    """Stepped sines through the FMUs (``measure_admittance``) at reproduce's nine frequencies,
    1 to 300 rad/s and the resonance among them, are the exact sampled-data Yt of the typical
    and the proposed scheme within 1 % and 1 deg (the report gives the worst: ~1e-9). Other
    loops up to 500 rad/s: test_analysis.py."""
    rows = {cells[0]: cells[3] for _, cells in
            _tables((reproduced / "report.md").read_text())[1][1:]}
    assert set(rows) == {"paper-typical", "paper-proposed"}
    for worst in rows.values():
        magnitude, phase = re.fullmatch(r"max (\S+) in magnitude, (\S+) deg in phase",
                                        worst).groups()
        assert float(magnitude) < 0.01 and float(phase) < 1.0
