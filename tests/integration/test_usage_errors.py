"""Usage errors: one line on stderr naming the culprit, exit 2, no traceback, and no work
started before them (no FMU built, no recording written)."""

from __future__ import annotations

import pytest

from orchestrator.core.scenario import load_scenario
from orchestrator.errors import ScenarioError

from helpers.cli import in_process


def _one_line_exit_2(proc) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hapticfmu: error: "), proc.stderr
    return lines[0]


@pytest.mark.parametrize("body, message", [
    ("[components.wall.parameters]\nK = [1, 2]\n",
     "(line 3): 'components.wall.parameters.K': expected a number or a boolean (got [1, 2])"),
    ("[experiment]\nstoptime = 1\n",
     "(line 3): unknown key 'experiment.stoptime' (did you mean 'stop_time'?)"),
    ("[components.wall]\nparamters = { K = 1 }\n",
     "(line 3): unknown key 'components.wall.paramters' (did you mean 'parameters'?)"),
    ("[experiment]\nstep = \"a\"\n", "(line 3): 'experiment.step': expected a number (got 'a')"),
])
def test_a_scenario_error_names_the_key_what_it_takes_and_the_nearest_key(tmp_path, body,
                                                                          message):
    path = tmp_path / "s.toml"
    path.write_text('extends = "paper-typical"\n' + body)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value) == f"{path} {message}"


def test_a_recording_given_as_a_scenario_is_named_as_one(run_cli, tmp_path):
    mcap = tmp_path / "typical.mcap"
    mcap.write_bytes(b"\x89MCAP0\r\n" + bytes(64))
    line = _one_line_exit_2(run_cli("run", str(mcap), "-o", str(tmp_path / "x.mcap")))
    assert line == (f"hapticfmu: error: {mcap}: not a scenario file (an MCAP recording; a "
                    "scenario is a TOML file: hapticfmu scenarios --show NAME prints one)")
    assert not (tmp_path / "x.mcap").exists()


@pytest.fixture
def cold_cli(tmp_path, monkeypatch):
    """The command line (in this process) with an empty FMU cache of its own: what it builds
    is seen there."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("HAPTICFMU_CACHE", str(cache))

    def run(*args: str):
        return in_process(*args)

    run.built = lambda: sorted(p.name for p in cache.rglob("*.fmu"))  # type: ignore[attr-defined]
    return run


@pytest.mark.parametrize("args, message", [
    (("run", "-o", "{f}/x.mcap"), "-o {f}/x.mcap: cannot write: Not a directory"),
    (("run", "--save-state", "{f}/s.state", "--at", "0.1"),
     "--save-state {f}/s.state: cannot write: Not a directory"),
    (("stability", "--K", "1000,2000", "-o", "{f}/s.png"),
     "-o {f}/s.png: cannot write: Not a directory"),
    (("stability", "--K", "1000,2000", "-o", "{f}.d/s.png"),
     "-o {f}.d/s.png: cannot write: No such file or directory"),
    (("stability", "-o", "s.xyz"), "-o s.xyz: cannot write a '.xyz' file (expected .avif, "),
    (("sweep", "--set-grid", "wall.K=1,2", "--mcap-dir", "{f}/d"),
     "--mcap-dir {f}/d: cannot write: Not a directory"),
    (("reproduce", "-o", "{f}/out"), "-o {f}/out: cannot write: Not a directory"),
    (("identify", "-o", "nominal.txt"), "-o nominal.txt: cannot write a '.txt' file (expected "
     ".toml)"),
    (("export-ssp", "-o", "{f}/s.ssp"), "-o {f}/s.ssp: cannot write: Not a directory"),
    (("export-fmu", "-o", "loop"), "-o loop: cannot write a file without an extension "
     "(expected .fmu)"),
])
def test_an_output_path_is_refused_before_any_work(cold_cli, tmp_path, args, message):
    """A file where a directory should be: refused before a step runs or an FMU is built."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    proc = cold_cli(*(a.format(f=blocker) for a in args))
    line = _one_line_exit_2(proc)
    assert line.startswith("hapticfmu: error: " + message.format(f=blocker)), line
    assert cold_cli.built() == []
    assert not list(tmp_path.glob("*.mcap")) and not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def recording(tmp_path_factory, fmus):
    """A 0.5 s recording of paper-typical."""
    import subprocess
    import sys

    path = tmp_path_factory.mktemp("rec") / "typical.mcap"
    subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "paper-typical",
                    "--stop-time", "0.5", "-o", str(path)], check=True, capture_output=True,
                   timeout=1200)
    return path


@pytest.mark.parametrize("args, message", [
    (("-o", "x.xyz"), "-o x.xyz: cannot write a '.xyz' file (expected .avif, "),
    (("--time", "10", "20"), "--time 10 20: outside the recording (0 to 0.5 s)"),
    (("--time", "2", "1"), "--time 2 1: START must be before END"),
    (("plant.y",), "{rec}: no recorded signal matches plant.y (recorded: operator.F, plant.x"),
])
def test_plot_refuses_what_it_cannot_draw(recording, tmp_path, args, message):
    proc = in_process("plot", str(recording), *args, cwd=tmp_path)
    line = _one_line_exit_2(proc)
    assert line.startswith("hapticfmu: error: " + message.format(rec=recording)), line
    assert list(tmp_path.iterdir()) == []  # no picture, no empty axes
