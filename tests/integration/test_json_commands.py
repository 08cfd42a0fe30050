"""``--json`` on run, check, inspect and sweep: the numbers the text shows, at full precision,
parsed and checked against the text's rounded ones."""

from __future__ import annotations

import json
import re

import pytest

from helpers import cli


@pytest.fixture
def in_process(fmus, tmp_path):
    """``hapticfmu`` in this process (tests/helpers/cli.py): the text and the JSON are
    run_command's; the failed run's exit 4 keeps the real entry point."""
    return lambda *args: cli.in_process(*args, cwd=tmp_path)


def _numbers(line: str) -> list[float]:
    return [float(n) for n in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", line)]


def test_run_json_is_the_summary_at_full_precision(in_process, tmp_path):
    args = ("run", "paper-typical", "--stop-time", "0.3")
    text = in_process(*args, "-o", str(tmp_path / "t.mcap"))
    proc = in_process(*args, "-o", str(tmp_path / "j.mcap"), "--json")
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    report = json.loads(proc.stdout)
    lines = dict(line.split(": ", 1) for line in text.stdout.splitlines()[1:])
    finals = dict(item.split(" = ") for item in lines["final"].split(", "))
    for name, shown in finals.items():
        assert f"{report['final'][name]:.6g}" == shown, name
    assert report["verdict"] == lines["verdict"] == "stable"
    assert report["linear_verdict"] == lines["linear model"]
    assert report["results"] == str(tmp_path / "j.mcap") and report["state"] is None
    assert (report["scenario"], report["steps"], report["steps_completed"]) == (
        "paper-typical", 300, 300)
    assert (report["end_time_s"], report["step_s"], report["master"], report["outcome"]) == (
        0.3, 0.001, "gauss-seidel", "completed")
    assert report["real_time_factor"] == pytest.approx(0.3 / report["loop_seconds"], rel=1e-9)
    assert report["timing"] is None


def test_a_failed_runs_json_says_how_it_ended(in_process, tmp_path):
    proc = in_process("run", "paper-typical", "--set", "wall.K=20000", "-o",
                      str(tmp_path / "d.mcap"), "--json")
    assert proc.returncode == 4
    report = json.loads(proc.stdout)
    assert report["outcome"].startswith("diverged: component 'wall': output 'F'")
    assert report["steps"] == 2400 and report["end_time_s"] == 2.4
    assert report["real_time_factor"] is None and report["verdict"].startswith("unstable")
    assert proc.stderr.startswith("hapticfmu: error: component 'wall'")


def test_check_json_holds_what_was_checked(in_process):
    text = in_process("check", "paper-typical").stdout
    report = json.loads(in_process("check", "paper-typical", "--json").stdout)
    assert text.startswith(f"{report['source']}: ok: {len(report['components'])} components, "
                           f"{report['connections']} connections, {report['master']}, step "
                           f"{report['step_s']:g} s, {report['start_time_s']:g} to "
                           f"{report['stop_time_s']:g} s; evaluation order "
                           f"{' -> '.join(report['evaluation_order'])}")
    assert report["components"] == ["operator", "plant", "wall", "controller", "dob", "zoh"]


def test_inspect_json_holds_the_channels_and_metadata(in_process, tmp_path):
    out = tmp_path / "r.mcap"
    assert in_process("run", "paper-typical", "--stop-time", "0.2", "-o", str(out)).returncode \
        == 0
    text = in_process("inspect", str(out)).stdout
    report = json.loads(in_process("inspect", str(out), "--json").stdout)
    plant = next(c for c in report["channels"] if c["topic"] == "/plant")
    assert plant["messages"] == 201 and plant["rate_hz"] == 1000.0
    assert plant["fields"] == ["x", "v", "x_true"] and plant["schema"] == "hapticfmu.HapticPlant"
    assert report["outcome"] == "completed" and f"outcome: {report['outcome']}" in text
    assert f"time: 0 s to {report['end_time_s']:g} s" in text and report["end_time_s"] == 0.2
    assert f"), {report['messages']} messages" in text
    run = report["metadata"]["hapticfmu.run"]
    assert run["scenario"] == "paper-typical" and f"  scenario = {run['scenario']}" in text


def test_sweep_json_holds_every_row_at_full_precision(in_process, tmp_path):
    args = ("sweep", "paper-typical", "--set-grid", "wall.K=200,400", "--stop-time", "0.5",
            "-j", "1")
    text = in_process(*args).stdout
    proc = in_process(*args, "--json", "-o", str(tmp_path / "t.csv"))
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["points"] == 2 and report["table"] == str(tmp_path / "t.csv")
    shown = [_numbers(line) for line in text.splitlines() if line.startswith("│")]
    for row, numbers in zip(report["rows"], shown, strict=True):
        assert [float(f"{row[c]:.6g}") for c in report["columns"][:-1]] == numbers
        assert row["error"] == "" and row["unsettled"] is True  # 0.5 s: x still moving
    assert "note: overshoot of 2 of 2 points read from an x that had not settled" in text
