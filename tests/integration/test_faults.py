"""Faults while running, signals and atomic results: the command line in this process, and in
a subprocess for what only a process shows."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import zipfile

import pytest
from mcap.reader import make_reader

from hapticfmu.results import read, summarize

from helpers import cli


@pytest.fixture
def in_process(fmus, tmp_path):
    """``hapticfmu`` in this process (tests/helpers/cli.py): what a command says, writes and
    exits with. The real entry point stays for what only a process shows: the signals below,
    and an FMU's exception on a real stderr."""
    return lambda *args, cwd=tmp_path: cli.in_process(*args, cwd=cwd)


def _one_line(proc, code, *fragments):
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.strip().splitlines() if "warning:" not in ln]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


def _points(path):
    info = summarize(path)
    counts = {ch["topic"]: ch["messages"] for ch in info["channels"]
              if ch["topic"] not in ("/log", "/tf", "/scene")}  # (the scene: at most 60 Hz)
    assert len(set(counts.values())) == 1, counts  # every channel has every point
    run = info["metadata"]["hapticfmu.run"]
    return next(iter(counts.values())), run


@pytest.mark.parametrize("mode, fail_time, status", [
    (1, 0.5, "returned discard at t = 0.5 s"),
    (2, 0.25, "returned fatal at t = 0.25 s"),
    (5, 0.5, "fmi2GetReal returned fatal at t = 0.501 s"),
])
def test_fmu_failure_stops_the_run_and_keeps_every_completed_step(
        in_process, fault_scenario, tmp_path, mode, fail_time, status):
    out = tmp_path / "run.mcap"
    proc = in_process("run", str(fault_scenario(mode, fail_time)), "-o", str(out))
    _one_line(proc, 3, "component 'fault'", status)
    points, run = _points(out)
    assert run["outcome"].startswith("fmu-error: component 'fault'")
    # The step from t = fail_time failed: points t_0 .. fail_time were recorded (mode 5 fails
    # while resolving the point after it).
    expected = round(fail_time / 1e-3) + 1
    assert points == expected == int(run["steps_completed"]) + 1
    rec = read(out)
    assert len(rec.time) == points


def _log_messages(path):
    with open(path, "rb") as f:
        return [(m.log_time, json.loads(m.data)) for _, _, m in
                make_reader(f).iter_messages(topics=["/log"])]


def test_fmu_exception_message_reaches_the_user_and_the_log_channel(run_cli, fault_scenario,
                                                                    tmp_path):
    out = tmp_path / "r.mcap"
    proc = run_cli("run", str(fault_scenario(2, 0.1)), "-o", str(out))
    _one_line(proc, 3, "injected fault at t=0.1")
    (log_time, entry), = _log_messages(out)
    assert log_time == 100_000_000 and entry["name"] == "fault"
    assert entry["level"] == 5 and "injected fault at t=0.1" in entry["message"]
    assert entry["timestamp"] == {"sec": 0, "nsec": 100_000_000}


def test_fmu_log_messages_are_recorded_in_time_order(in_process, fault_scenario, tmp_path):
    out = tmp_path / "r.mcap"
    in_process("run", str(fault_scenario(1, 0.2)), "-o", str(out))
    (log_time, entry), = _log_messages(out)
    assert entry["message"] == "injected discard" and entry["level"] == 2
    with open(out, "rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert times == sorted(times)  # written in non-decreasing log_time


@pytest.mark.parametrize("mode, expected", [
    (3, "output 'y' = nan at t = 0.501 s"),
    (4, "exceeds the divergence bound 1e+06 at t = 0.501 s"),
])
def test_divergence_is_caught_within_one_step(in_process, fault_scenario, tmp_path, mode, expected):
    out = tmp_path / "run.mcap"
    proc = in_process("run", str(fault_scenario(mode, 0.5)), "-o", str(out))
    _one_line(proc, 4, "component 'fault'", expected)
    points, run = _points(out)
    assert points == 501  # t_0 .. 0.5 s; the non-finite point 0.501 s is not recorded
    assert run["outcome"].startswith("diverged:")


def test_unstable_wall_diverges_with_exit_code_4(in_process, tmp_path):
    out = tmp_path / "unstable.mcap"
    proc = in_process("run", "paper-typical", "--set", "wall.K=2e5", "-o", str(out))
    _one_line(proc, 4, "exceeds the divergence bound")
    points, run = _points(out)
    assert 10 < points < 5001
    assert run["outcome"].startswith("diverged")


def test_a_per_signal_bound(in_process, fault_scenario, tmp_path):
    path = fault_scenario(0, extra='bounds = { "plant.x" = 0.005 }\n')
    proc = in_process("run", str(path), "-o", str(tmp_path / "b.mcap"))
    _one_line(proc, 4, "output 'x'", "exceeds its bound 0.005")


def test_type_mismatch_is_refused(in_process, fault_scenario):
    path = fault_scenario(0)
    path.write_text(path.read_text() + '"fault.count" = ["plant.F_h"]\n'
                    .replace('"fault.count"', '"fault.count"'))
    text = path.read_text().replace('"operator.F" = ["plant.F_h", "dob.F_h"]', "")
    path.write_text(text.replace('"fault.y" = ["zoh.F_in"]',
                                 '"fault.y" = ["zoh.F_in"]\n"operator.F" = ["dob.F_h"]'))
    _one_line(in_process("check", str(path)), 2, "fault.count", "Integer to Real")


def _start_long_run(out, tmp_path, recording_under_way):
    env = dict(os.environ, TMPDIR=str(tmp_path))
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "run", "paper-proposed", "--stop-time",
         "1000", "-o", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )
    assert recording_under_way(out)  # some thousand steps into the run
    return proc


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, name", [(signal.SIGINT, 130, "SIGINT"),
                                             (signal.SIGTERM, 143, "SIGTERM")])
def test_signal_stops_at_the_end_of_a_step_and_finalizes_the_file(
        fmus, tmp_path, recording_under_way, sig, code, name):
    out = tmp_path / "long.mcap"
    proc = _start_long_run(out, tmp_path, recording_under_way)
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr and name in stderr
    points, run = _points(out)
    assert run["outcome"] == f"interrupted: {name}"
    assert points == int(run["steps_completed"]) + 1 > 10
    with open(out, "rb") as f:  # summary and indexes present: the file was finalized
        summary = make_reader(f).get_summary()
        assert summary is not None and summary.chunk_indexes
    assert not out.with_name(out.name + ".partial").exists()
    assert not list(tmp_path.glob("hapticfmu-run-*"))  # extraction directory removed


def test_failed_run_replaces_output_only_with_keep_partial(in_process, fault_scenario, tmp_path):
    out = tmp_path / "result.mcap"
    out.write_bytes(b"previous result")
    proc = in_process("run", str(fault_scenario(2, 0.2)), "-o", str(out), "--no-keep-partial")
    assert proc.returncode == 3
    assert out.read_bytes() == b"previous result"
    assert not list(tmp_path.glob("*.partial"))
    proc = in_process("run", str(fault_scenario(2, 0.2)), "-o", str(out))
    assert proc.returncode == 3
    assert _points(out)[0] == 201


def test_fmu_archive_escaping_its_directory_is_refused(in_process, fmus, tmp_path):
    evil = tmp_path / "evil.fmu"
    with zipfile.ZipFile(fmus["wall"]) as src, zipfile.ZipFile(evil, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, src.read(item))
        dst.writestr("../escaped.txt", "outside")
    scenario = tmp_path / "evil.toml"
    scenario.write_text('extends = "paper-typical"\n[components.wall]\nfmu = "evil.fmu"\n')
    _one_line(in_process("run", str(scenario), "-o", str(tmp_path / "e.mcap")), 3,
              "'../escaped.txt' escapes the FMU")
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_fmu_that_is_not_a_zip(in_process, tmp_path):
    (tmp_path / "fake.fmu").write_text("not a zip")
    scenario = tmp_path / "fake.toml"
    scenario.write_text('extends = "paper-typical"\n[components.wall]\nfmu = "fake.fmu"\n')
    _one_line(in_process("check", str(scenario)), 3, "fake.fmu", "not a zip archive")


def test_unwritable_output(in_process, tmp_path):
    _one_line(in_process("run", "--stop-time", "0.01", "-o", str(tmp_path / "no" / "r.mcap")), 2,
              "cannot write")


@pytest.mark.parametrize("args, message", [
    (("export", "{run}", "--csv", "{file}/out"), "--csv {file}/out: cannot write: Not a directory"),
    (("build", "-o", "{file}/fmus"), "-o {file}/fmus: cannot write: Not a directory"),
    (("optimize", "--range", "5", "1", "--no-cosim"), "--range 5 1: LOW must be below HIGH"),
    (("optimize", "--reading", "printed", "--no-cosim"),
     "--reading printed: expected 'wall' or 'paper'"),
    (("optimize", "--weight-hz", "-5", "--no-cosim"),
     "--weight-hz -5: expected a positive frequency [Hz]"),
    (("stability", "--K", "1:2"), "--K 1:2: expected START:STOP:COUNT, two numbers and an integer"),
    (("run", "--stop-time", "inf"), "--stop-time: Input should be a finite number"),
    (("sweep", "--set-grid", "wall.K=200,400", "-o", "{file}/t.csv"),
     "-o {file}/t.csv: cannot write the table: Not a directory"),
])
def test_bad_command_line_values_are_one_line_errors(in_process, tmp_path, args, message):
    a_file, run = tmp_path / "a-file", tmp_path / "run.mcap"
    a_file.write_text("")
    if "{run}" in args:
        assert in_process("run", "--stop-time", "0.01", "-o", str(run)).returncode == 0
    fill = {"run": str(run), "file": str(a_file)}
    line = _one_line(in_process(*(a.format(**fill) for a in args)), 2)
    assert line == f"hapticfmu: error: {message.format(**fill)}"


def test_check_validates_without_running(in_process, tmp_path):
    proc = in_process("check", "paper-proposed", cwd=tmp_path)
    assert proc.returncode == 0 and "ok" in proc.stdout
    assert not list(tmp_path.iterdir())


def test_fmi2_error_from_a_c_fmu(in_process, error_fmu, fault_scenario, tmp_path):
    path = fault_scenario(0, fail_time=0.3, fmu=error_fmu)
    out = tmp_path / "err.mcap"
    _one_line(in_process("run", str(path), "-o", str(out)), 3,
              "component 'fault'", "fmi2DoStep returned error at t = 0.3 s", "injected fmi2Error")
    points, run = _points(out)
    assert points == 301 and run["outcome"].startswith("fmu-error")


def _broken_copy(src, dst, drop=None, replace=None):
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(dst, "w") as b:
        for item in a.infolist():
            if drop and item.filename.startswith(drop):
                continue
            data = a.read(item)
            if replace and item.filename == replace[0]:
                data = replace[1]
            b.writestr(item, data)


@pytest.mark.parametrize("case, fragment", [
    ("bad-xml", "cannot read"),
    ("no-binary", "cannot load"),
])
def test_broken_fmu_contents_are_one_line_errors(in_process, fmus, tmp_path, case, fragment):
    broken = tmp_path / f"{case}.fmu"
    if case == "bad-xml":
        _broken_copy(fmus["wall"], broken, replace=("modelDescription.xml", b"<fmiModel"))
    else:
        _broken_copy(fmus["wall"], broken, drop="binaries/linux64/")
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'extends = "paper-typical"\n[components.wall]\nfmu = "{broken.name}"\n'
                        'parameters = { K = 200.0, B = 1.0 }\n')
    proc = in_process("run", str(scenario), "--stop-time", "0.01", "-o", str(tmp_path / "r.mcap"))
    line = _one_line(proc, 3, "component 'wall'", fragment)
    assert broken.name in line


def test_guid_mismatch_is_refused_by_the_fmu(in_process, fmus, tmp_path):
    broken = tmp_path / "guid.fmu"
    md = zipfile.ZipFile(fmus["wall"]).read("modelDescription.xml")
    import re

    changed = re.sub(rb'guid="[^"]*"', b'guid="{00000000-0000-4000-8000-000000000000}"', md,
                     count=1)
    _broken_copy(fmus["wall"], broken, replace=("modelDescription.xml", changed))
    scenario = tmp_path / "s.toml"
    scenario.write_text('extends = "paper-typical"\n[components.wall]\nfmu = "guid.fmu"\n'
                        'parameters = { K = 200.0, B = 1.0 }\n')
    proc = in_process("run", str(scenario), "--stop-time", "0.01", "-o", str(tmp_path / "r.mcap"))
    _one_line(proc, 3, "component 'wall'", "fmi2Instantiate", "GUID mismatch")


@pytest.mark.parametrize("path", ["python", "native"])
def test_divergence_check_names_the_culprit_and_passes_large_but_bounded_values(path):
    """The one check in Python (Loop.check, the reference) and its C twin (a point of no
    calls): NaN, inf and a value beyond the bound fail, large values within it pass."""
    import ctypes
    import types

    from orchestrator.core import stepper
    from orchestrator.core.plans import Loop
    from orchestrator.errors import DivergenceError

    lib = stepper.library()
    if path == "native" and lib is None:
        pytest.skip("no C compiler for the stepper")

    def check(values):
        signals = (ctypes.c_double * len(values))(*values)
        port = types.SimpleNamespace(names=[f"y{i}" for i in range(len(values))],
                                     values=signals)
        fake = types.SimpleNamespace(_signal_memory=memoryview(signals).cast("B").cast("d"),
                                     checked=[("c", port)], bounds=[])
        fake.blame = lambda t, b: Loop.blame(fake, t, b)  # type: ignore[attr-defined]
        fake.check_bounds = lambda t: Loop.check_bounds(fake, t)  # type: ignore[attr-defined]
        fake.diverged = lambda t, b: Loop.diverged(fake, t, b)  # type: ignore[attr-defined]
        if path == "python":
            Loop.check(fake, 0.5, 1e6)  # type: ignore[arg-type]
            return
        points = stepper.CPoints(lib, [], [], signals, 1e6, [], [])
        code = points.resolve(points.resolve_handle, 0.5, 0)
        if code != stepper.KEPT:
            assert code == stepper.OUT_OF_BOUND
            points.failed(code, 0.5, lambda t: fake.diverged(t, 1e6))

    for values, culprit in (([0.6e6] * 14, None), ([1.0, float("nan")], "y1"),
                            ([1.0, -2e6, 3.0], "y1"), ([float("inf")], "y0")):
        if culprit is None:
            check(values)  # sum of |values| 8.4e6 > bound, each within it
        else:
            with pytest.raises(DivergenceError, match=rf"component 'c': output '{culprit}'"):
                check(values)
