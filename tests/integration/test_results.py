"""The MCAP file of a run reads back to exactly what the master saw."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader

from hapticfmu.results import read, summarize
from hapticfmu.results.reader import ResultsFileError
from orchestrator import McapRecorder


def test_mcap_round_trip_is_bit_identical(simulate_scenario, tmp_path):
    path = tmp_path / "run.mcap"
    arrays, t, result = simulate_scenario("paper-proposed", stop_time=1.0,
                                          observers=[McapRecorder(path)])
    rec = read(path)
    assert set(rec) == set(arrays)
    for key, values in arrays.items():
        np.testing.assert_array_equal(rec[key], values)  # bit-identical
    np.testing.assert_array_equal(rec.time_ns, np.arange(1001) * 1_000_000)
    assert rec["wall.F"][-1] == result.final["wall.F"]
    run = rec.metadata["hapticfmu.run"]
    assert run["outcome"] == "completed" and run["master"] == "gauss-seidel"
    assert rec.metadata["hapticfmu.parameters"]["controller.Bc"] == "3.0"


def test_mcap_layout_one_channel_per_component_with_units(simulate_scenario, tmp_path):
    path = tmp_path / "run.mcap"
    simulate_scenario("paper-typical", stop_time=0.01, observers=[McapRecorder(path)])
    info = summarize(path)
    topics = {ch["topic"]: ch["messages"] for ch in info["channels"]}
    assert topics == {**{f"/{c}": 11 for c in
                         ("operator", "plant", "zoh", "dob", "wall", "controller")}}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.chunk_indexes and summary.statistics.message_count == 66
        schema = next(s for s in summary.schemas.values() if s.name == "hapticfmu.HapticPlant")
        assert schema.encoding == "ros1msg" and b"float64 x  # " in schema.data
        assert schema.data.splitlines()[0].endswith(b"[m]")
        for _, channel, message in reader.iter_messages():
            assert message.log_time == message.publish_time
            if channel.topic != "/log":  # a channel's messages count from 1
                assert message.sequence == message.log_time // 1_000_000 + 1
    assert "scenario/paper-typical.toml" in info["attachments"]


def test_reading_a_non_mcap_file_names_the_file(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_text("not mcap")
    with pytest.raises(ResultsFileError, match="bad.mcap"):
        read(bad)
