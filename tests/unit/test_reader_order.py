"""``hapticfmu.results.read`` takes a file written in time order as it lies, which is then
what mcap's sorted reading gives, bit for bit (logs, units and the order of each included),
and sorts a file that is not."""

from __future__ import annotations

import json
import random
import struct
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from hapticfmu.results import read
from hapticfmu.results.reader import _collect
from hapticfmu.results.schema import (
    JSON_ENCODING,
    LOG_SCHEMA_NAME,
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    log_schema,
    output_schema,
)

STEPS = 40


def _messages() -> list[tuple[str, int, bytes]]:
    """(topic, log time [ns], data) of two components and a log, in time order; ties within
    a step between channels, as a recorder writes them."""
    out = []
    for k in range(STEPS):
        t = k * 1_000_000
        out.append(("/plant", t, struct.pack("<2d", 1e-3 * k, np.sin(k))))
        out.append(("/wall", t, struct.pack("<d", -0.5 * k)))
        if k % 7 == 3:
            out.append(("/log", t, json.dumps({"level": 3, "name": "wall",
                                               "message": f"at step {k}"}).encode()))
    return out


def _write(path: Path, messages: list[tuple[str, int, bytes]]) -> Path:
    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=256)  # many chunks
        writer.start()
        plant = writer.register_schema("plant", SCHEMA_ENCODING, output_schema(
            [("x", "m", "position"), ("v", "m/s", "velocity")]))
        wall = writer.register_schema("wall", SCHEMA_ENCODING, output_schema(
            [("F", "N", "force")]))
        log = writer.register_schema(LOG_SCHEMA_NAME, "jsonschema", log_schema())
        ids = {"/plant": writer.register_channel("/plant", MESSAGE_ENCODING, plant),
               "/wall": writer.register_channel("/wall", MESSAGE_ENCODING, wall),
               "/log": writer.register_channel("/log", JSON_ENCODING, log)}
        for topic, t, data in messages:
            writer.add_message(ids[topic], log_time=t, data=data, publish_time=t)
        writer.finish()
    return path


def _reading(path: Path, ordered: bool):
    with open(path, "rb") as f:
        return _collect(make_reader(f), ordered=ordered)


def _same(a, b) -> bool:
    """Two readings alike, each dict in the same order, the rows bit for bit."""
    (cols_a, *rest_a), (cols_b, *rest_b) = a, b
    return ([list(d.items()) for d in (rest_a[0], rest_a[2], rest_a[3])] ==
            [list(d.items()) for d in (rest_b[0], rest_b[2], rest_b[3])]
            and rest_a[1] == rest_b[1] and list(cols_a) == list(cols_b)
            and all(np.array_equal(np.vstack(cols_a[c]), np.vstack(cols_b[c])) for c in cols_a))


def test_a_file_in_time_order_is_read_as_it_lies_as_mcap_would_sort_it(tmp_path):
    path = _write(tmp_path / "in-order.mcap", _messages())
    as_it_lies = _reading(path, ordered=False)
    assert as_it_lies is not None and _same(as_it_lies, _reading(path, ordered=True))
    rec = read(path)
    assert list(rec.signals) == ["plant.x", "plant.v", "wall.F"]
    assert np.array_equal(rec["plant.v"], np.sin(np.arange(STEPS)))
    assert rec.units == {"plant.x": "m", "plant.v": "m/s", "wall.F": "N"}
    assert [e.message for e in rec.log] == [f"at step {k}" for k in range(STEPS) if k % 7 == 3]


def test_a_file_out_of_time_order_is_sorted(tmp_path):
    messages = _messages()
    in_order = read(_write(tmp_path / "in-order.mcap", messages))
    shuffled = messages[:]
    random.Random(1).shuffle(shuffled)
    path = _write(tmp_path / "shuffled.mcap", shuffled)
    assert _reading(path, ordered=False) is None  # mcap's sorted reading instead
    rec = read(path)
    assert sorted(rec.signals) == sorted(in_order.signals)
    for name in rec.signals:
        assert np.array_equal(rec[name], in_order[name])
    assert np.array_equal(rec.time_ns, in_order.time_ns) and rec.log == in_order.log
