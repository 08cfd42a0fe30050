"""A recording reads back the same whether its messages lie in time order in the file (what we
write: read in the file's order) or not (another writer's: read merged by log time)."""

from __future__ import annotations

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from hapticfmu.results import read
from orchestrator import McapRecorder


def _reversed_copy(source, target) -> None:
    """Every message of ``source`` written to ``target`` latest first, with its metadata."""
    with open(source, "rb") as f:
        reader = make_reader(f)
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
    with open(target, "wb") as out:
        writer = Writer(out)
        writer.start()
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reversed(messages):
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding,
                                                            schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding,
                    schemas[schema.id] if schema is not None else 0)
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time)
        for name, values in metadata:
            writer.add_metadata(name, values)
        writer.finish()


def test_a_recording_out_of_time_order_reads_as_the_one_in_order(simulate_scenario, tmp_path):
    ours, theirs = tmp_path / "run.mcap", tmp_path / "reversed.mcap"
    arrays, _, _ = simulate_scenario("paper-proposed", stop_time=0.05,
                                     observers=[McapRecorder(ours)])
    _reversed_copy(ours, theirs)
    in_order, reversed_ = read(ours), read(theirs)
    for key, values in arrays.items():
        np.testing.assert_array_equal(in_order[key], values)  # bit-identical
        np.testing.assert_array_equal(reversed_[key], values)
    np.testing.assert_array_equal(reversed_.time_ns, np.arange(51) * 1_000_000)
    assert set(reversed_) == set(in_order) == set(arrays)
    assert (reversed_.log, reversed_.units, reversed_.metadata) == \
        (in_order.log, in_order.units, in_order.metadata)
