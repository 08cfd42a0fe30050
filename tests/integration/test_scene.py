"""The device as a 3D scene (/tf, /scene), in a real recording: the drawn legs are the plant's
own legs, the frames follow the recorded pose, and each layout's 3D panel finds its topics."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hapticfmu.models.stewart_layout import Geometry, joint_coordinates
from hapticfmu.results import read, summarize
from hapticfmu.results.scene_reader import in_world, read_scene

from helpers.cli import in_process

FOXGLOVE = Path(__file__).resolve().parents[2] / "foxglove"
TWISTED = ("--set", "operator.amplitude_y=1.5", "--set", "operator.amplitude_rx=0.04",
           "--set", "operator.amplitude_rz=0.06")  # the platform moves and turns off its axes


@pytest.fixture(scope="module")
def six_dof(fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("scene") / "six.mcap"
    proc = in_process("run", "paper6-proposed", *TWISTED, "--stop-time", "0.5", "-o", str(out),
                      cwd=out.parent)
    assert proc.returncode == 0, proc.stderr
    return out


def test_the_drawn_legs_are_the_plants_own_legs(six_dof):
    rec, frames = read(six_dof), read_scene(six_dof)
    assert len(frames) == 30  # every 17 ms of 0.5 s: at most 60 a simulated second
    assert np.diff([f.time_ns for f in frames]).tolist() == [17_000_000] * 29
    p = {k: float(v) for k, v in rec.metadata["hapticfmu.parameters"].items()
         if k.startswith(("plant.base_", "plant.platform_", "plant.home_"))}
    _, anchors = joint_coordinates(Geometry(p["plant.base_radius"], p["plant.platform_radius"],
                                            p["plant.base_half_angle"],
                                            p["plant.platform_half_angle"],
                                            p["plant.home_height"]))
    turned = 0.0
    for frame in frames:
        k = int(np.searchsorted(rec.time_ns, frame.time_ns))
        assert rec.time_ns[k] == frame.time_ns
        legs = frame.entities["legs"]
        (line,) = legs.lines
        ends = [in_world(frame, legs.frame_id, (q.x, q.y, q.z)) for q in line.points]
        for i in range(6):
            base, top = ends[2 * i], ends[2 * i + 1]
            assert math.dist(base, top) == pytest.approx(rec[f"plant.l_{i + 1}"][k], abs=1e-9)
            # the platform's transform takes its joint to the leg's end
            joint = in_world(frame, "platform", anchors[i])
            assert math.dist(joint, top) < 1e-12
        turned = max(turned, abs(rec["plant.x_rz"][k]), abs(rec["plant.x_rx"][k]))
    assert turned > 1e-3  # rad: the check saw a turned platform, not only the home pose


def test_the_forces_are_drawn_along_the_recorded_forces(six_dof):
    from hapticfmu.results.scene import ARROW_M_PER_N
    from hapticfmu.results.scene_reader import _rotate

    rec, frame = read(six_dof), read_scene(six_dof)[-1]
    k = int(np.searchsorted(rec.time_ns, frame.time_ns))
    hand, wall = frame.entities["forces"].arrows
    for arrow, name in ((hand, "operator.F"), (wall, "wall.F")):
        q = arrow.pose.orientation
        drawn = _rotate((q.x, q.y, q.z, q.w), (arrow.shaft_length + arrow.head_length, 0, 0))
        force = [rec[f"{name}_{a}"][k] for a in "xyz"]
        assert drawn == pytest.approx([f * ARROW_M_PER_N for f in force], abs=1e-12)


def test_the_1dof_handle_is_at_the_recorded_position(fmus, tmp_path):
    out = tmp_path / "one.mcap"
    assert in_process("run", "paper-typical", "--stop-time", "0.3", "--scene-rate", "10", "-o",
                      str(out), cwd=tmp_path).returncode == 0
    rec, frames = read(out), read_scene(out)
    assert [f.time_ns for f in frames] == [k * 100_000_000 for k in range(4)]  # 0 .. 0.3 s
    for frame in frames:
        k = int(np.searchsorted(rec.time_ns, frame.time_ns))
        assert frame.transforms["handle"] == ("world", (rec["plant.x"][k], 0.0, 0.0),
                                              (0.0, 0.0, 0.0, 1.0))
    none = tmp_path / "none.mcap"
    assert in_process("run", "paper-typical", "--stop-time", "0.1", "--scene-rate", "0", "-o",
                      str(none), cwd=tmp_path).returncode == 0
    assert read_scene(none) == [] and "/scene" not in {c["topic"] for c in
                                                        summarize(none)["channels"]}


@pytest.mark.parametrize("name, follow", [("hapticfmu-6dof.json", "base"),
                                          ("hapticfmu-1dof.json", "world")])
def test_each_layouts_3d_panel_finds_its_scene(name, follow, six_dof, tmp_path):
    layout = json.loads((FOXGLOVE / name).read_text())
    panel = layout["configById"]["3D!device"]
    assert {"3D!device", "Parameters!live", "Plot!timing"} <= set(layout["configById"])
    if follow == "base":
        recording = six_dof
    else:
        recording = tmp_path / "one.mcap"
        assert in_process("run", "paper-typical", "--stop-time", "0.1", "-o",
                          str(recording), cwd=tmp_path).returncode == 0
    topics = {c["topic"]: c["schema"] for c in summarize(recording)["channels"]}
    assert all(topics.get(t) == "foxglove.SceneUpdate" for t in panel["topics"]), topics
    assert topics["/tf"] == "foxglove.FrameTransforms"
    frame = read_scene(recording)[0]
    named = set(frame.transforms) | {parent for parent, _, _ in frame.transforms.values()}
    assert panel["followTf"] == follow and follow in named
    assert {e.frame_id for e in frame.entities.values()} <= named
