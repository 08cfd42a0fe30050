"""hapticfmu run --save-state/--at and --from-state: a run saved at 0.3 s and continued to
0.6 s equals the uninterrupted 0.6 s run to the bit (every recorded signal over (0.3, 0.6] s and
the final values), for the paper's 1-DOF and 6-DOF schemes, a multi-rate loop and a Jacobi run;
what a continued run may change, and what it refuses. (Bit identity holds at any save point:
300 steps either side are as good as 1000 and 2000, a tenth of the work.)"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest

from hapticfmu.results import read

from helpers.cli import in_process

MULTI_RATE = ('extends = "paper-proposed"\nname = "multi-rate"\n'
              + "".join(f"[components.{c}]\nstep = 0.004\n" for c in ("wall", "controller",
                                                                     "dob", "zoh"))
              + "[components.operator]\nstep = 0.002\n")


def _ok(proc):
    assert proc.returncode == 0, proc.stderr
    return proc


def _refused(args: list[str], capsys) -> tuple[int, str]:
    """The command line in this process (its function, run_command): exit code and stderr.
    Each test keeps one real ``hapticfmu`` subprocess for the exit code and the one line."""
    from orchestrator.cli.app import run_command

    capsys.readouterr()
    code = run_command(args)
    return code, capsys.readouterr().err


def _same_after(full: Path, continued: Path, t_ns: int) -> None:
    a, b = read(full), read(continued)
    assert b.time_ns[0] > t_ns and list(a.time_ns[a.time_ns > t_ns]) == list(b.time_ns)
    assert set(a) == set(b) and len(b) >= 10
    for key in a:
        assert a[key][a.time_ns > t_ns].tobytes() == b[key].tobytes(), key


CASES = {  # scenario, extra options, whether the saved run stops at 0.3 s or goes on
    "paper-proposed": ("paper-proposed", (), "goes on"),
    "paper6-proposed": ("paper6-proposed", (), "stops"),
}
# The same claim for the other kinds of run, through the functions the command calls
# (save_at, read, continued, simulate): the command line's part is the same for every run.
IN_PROCESS = {  # scenario, experiment, whether the saved run stops at 0.3 s or goes on
    "multi-rate": (None, {}, "stops"),
    "jacobi": ("paper-proposed", {"master": "jacobi"}, "goes on"),
    "fmi3": ("paper-proposed", {"fmi": 3}, "goes on"),  # the FMI 3.0 FMUs' state
    "fmi3-paper6": ("paper6-proposed", {"fmi": 3}, "stops"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_run_saved_and_continued_is_the_uninterrupted_run(fmus, tmp_path, case):
    """The command line in this process (its function): the state file is written and read
    by the command itself; the tests below keep a real process each."""
    def command(*args, cwd=tmp_path):
        return in_process(*args, cwd=cwd)

    scenario, options, saved_run = CASES[case]
    if scenario is None:
        (tmp_path / "multi-rate.toml").write_text(MULTI_RATE)
        scenario = str(tmp_path / "multi-rate.toml")
    full = tmp_path / "full.mcap"
    state = tmp_path / "at03.hfstate"
    whole = _ok(command("run", scenario, *options, "--stop-time", "0.6", "-o", str(full),
                        *(("--save-state", str(state), "--at", "0.3") if saved_run == "goes on"
                          else ())))
    if saved_run == "stops":  # saved at its last point: continued later, further
        _ok(command("run", scenario, *options, "--stop-time", "0.3", "-o",
                    str(tmp_path / "first.mcap"), "--save-state", str(state), "--at", "0.3"))
    proc = _ok(command("run", "--from-state", str(state), "--stop-time", "0.6", "-o",
                       str(tmp_path / "continued.mcap"), cwd=tmp_path))
    assert "300 steps from t = 0.3 s" in proc.stdout
    _same_after(full, tmp_path / "continued.mcap", 300_000_000)
    meta = read(tmp_path / "continued.mcap").metadata["hapticfmu.run"]
    assert (meta["continues_from"], meta["continues_from_time_ns"]) == (str(state),
                                                                         "300000000")
    finals = [line for line in proc.stdout.splitlines() if line.startswith("final:")]
    # the final values of a run that saved nothing (the whole run's, where it saved nothing)
    if saved_run == "goes on":
        whole = _ok(command("run", scenario, *options, "--stop-time", "0.6", "-o",
                            str(tmp_path / "again.mcap")))
    assert finals and finals[0] in whole.stdout


@pytest.mark.parametrize("case", IN_PROCESS)
def test_a_run_saved_and_continued_in_process_is_the_uninterrupted_run(fmus, tmp_path, case):
    import numpy as np

    from orchestrator import prepare, simulate
    from orchestrator.core.master import ArrayRecorder
    from orchestrator.run_io import run_state

    scenario, experiment, saved_run = IN_PROCESS[case]
    if scenario is None:
        (tmp_path / "multi-rate.toml").write_text(MULTI_RATE)
        scenario = str(tmp_path / "multi-rate.toml")
    state, full = tmp_path / "at03.hfstate", ArrayRecorder()
    system = prepare(scenario, stop_time=0.6, **experiment)
    simulate(system, [full], save=run_state.save_at(system, 0.3, state)
             if saved_run == "goes on" else None)
    if saved_run == "stops":  # saved at its last point: continued later, further
        first = prepare(scenario, stop_time=0.3, **experiment)
        simulate(first, save=run_state.save_at(first, 0.3, state))
    again, resume = run_state.continued(run_state.read(state), stop_time=0.6)
    rest = ArrayRecorder()
    result = simulate(again, [rest], resume=resume)
    assert result.start_step == 300 and rest.time_ns[0] == 301_000_000
    a, b = full.arrays(), rest.arrays()
    after = np.asarray(full.time_ns) > 300_000_000
    assert list(np.asarray(full.time_ns)[after]) == list(rest.time_ns)
    assert set(a) == set(b) and len(b) >= 10
    for key in a:
        assert a[key][after].tobytes() == b[key].tobytes(), key
    # the final values of a run that saved nothing
    assert result.final == simulate(prepare(scenario, stop_time=0.6, **experiment), []).final


def test_a_continued_run_takes_tunables_and_refuses_anything_else(run_cli, tmp_path, capsys):
    state = tmp_path / "s.hfstate"
    _ok(run_cli("run", "--stop-time", "0.3", "--save-state", str(state), "--at", "0.3", "-o",
                str(tmp_path / "a.mcap")))
    tuned = _ok(run_cli("run", "--from-state", str(state), "--stop-time", "0.5",
                        "--set", "wall.K=500", "-o", str(tmp_path / "k.mcap")))
    assert "results:" in tuned.stdout
    assert read(tmp_path / "k.mcap").metadata["hapticfmu.parameters"]["wall.K"] == "500.0"
    refused = {
        ("--set", "wall.x_w=0.1"): "--set wall.x_w: not a tunable parameter",
        ("--set", "wall.nope=1"): "component 'wall' has no parameter 'nope'",
        ("--set", "arm.K=1"): "unknown component 'arm'",
        ("paper-typical",): "scenario paper-typical is not the one the state was saved from",
        ("--master", "jacobi"): "--master jacobi: the state was saved from a gauss-seidel run",
        ("--stop-time", "0.3"): "the stop time 0.3 s is not after the saved point (t = 0.3 s)",
    }
    for args, message in refused.items():
        code, stderr = _refused(["run", *args, "--from-state", str(state), "-o",
                                 str(tmp_path / "x.mcap")], capsys)
        assert code == 2 and message in stderr, (args, stderr)
        assert len(stderr.strip().splitlines()) == 1
    proc = run_cli("run", "--set", "wall.x_w=0.1", "--from-state", str(state), "-o",
                   str(tmp_path / "x.mcap"))  # the same, from the real command line
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "--set wall.x_w: not a tunable parameter" in proc.stderr


def _rewritten(state: Path, out: Path, edit) -> Path:
    with zipfile.ZipFile(state) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, edit(item.filename, src.read(item)))
    return out


def test_a_state_of_another_fmu_or_corrupted_is_refused(run_cli, tmp_path, capsys):
    state = tmp_path / "s.hfstate"
    _ok(run_cli("run", "--stop-time", "0.3", "--save-state", str(state), "--at", "0.3", "-o",
                str(tmp_path / "a.mcap")))

    def other_guid(name, data):
        if name != "manifest.json":
            return data
        manifest = json.loads(data)
        manifest["components"]["plant"]["guid"] = "another-build"
        return json.dumps(manifest).encode()

    def flipped(name, data):
        return data[:-1] + bytes([data[-1] ^ 1]) if name == "fmus/plant.state" else data

    def newer(name, data):
        return data.replace(b'"version": 1', b'"version": 2') if name == "manifest.json" \
            else data

    bad = {_rewritten(state, tmp_path / "guid.hfstate", other_guid):
           "component 'plant': its FMU", _rewritten(state, tmp_path / "flip.hfstate", flipped):
           "fmus/plant.state is corrupted", _rewritten(state, tmp_path / "v2.hfstate", newer):
           "a run state of layout version 2; this hapticfmu reads version 1",
           tmp_path / "a.mcap": "not a hapticfmu run state",
           tmp_path / "missing.hfstate": "no such state file"}
    for path, message in bad.items():
        code, stderr = _refused(["run", "--from-state", str(path), "-o",
                                 str(tmp_path / "x.mcap")], capsys)
        assert code == 2 and message in stderr, (path, stderr)
    proc = run_cli("run", "--from-state", str(tmp_path / "flip.hfstate"), "-o",
                   str(tmp_path / "x.mcap"))  # the same, from the real command line
    assert proc.returncode == 2 and "fmus/plant.state is corrupted" in proc.stderr


def test_the_save_time_must_lie_on_the_slowest_grid(run_cli, tmp_path, capsys, monkeypatch):
    (tmp_path / "multi-rate.toml").write_text(MULTI_RATE)
    proc = run_cli("run", str(tmp_path / "multi-rate.toml"), "--stop-time", "2",
                   "--save-state", str(tmp_path / "s"), "--at", "1.002")
    assert proc.returncode == 2
    assert "--at 1.002: not on the slowest component's grid (every 0.004 s from 0 s; the " \
           "nearest are 1 and 1.004 s)" in proc.stderr
    assert not (tmp_path / "s").exists()
    monkeypatch.chdir(tmp_path)  # (a run that went ahead would write paper-proposed.mcap)
    for args in (["--at", "1"], ["--save-state", "s"]):
        code, stderr = _refused(["run", *args, "--stop-time", "2"], capsys)
        assert code == 2 and "go together" in stderr
    assert not list(tmp_path.glob("*.mcap*"))


class _AskAtPoint:
    """A live client that asks for ``values`` while point k is resolved (the Tuner asks its
    source once a point, from point 0 on)."""

    def __init__(self, k: int, values: dict[str, float]) -> None:
        self.k, self.values, self.asked = k, values, -1

    def __bool__(self) -> bool:
        self.asked += 1
        return self.asked == self.k

    def take(self) -> dict[str, float]:
        return self.values


def test_a_tuning_on_continuing_equals_a_live_tuning_at_the_saved_point(fmus, tmp_path):
    from orchestrator import prepare, simulate
    from orchestrator.core.master import ArrayRecorder
    from orchestrator.run_io.run_state import continued, read, save_at
    from orchestrator.run_io.tuning import Tuner

    system = prepare("paper-proposed", stop_time=0.6)
    live, source = ArrayRecorder(), _AskAtPoint(300, {"wall.K": 500.0, "controller.Bc": 1.0})
    tuner = Tuner(system, lambda: source)
    simulate(system, [live], tune=tuner, save=save_at(system, 0.3, tmp_path / "s", tuner))
    saved = read(tmp_path / "s")
    assert saved.manifest["tunables"]["wall.K"] == 500.0  # the tuning at t1 is in the state
    assert [e["name"] for e in saved.manifest["tunings"]] == ["wall.K", "controller.Bc"]

    simulate(prepare("paper-proposed", stop_time=0.3),
             save=save_at(prepare("paper-proposed", stop_time=0.3), 0.3, tmp_path / "t"))
    system2, resume = continued(read(tmp_path / "t"), tunings=["wall.K=500", "controller.Bc=1"],
                                stop_time=0.6)
    tuned = ArrayRecorder()
    result = simulate(system2, [tuned], resume=resume)
    assert result.start_step == 300 and tuned.time_ns[0] == 301_000_000
    a, b = live.arrays(), tuned.arrays()
    assert all(a[key][301:].tobytes() == b[key].tobytes() for key in a)
    assert any(m.category == "tuning" and "wall.K = 500.0" in m.message for m in result.log)


def test_a_sweep_from_a_state_continues_it_at_every_point(run_cli, tmp_path):
    state = tmp_path / "s.hfstate"
    _ok(run_cli("run", "--stop-time", "0.3", "--save-state", str(state), "--at", "0.3", "-o",
                str(tmp_path / "a.mcap")))
    _ok(run_cli("sweep", "--from-state", str(state), "--set-grid", "wall.K=200,800",
                "--set", "controller.Bc=2", "--stop-time", "0.5", "-j", "2",
                "--mcap-dir", str(tmp_path / "points")))
    _ok(run_cli("run", "--from-state", str(state), "--set", "wall.K=800", "--set",
                "controller.Bc=2", "--stop-time", "0.5", "-o", str(tmp_path / "k800.mcap")))
    _same_after(tmp_path / "k800.mcap", tmp_path / "points" / "wall.K_800.0.mcap",
                300_000_000)
    proc = run_cli("sweep", "--from-state", str(state), "--set-grid", "wall.x_w=0,0.1")
    assert proc.returncode == 2
    assert "--set-grid wall.x_w: not a tunable parameter" in proc.stderr
