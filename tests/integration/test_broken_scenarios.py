"""Every scenario in tests/data/broken is refused with one line naming its culprit, exit 2.

Each file's first line says what the message must contain: ``# expect: a | b | c``. The
command line runs in this process (helpers.cli); the first file, through the real entry point
in a subprocess as well.
"""

from __future__ import annotations

import pytest

from helpers import DATA
from helpers.cli import in_process

BROKEN = sorted((DATA / "broken").glob("*.toml"))


def test_there_are_at_least_twenty_broken_scenarios():
    assert len(BROKEN) >= 20


@pytest.mark.parametrize("path", BROKEN, ids=lambda p: p.stem)
@pytest.mark.parametrize("command", ["check", "run"])
def test_broken_scenario_is_refused_in_one_line(fmus, path, command, tmp_path):
    _refused_in_one_line(in_process(command, str(path), cwd=tmp_path), path, tmp_path)


@pytest.mark.parametrize("command", ["check", "run"])
def test_the_entry_point_refuses_it_alike(run_cli, command, tmp_path):
    _refused_in_one_line(run_cli(command, str(BROKEN[0]), cwd=tmp_path), BROKEN[0], tmp_path)


def _refused_in_one_line(proc, path, tmp_path):
    expected = path.read_text().splitlines()[0].removeprefix("# expect:").split("|")
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert path.name in lines[0] or "paper-nope" in lines[0]
    for fragment in expected:
        assert fragment.strip() in lines[0], lines[0]
    assert not list(tmp_path.iterdir())  # nothing was written
