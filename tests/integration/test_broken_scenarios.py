"""Every scenario in tests/data/broken is refused with one line naming its culprit, exit 2.

Each file's first line says what the message must contain: ``# expect: a | b | c``.
"""

from __future__ import annotations

import pytest

from helpers import DATA

BROKEN = sorted((DATA / "broken").glob("*.toml"))


def test_there_are_at_least_twenty_broken_scenarios():
    assert len(BROKEN) >= 20


@pytest.mark.parametrize("path", BROKEN, ids=lambda p: p.stem)
@pytest.mark.parametrize("command", ["check", "run"])
def test_broken_scenario_is_refused_in_one_line(run_cli, path, command, tmp_path):
    expected = path.read_text().splitlines()[0].removeprefix("# expect:").split("|")
    proc = run_cli(command, str(path), cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert path.name in lines[0] or "paper-nope" in lines[0]
    for fragment in expected:
        assert fragment.strip() in lines[0], lines[0]
    assert not list(tmp_path.iterdir())  # nothing was written
