"""The recording process: reads frames (see :mod:`.frames`) on stdin and writes the MCAP file.

Run as ``python -m hapticfmu.results.sink PATH``. The writer costs ~1.5 us a message; doing it
here, on the other core, keeps it off the closed loop. It ignores SIGINT and SIGTERM (a Ctrl-C
reaches the whole process group): the run process decides when to stop. If the run process
dies without the finish frame, the file is still finalized with every row received, and its
outcome says so.
"""

from __future__ import annotations

import base64
import json
import os
import signal
import sys
from pathlib import Path

import numpy as np

from .frames import APPLIED, BLOCK, FINISH, HEADER, LOG, READY, read_frame
from .live import LiveServer
from .schema import RUN_METADATA
from .writer import RecordingWriter


class _Plan:
    """Which columns of a row each channel takes; writes blocks of rows."""

    def __init__(self, writer: RecordingWriter, header: dict) -> None:
        self.start_ns = header["start_ns"]
        self.step_ns = header["step_ns"]
        self.width = header["row_width"]
        self.channels = []
        recorded: set[int] = set()
        for ch in header["channels"]:
            fields = [(f["name"], f["unit"], f["description"]) for f in ch["fields"]]
            channel_id = writer.add_channel(ch["topic"], ch["schema_name"], fields)
            columns = np.array([1 + f["index"] for f in ch["fields"]], dtype=np.intp)
            recorded.update(columns.tolist())
            self.channels.append((writer.log_function(channel_id), columns, 8 * len(columns)))
        self.recorded = np.array(sorted(recorded), dtype=np.intp)
        writer.add_log_channel()
        for name, data in header["metadata"].items():
            writer.add_metadata(name, data)
        for att in header["attachments"]:
            writer.add_attachment(att["name"], att["media_type"], base64.b64decode(att["data"]))
        self.non_finite = 0

    def write_rows(self, payload: bytes) -> int:
        rows = np.frombuffer(payload, dtype="<f8").reshape(-1, self.width)
        times = (self.start_ns + rows[:, 0].astype(np.int64) * self.step_ns).tolist()
        self.non_finite += int(np.count_nonzero(~np.isfinite(rows[:, self.recorded])))
        # one gather per channel and block; a message is its fields' float64 values (ros1)
        messages = [(log, rows[:, columns].tobytes(), size)
                    for log, columns, size in self.channels]
        for r, time_ns in enumerate(times):  # row by row: log times never decrease
            for log, data, size in messages:
                log(data[r * size:(r + 1) * size], time_ns, None)
        return len(times)


def run(path: Path, stream, ready=None) -> int:
    """Record the frames of ``stream`` to ``path``; ``READY`` goes to ``ready`` once the file
    is open. 0 when the run finished the file, 1 when the stream ended without finishing."""
    frame = read_frame(stream)
    if frame is None:
        return 2  # the run process never started recording: no file
    if frame[0] != HEADER:
        print("hapticfmu recorder: no header frame", file=sys.stderr)
        return 2
    header = json.loads(frame[1])
    writer = RecordingWriter(path)
    server = None
    try:
        plan = _Plan(writer, header)
        if header.get("live") is not None:
            server = LiveServer(writer.context, header["live"], ready or sys.stdout.buffer)
    except Exception:
        writer.close(keep=False)  # the run has not started: no file
        raise
    try:
        if ready is not None:
            ready.write(READY if server is None else READY[:-1] + b" " + server.url.encode()
                        + b"\n")
            ready.flush()
        return _record(writer, plan, stream, server)
    except Exception as exc:
        # Whatever went wrong here, the rows already written stay in a finalized file.
        writer.add_metadata(RUN_METADATA, {"outcome": f"recorder-error: {exc}"})
        writer.close(keep=True)
        raise
    finally:
        if server is not None:  # never left behind: stopped before the file is closed
            server.stop()


def _record(writer: RecordingWriter, plan: _Plan, stream, server: LiveServer | None) -> int:
    rows = 0
    while (frame := read_frame(stream)) is not None:
        kind, payload = frame
        if kind == BLOCK:
            rows += plan.write_rows(payload)
        elif kind == APPLIED:
            if server is not None:
                server.publish(json.loads(payload))
        elif kind == LOG:
            for entry in json.loads(payload):
                writer.write_log(entry["time_ns"], entry["level"], entry["name"],
                                 entry["message"])
        elif kind == FINISH:
            if server is not None:
                server.stop()
            finish = json.loads(payload)
            run_metadata = dict(finish["metadata"])
            run_metadata["non_finite_values"] = str(plan.non_finite)
            writer.add_metadata(RUN_METADATA, run_metadata)
            for name, record in finish.get("records", {}).items():  # timing, tuning
                writer.add_metadata(name, record)
            writer.close(keep=finish["keep"])
            return 0
    writer.add_metadata(RUN_METADATA, {
        "outcome": "recorder-lost-run: the run process ended without finishing the file",
        "rows_received": str(rows),
        "non_finite_values": str(plan.non_finite),
    })
    writer.close(keep=True)
    return 1


def main() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    code = run(Path(sys.argv[1]), sys.stdin.buffer, sys.stdout.buffer)
    sys.stderr.flush()
    os._exit(code)  # the file is closed and in place; the run waits only for this exit


if __name__ == "__main__":
    main()
