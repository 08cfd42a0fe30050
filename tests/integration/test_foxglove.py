"""The Foxglove layouts in foxglove/ show what a real recording of their loop holds.

Every string in a layout that starts with "/" is a Foxglove message path: "/topic" (the Log
panel's topic) or "/topic.field" (a Plot series), which may end in one of Foxglove's math
modifiers ("/plant.F_xd_x.@negative"). Each must name a channel of a recording of the layout's
loop and, for a field, a numeric field of that channel's schema with a value at every step.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from hapticfmu.results import Recording, read
from hapticfmu.results.schema import schema_fields

from helpers import ROOT
from helpers.cli import in_process

FOXGLOVE = ROOT / "foxglove"

# The loop each layout is made for: the scenario recorded to check it.
LOOP = {"hapticfmu-1dof.json": "paper-proposed", "hapticfmu-6dof.json": "paper6-proposed"}

# What each layout is for, beyond resolving: the signals a haptics engineer looks at.
MUST_SHOW = {
    "hapticfmu-1dof.json": {"/plant.x", "/operator.F", "/wall.F", "/dob.d_hat", "/zoh.F",
                              "/log"},
    "hapticfmu-6dof.json": {"/plant.x_x", "/plant.v_x", "/wall.F_x", "/operator.F_x",
                            "/dob.d_hat_x", "/plant.F_xd_x.@negative", "/plant.x_ry",
                            "/plant.x_z", *(f"/plant.l_{leg}" for leg in range(1, 7)), "/log"},
}

# Foxglove's Plot math modifiers (its mathFunctions, and @derivative).
MATH_MODIFIERS = {"abs", "acos", "asin", "atan", "ceil", "cos", "log", "log1p", "log2", "log10",
                  "round", "sign", "sin", "sqrt", "tan", "trunc", "negative", "deg2rad",
                  "rad2deg", "derivative"}
APPLY = {"negative": np.negative, "abs": np.abs, "rad2deg": np.rad2deg, "deg2rad": np.deg2rad}

PATH = re.compile(r"/(?P<topic>\w+)(?:\.(?P<field>[A-Za-z_]\w*))?(?:\.@(?P<modifier>\w+))?")

STOP_TIME = "0.2"


@dataclass
class Recorded:
    """A recording as Foxglove sees it (channels and their schemas' fields) and as read() does."""

    channels: dict[str, tuple[str, set[str]]]  # topic -> (schema name, field names)
    rec: Recording


def channels_of(path: Path) -> dict[str, tuple[str, set[str]]]:
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None, path
    out = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        if schema.encoding == "ros1msg":
            fields = {name for name, _ in schema_fields(schema.data)}
        elif schema.encoding == "protobuf":  # the 3D scene's: a whole message, no plotted field
            fields = set()
        else:
            fields = set(json.loads(schema.data).get("properties", {}))
        out[channel.topic] = (schema.name, fields)
    # The writer records a channel with its first message: /log, when nothing logged, is
    # Foxglove's Log panel's topic all the same (it shows it the moment a message comes).
    out.setdefault("/log", ("foxglove.Log", set()))
    return out


@pytest.fixture(scope="module")
def recorded(fmus, tmp_path_factory) -> dict[str, Recorded]:
    """Each layout's loop run by the command line (in this process), every signal recorded."""
    where = tmp_path_factory.mktemp("foxglove")
    out = {}
    for scenario in sorted(set(LOOP.values())):
        mcap = where / f"{scenario}.mcap"
        proc = in_process("run", scenario, "--stop-time", STOP_TIME, "--realtime", "20", "-o",
                          str(mcap), cwd=where)  # paced: /timing as a live run has it
        assert proc.returncode == 0, proc.stderr
        out[scenario] = Recorded(channels_of(mcap), read(mcap))
    return out


def load(name: str) -> dict[str, Any]:
    return json.loads((FOXGLOVE / name).read_text())


def message_paths(node: Any) -> Iterator[str]:
    """Every string in the layout that looks like a message path (or topic): it starts with /."""
    if isinstance(node, dict):
        for value in node.values():
            yield from message_paths(value)
    elif isinstance(node, list):
        for value in node:
            yield from message_paths(value)
    elif isinstance(node, str) and node.startswith("/"):
        yield node


def plot_panels(layout: dict[str, Any]) -> dict[str, list[str]]:
    return {panel_id: [series["value"] for series in config.get("paths", [])]
            for panel_id, config in layout["configById"].items() if panel_id.startswith("Plot!")}


def why_unresolved(path: str, recorded: Recorded) -> str | None:
    """None if Foxglove finds `path` in the recording, else what is missing."""
    match = PATH.fullmatch(path)
    if match is None:
        return "not of the form /topic[.field][.@modifier]"
    topic, field, modifier = "/" + match["topic"], match["field"], match["modifier"]
    if topic not in recorded.channels:
        return f"no channel {topic}"
    if field is None:
        return "a modifier on a bare topic" if modifier else None
    schema, fields = recorded.channels[topic]
    if field not in fields:
        return f"{topic} ({schema}) has no field {field!r}"
    if modifier is not None and modifier not in MATH_MODIFIERS:
        return f"Foxglove has no math modifier @{modifier}"
    values = recorded.rec.get(f"{match['topic']}.{field}")
    if values is None or len(values) != len(recorded.rec.time) or not np.isfinite(values).all():
        return "not a number at every recorded step"
    return None


def unresolved(paths: list[str], recorded: Recorded) -> list[tuple[str, str]]:
    return [(path, why) for path in paths if (why := why_unresolved(path, recorded))]


def evaluate(path: str, rec: Recording) -> np.ndarray:
    """The series Foxglove plots for `path`."""
    match = PATH.fullmatch(path)
    assert match is not None and match["field"], path
    values = rec[f"{match['topic']}.{match['field']}"]
    return APPLY[match["modifier"]](values) if match["modifier"] else values


def test_every_layout_is_checked_against_a_loop():
    assert sorted(p.name for p in FOXGLOVE.glob("*.json")) == sorted(LOOP)


@pytest.mark.parametrize("name", sorted(LOOP))
def test_layout_is_whole(name):
    layout = load(name)
    for key in ("configById", "globalVariables", "userNodes", "playbackConfig", "layout"):
        assert key in layout, key

    def leaves(node):
        if isinstance(node, str):
            return [node]
        assert node["direction"] in ("row", "column")
        return leaves(node["first"]) + leaves(node["second"])

    placed = leaves(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"])  # every panel placed once, none missing
    plots = plot_panels(layout)
    assert len(plots) >= 2 and all(plots.values()), plots  # no empty Plot panel
    for panel_id, paths in plots.items():
        for path in paths:  # a Plot series is a field; a bare topic plots nothing
            match = PATH.fullmatch(path)
            assert match is not None and match["field"], (panel_id, path)
    logs = [config for panel_id, config in layout["configById"].items()
            if panel_id.startswith("RosOut!")]
    assert [config.get("topicToRender") for config in logs] == ["/log"]


@pytest.mark.parametrize("name", sorted(LOOP))
def test_every_message_path_resolves_in_a_recording_of_its_loop(name, recorded):
    paths = list(message_paths(load(name)))
    assert len(paths) >= 5, paths  # an empty layout would pass the check below
    assert MUST_SHOW[name] <= set(paths), MUST_SHOW[name] - set(paths)
    assert unresolved(paths, recorded[LOOP[name]]) == []
    assert recorded[LOOP[name]].channels["/log"][0] == "foxglove.Log"


@pytest.mark.parametrize("name", sorted(LOOP))
def test_a_layout_shows_nothing_of_the_other_loop(name, recorded):
    """The check above fails where it should: the 1-DOF layout on a 6-DOF recording (the
    problem this layout set fixes) leaves every plot empty, and the other way round."""
    for scenario in set(LOOP.values()) - {LOOP[name]}:
        other = recorded[scenario]
        plots = plot_panels(load(name))
        for panel_id, paths in plots.items():
            if all(path.startswith("/timing.") for path in paths):
                continue  # the pacer's, the same in every loop
            assert len(unresolved(paths, other)) == len(paths), (panel_id, scenario)
        assert unresolved(list(message_paths(load(name))), other)


def test_the_1dof_layout_on_a_6dof_recording_names_what_is_missing(recorded):
    missing = dict(unresolved(list(message_paths(load("hapticfmu-1dof.json"))),
                              recorded["paper6-proposed"]))
    assert missing["/plant.x"] == "/plant (hapticfmu.HapticPlant6) has no field 'x'"
    assert missing["/wall.F"] == "/wall (hapticfmu.HapticWall6) has no field 'F'"
    assert "/log" not in missing  # the log topic is the same in both loops


def test_6dof_dob_panel_overlays_the_estimate_and_the_truth(recorded):
    """d_hat estimates -F_xd (docs/scenarios.md, "The 6-DOF device"): the panel's two series
    meet once the 60 Hz observer has settled, which they would not without the .@negative."""
    rec = recorded["paper6-proposed"].rec
    estimate, truth = (evaluate(path, rec) for path in
                       plot_panels(load("hapticfmu-6dof.json"))["Plot!x_dob"])
    settled = rec.time >= 0.1
    assert np.abs(estimate - truth)[settled].max() < 1e-3  # N
    assert np.abs(estimate - rec["plant.F_xd_x"])[settled].min() > 0.9  # the raw F_xd: ~1 N off
