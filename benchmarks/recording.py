"""What recording costs: the writer and encoding chosen, and the closed loop with and without it.

Usage: python benchmarks/recording.py [--repeat N] [--scenario NAME ...] [--scene-rate HZ]

- encodings and writers, per 6-DOF row (seven messages of 6 to 24 float64 fields, random
  values): JSON text or ROS 1 messages, through the pure-Python `mcap` writer or the Foxglove
  SDK's (Rust) writer, the one the recording process uses;
- per scenario, paired runs side by side (bare, then with the MCAP recorder): the closed loop's
  time and the whole ``simulate`` (the recording process's start and its finished file
  included), as the median of the paired ratios, robust to the shared machine's drift; the
  recorder draws the device's 3D scene at ``--scene-rate`` (60 Hz, as ``hapticfmu run``).
"""

from __future__ import annotations

import argparse
import io
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from hapticfmu.results.writer import RecordingWriter
from orchestrator import McapRecorder, prepare, simulate

WIDTHS = (6, 24, 12, 6, 12, 18, 6)
ROWS = 10_000


def template(n: int) -> str:
    return "{" + ",".join(f'"f{j}":%r' for j in range(n)) + "}"


def python_writer(rows: np.ndarray, ros1: bool) -> float:
    from mcap.writer import CompressionType, Writer

    writer = Writer(io.BytesIO(), compression=CompressionType.ZSTD)
    writer.start()
    offsets = np.cumsum((0, *WIDTHS)).tolist()
    channels = []
    for i, n in enumerate(WIDTHS):
        schema = writer.register_schema(f"s{i}", "ros1msg" if ros1 else "jsonschema", b"")
        channels.append((writer.register_channel(f"/c{i}", "ros1" if ros1 else "json", schema),
                         template(n), offsets[i], offsets[i + 1]))
    data, size = rows.tobytes(), rows.shape[1] * 8
    start = time.perf_counter()
    for k in range(len(rows)):
        values = rows[k].tolist()
        for channel, text, a, b in channels:
            payload = (data[k * size + 8 * a:k * size + 8 * b] if ros1
                       else (text % tuple(values[a:b])).encode())
            writer.add_message(channel, log_time=k, data=payload, publish_time=k, sequence=k)
    writer.finish()
    return (time.perf_counter() - start) / len(rows) * 1e6


def sdk_writer(rows: np.ndarray, ros1: bool, path: Path) -> float:
    offsets = np.cumsum((0, *WIDTHS)).tolist()
    with RecordingWriter(path) as writer:
        channels = []
        for i, n in enumerate(WIDTHS):
            fields = [(f"f{j}", "1", "") for j in range(n)]
            log = writer.log_function(writer.add_channel(f"/c{i}", f"s{i}", fields))
            if not ros1:  # the same SDK writer, given JSON text on a JSON channel
                from foxglove import Channel

                log = Channel(f"/j{i}", message_encoding="json",
                              context=writer.context).base.log
            channels.append((log, template(n), offsets[i], offsets[i + 1]))
        data, size = rows.tobytes(), rows.shape[1] * 8
        start = time.perf_counter()
        for k in range(len(rows)):
            values = rows[k].tolist()
            for log, text, a, b in channels:
                log(data[k * size + 8 * a:k * size + 8 * b] if ros1
                    else (text % tuple(values[a:b])).encode(), k, None)
        elapsed = time.perf_counter() - start
    return elapsed / len(rows) * 1e6


def recorder(out: Path, scene_hz: float) -> McapRecorder:
    made = McapRecorder(out)
    made.scene_hz = scene_hz
    return made


def paired(scenario: str, stop_time: float, repeat: int, out: Path, scene_hz: float) -> None:
    system = prepare(scenario, stop_time=stop_time)
    runs: dict[str, list[float]] = {k: [] for k in ("bare", "rec", "bare_all", "rec_all")}
    for _ in range(repeat):
        for key, observers in (("bare", []), ("rec", [recorder(out, scene_hz)])):
            start = time.perf_counter()
            result = simulate(system, observers)
            runs[f"{key}_all"].append(time.perf_counter() - start)
            runs[key].append(result.loop_seconds / result.steps * 1e6)
    loop = statistics.median(r / b for r, b in zip(runs["rec"], runs["bare"]))
    whole = statistics.median(r / b for r, b in zip(runs["rec_all"], runs["bare_all"]))
    print(f"{scenario} ({stop_time:g} s, scene {scene_hz:g} Hz, median of {repeat} pairs): "
          f"closed loop "
          f"{statistics.median(runs['bare']):.1f} us/step bare, "
          f"{statistics.median(runs['rec']):.1f} recorded; recording costs {loop - 1:+.1%} "
          f"of the closed loop (goal <= 5 %), {whole - 1:+.1%} of the whole simulate")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--scenario", nargs="*", default=["paper-proposed", "paper6-proposed"])
    parser.add_argument("--scene-rate", type=float, default=60.0)
    args = parser.parse_args()
    rows = np.random.default_rng(1).normal(size=(ROWS, sum(WIDTHS)))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "r.mcap"
        for label, us in (("JSON, pure-Python mcap writer", python_writer(rows, False)),
                          ("ROS 1, pure-Python mcap writer", python_writer(rows, True)),
                          ("JSON, Foxglove SDK writer", sdk_writer(rows, False, out)),
                          ("ROS 1, Foxglove SDK writer (used)", sdk_writer(rows, True, out))):
            print(f"6-DOF row of 7 messages, {label:34s}: {us:6.1f} us")
        for scenario in args.scenario:
            paired(scenario, 20.0 if scenario.startswith("paper-") else 5.0, args.repeat, out,
                   args.scene_rate)


if __name__ == "__main__":
    main()
