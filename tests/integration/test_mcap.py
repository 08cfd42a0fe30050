"""MCAP files that any reader opens well, and the tools around them."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import signal
import subprocess
import sys
from array import array

import pytest

from hapticfmu.results import frames, read, summarize
from hapticfmu.results.sink import run as run_sink

from helpers import ROOT
from helpers.cli import in_process

LAYOUT = ROOT / "foxglove" / "hapticfmu-1dof.json"


# The runs through the command line in this process (its function): a real process stays for
# the kill test below, where only a process shows what a dying run leaves.


@pytest.fixture(scope="module")
def default_run(fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("default") / "run.mcap"
    proc = in_process("run", "--stop-time", "2", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def test_an_independent_reader_sees_the_same_file(default_run, mcap_js):
    js = mcap_js(default_run)
    rec = read(default_run)
    assert js["library"].startswith("foxglove-sdk-python/") and js["profile"] == ""
    assert js["compression"] == ["zstd"] and js["chunkIndexes"] >= 1
    assert js["globalOrder"]  # log_time never decreases through the file
    counts = {ch["topic"]: ch["count"] for ch in js["channels"]}
    assert counts == {**{f"/{c}": 2001 for c in
                         ("operator", "plant", "wall", "controller", "dob", "zoh")},
                      "/tf": 118, "/scene": 118}  # the 3D scene: every 17 ms of 2 s
    assert js["messageCount"] == sum(counts.values())
    assert js["statisticsChannelCounts"] == {t: n for t, n in counts.items() if n}
    for ch in js["channels"]:
        assert ch["timesOnSteps"] and ch["sequenceCounts"] and ch["nondecreasing"], ch["topic"]
        if ch["topic"] == "/log":
            assert ch["schema"] == "foxglove.Log"
            continue
        if ch["topic"] in ("/tf", "/scene"):  # the SDK's own messages (test_scene.py)
            assert ch["schema"].startswith("foxglove.") and ch["encoding"] == "protobuf"
            continue
        component = ch["topic"][1:]
        assert ch["schema"].startswith("hapticfmu.Haptic") and ch["encoding"] == "ros1"
        assert ch["schemaEncoding"] == "ros1msg"
        for name, value in ch["last"].items():  # Foxglove's decoder: the same doubles
            assert value == rec[f"{component}.{name}"][-1]
        for name, value in ch["first"].items():
            assert value == rec[f"{component}.{name}"][0]
        assert set(ch["first"]) == set(ch["last"])  # one key set per channel
    assert js["metadata"] == ["hapticfmu.parameters", "hapticfmu.run"]
    assert "fmu/plant/modelDescription.xml" in js["attachments"]


def test_run_metadata_is_complete(default_run):
    run = read(default_run).metadata["hapticfmu.run"]
    for key in ("scenario", "master", "step_ns", "component_steps_ns", "outcome",
                "wall_clock_start", "wall_clock_end", "command_line", "hapticfmu", "fmpy",
                "pythonfmu", "foxglove_sdk", "python", "fmu_guids", "fmi_versions",
                "non_finite_values"):
        assert run[key], key
    assert run["outcome"] == "completed" and run["non_finite_values"] == "0"
    assert run["fmi_versions"].split()[:2] == ["operator=2.0", "plant=2.0"]
    params = read(default_run).metadata["hapticfmu.parameters"]
    from hapticfmu.signals import parameter_signals
    from orchestrator.supply.build import BUILTIN_FMUS

    expected = sum(len(parameter_signals(BUILTIN_FMUS[key][1].Params)) for key in
                   ("operator", "plant", "wall", "controller", "dob", "zoh"))
    assert len(params) == expected and params["dob.cutoff"] == "30.0"


def test_record_filter_and_decimation(fmus, tmp_path, mcap_js):
    out = tmp_path / "sel.mcap"
    proc = in_process("run", "--stop-time", "1.005", "--record", "plant.*,wall.F",
                   "--record-every", "10", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    rec = read(out)
    assert sorted(rec) == ["plant.v", "plant.x", "plant.x_true", "wall.F"]
    # every 10th point, and the last point of the run always
    assert list(rec.time_ns[:3]) == [0, 10_000_000, 20_000_000]
    assert rec.time_ns[-2:].tolist() == [1_000_000_000, 1_005_000_000]
    js = mcap_js(out)
    assert all(ch["nondecreasing"] for ch in js["channels"])


def test_record_pattern_matching_nothing_is_an_error(fmus, tmp_path):
    proc = in_process("run", "--stop-time", "0.01", "--record", "plnt.*", "-o",
                   str(tmp_path / "x.mcap"))
    assert proc.returncode == 2 and "plnt.*" in proc.stderr and "Traceback" not in proc.stderr
    assert not list(tmp_path.iterdir())


def _header(width: int) -> dict:
    return {"start_ns": 0, "step_ns": 1_000_000, "row_width": width,
            "channels": [{"topic": "/plant", "schema_name": "hapticfmu.HapticPlant",
                          "fields": [{"name": "x", "unit": "m", "description": "x",
                                      "index": 0},
                                     {"name": "v", "unit": "m/s", "description": "v",
                                      "index": 1}]}],
            "metadata": {}, "attachments": []}


def test_non_finite_values_are_kept_and_counted(tmp_path, mcap_js):
    rows = array("d", [0, 0.5, 1.0, 1, math.nan, 2.0, 2, 0.25, math.inf])
    stream = io.BytesIO(frames.encode_json(frames.HEADER, _header(3))
                        + frames.encode(frames.BLOCK, rows.tobytes())
                        + frames.encode_json(frames.FINISH, {"metadata": {"outcome": "x"},
                                                             "keep": True}))
    out = tmp_path / "nan.mcap"
    assert run_sink(out, stream) == 0
    rec = read(out)
    assert rec.metadata["hapticfmu.run"]["non_finite_values"] == "2"
    assert math.isnan(rec["plant.x"][1]) and rec["plant.v"][2] == math.inf
    assert rec["plant.v"][0] == 1.0
    js = mcap_js(out)  # (the reader prints JSON, where infinity is null)
    assert js["channels"][0]["last"] == {"x": 0.25, "v": None}


def test_recorder_finalizes_the_file_when_the_run_process_is_killed(
        fmus, tmp_path, recording_under_way, wait_for):
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "run", "--stop-time", "1000", "-o", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=os.environ.copy())
    assert recording_under_way(out)  # a first chunk of points written
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=600)
    assert wait_for(out.exists, tmp_path)  # put in place by the recording process
    info = summarize(out)  # has a summary: finalized by the recording process
    run = info["metadata"]["hapticfmu.run"]
    assert run["outcome"].startswith("recorder-lost-run")
    counts = {c["topic"]: c["messages"] for c in info["channels"]
              if c["topic"] not in ("/log", "/tf", "/scene")}
    assert len(set(counts.values())) == 1 and min(counts.values()) > 100


def test_export_csv_round_trips_exactly(default_run, tmp_path):
    proc = in_process("export", str(default_run), "--csv", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    rec = read(default_run)
    with open(tmp_path / "plant.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time [s]", "x [m]", "v [m/s]", "x_true [m]"]
    assert [float(r[1]) for r in rows[1:]] == rec["plant.x"].tolist()
    assert len(list(tmp_path.glob("*.csv"))) == 6


def test_plot_writes_a_png_with_one_axis_per_unit(default_run, tmp_path):
    out = tmp_path / "fig.png"
    proc = in_process("plot", str(default_run), "plant.x", "wall.F", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    proc = in_process("plot", str(default_run), "plant.q", "-o", str(out))
    assert proc.returncode == 2 and "plant.q" in proc.stderr and "Traceback" not in proc.stderr


def test_plot_defaults_to_the_x_axis_of_a_six_dof_recording(fmus, tmp_path):
    run6, only_v = tmp_path / "six.mcap", tmp_path / "v.mcap"
    proc = in_process("run", "paper6-typical", "--stop-time", "0.01", "-o", str(run6))
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "six.png"
    proc = in_process("plot", str(run6), "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert in_process("run", "--stop-time", "0.01", "--record", "plant.v", "-o",
                   str(only_v)).returncode == 0
    proc = in_process("plot", str(only_v), "-o", str(out))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "records none of the default signals" in proc.stderr and "plant.v" in proc.stderr


def test_inspect_shows_rates_and_outcome(default_run):
    proc = in_process("inspect", str(default_run))
    assert proc.returncode == 0
    assert "1000" in proc.stdout and "outcome: completed" in proc.stdout


def test_foxglove_layout_plots_signals_that_a_run_records(default_run):
    layout = json.loads(LAYOUT.read_text())
    rec = read(default_run)
    paths = [p["value"] for panel in layout["configById"].values()
             for p in panel.get("paths", []) if not p["value"].startswith("/timing.")]
    # (/timing: a paced run's, checked on one by tests/integration/test_foxglove.py)
    assert paths
    for path in paths:
        topic, _, field = path.lstrip("/").partition(".")
        assert f"{topic}.{field}" in rec, path


def test_fields_apart_in_the_row_are_recorded_as_they_were(fmus, tmp_path):
    """plant.x_x and plant.x_z are not adjacent in the signal row: the recording process
    gathers them (the other path slices adjacent fields); both read back bit for bit."""
    some, every = tmp_path / "some.mcap", tmp_path / "all.mcap"
    for out, extra in ((some, ["--record", "plant.x_x,plant.x_z,wall.F_rz"]), (every, [])):
        proc = in_process("run", "paper6-typical", "--stop-time", "0.05", *extra, "-o", str(out))
        assert proc.returncode == 0, proc.stderr
    picked, full = read(some), read(every)
    assert sorted(picked) == ["plant.x_x", "plant.x_z", "wall.F_rz"]
    for key in picked:
        assert picked[key].tobytes() == full[key].tobytes() and picked[key].any(), key
