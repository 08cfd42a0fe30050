"""The recording process: reads frames (see :mod:`.frames`) on stdin and writes the MCAP file.

Run as ``python -m hapticfmu.results.sink PATH``. The writer costs ~1.5 us a message; doing it
here, on the other core, keeps it off the closed loop. It ignores SIGINT and SIGTERM (a Ctrl-C
reaches the whole process group): the run process decides when to stop. If the run process
dies without the finish frame, the file is still finalized with every row received, and its
outcome says so.
"""

from __future__ import annotations

import base64
import contextlib
import json
import math
import os
import signal
import struct
import sys
from collections.abc import Callable
from operator import itemgetter
from pathlib import Path
from typing import Any

from ..errors import HapticFmuError
from .errors import ResultsWriteError
from .frames import APPLIED, BLOCK, FINISH, HEADER, LOG, READY, read_frame
from .live import LiveServer
from .scene import scene_for
from .schema import RUN_METADATA
from .sdklog import SdkLog
from .writer import RecordingWriter


class _Plan:
    """Which columns of a row each channel takes; writes blocks of rows.

    No numpy here: importing it was most of this process's start-up, which a short run pays
    while its loop runs. A channel whose fields are adjacent in the row (all of them, unless
    ``--record`` picks some) is a slice of the block's bytes: ros1's encoding of float64s.
    """

    def __init__(self, writer: RecordingWriter, header: dict) -> None:
        self.start_ns = header["start_ns"]
        self.step_ns = header["step_ns"]
        self.width = header["row_width"]
        # (log, first byte, end byte) of a slice, or a gather of columns and its packer
        self.channels: list[tuple[Callable, int, int, tuple[Callable, struct.Struct] | None]] = []
        recorded: set[int] = set()
        for ch in header["channels"]:
            fields = [(f["name"], f["unit"], f["description"]) for f in ch["fields"]]
            log = writer.log_function(writer.add_channel(ch["topic"], ch["schema_name"], fields))
            columns = [1 + f["index"] for f in ch["fields"]]
            recorded.update(columns)
            if columns == list(range(columns[0], columns[0] + len(columns))):
                self.channels.append((log, 8 * columns[0], 8 * (columns[-1] + 1), None))
            else:
                gather: Callable[[list[float]], Any]
                if len(columns) > 1:
                    gather = itemgetter(*columns)
                else:  # one field: still a tuple, as the packer takes
                    gather = _single(columns[0])
                self.channels.append((log, 0, 0, (gather, struct.Struct(f"<{len(columns)}d"))))
        self.recorded = sorted(recorded)
        self.last_ns = self.start_ns  # the latest row's time
        writer.add_log_channel()
        for name, data in header["metadata"].items():
            writer.add_metadata(name, data)
        for att in header["attachments"]:
            writer.add_attachment(att["name"], att["media_type"], base64.b64decode(att["data"]))
        self.non_finite = 0
        self.scene = scene_for(header, writer.context)

    def write_rows(self, payload: bytes) -> int:
        values = memoryview(payload).cast("d")
        width, size = self.width, 8 * self.width
        n = len(values) // width
        if not math.isfinite(sum(values)):  # rare (the master stops at a non-finite point)
            self.non_finite += sum(not math.isfinite(values[r * width + c])
                                   for r in range(n) for c in self.recorded)
        start_ns, step_ns = self.start_ns, self.step_ns
        for r in range(n):  # row by row: log times never decrease through the file
            base = r * size
            time_ns = start_ns + int(values[r * width]) * step_ns
            for log, a, b, gather in self.channels:
                if gather is None:
                    log(payload[base + a:base + b], time_ns, None)
                else:
                    row = values[r * width:(r + 1) * width].tolist()
                    log(gather[1].pack(*gather[0](row)), time_ns, None)
            if self.scene is not None and time_ns >= self.scene.next_ns:  # (~60 Hz)
                self._draw(values, r * width, time_ns)
        if n:
            self.last_ns = start_ns + int(values[(n - 1) * width]) * step_ns
        return n


    def _draw(self, values, offset: int, time_ns: int) -> None:
        assert self.scene is not None
        columns = self.scene.columns
        self.scene.draw(lambda name: values[offset + columns[name]], time_ns)


def _single(index: int):
    return lambda row: (row[index],)


def run(path: Path, stream, ready=None) -> int:
    """Record the frames of ``stream`` to ``path``; ``READY`` goes to ``ready`` once the file
    is open. 0 when the run finished the file, 1 when the stream ended without finishing,
    ``WRITE_FAILED`` when a write failed (the file finalized up to its last complete chunk,
    the error on stderr)."""
    frame = read_frame(stream)
    if frame is None:
        return 2  # the run process never started recording: no file
    if frame[0] != HEADER:
        print("hapticfmu recorder: no header frame", file=sys.stderr)
        return 2
    header = json.loads(frame[1])
    sdk_log = SdkLog().install()  # before the SDK writes or serves anything
    writer = RecordingWriter(path)
    server = None
    try:
        plan = _Plan(writer, header)
        if header.get("live") is not None:
            server = LiveServer(writer.context, header["live"], ready or sys.stdout.buffer,
                                sdk_log.refused)
    except RuntimeError as exc:  # the SDK's: a write failed (attachments: ~1 MB)
        error = writer.salvage(sdk_log.write_error or writer.cause(exc), {}, keep=False)
        print(f"{type(error).__name__}: {error}", file=sys.stderr)
        return WRITE_FAILED
    except Exception:
        writer.close(keep=False)  # the run has not started: no file
        raise
    session = _Session(writer, plan, sdk_log, server, header.get("keep_partial", True))
    try:
        if ready is not None:
            ready.write(READY if server is None else READY[:-1] + b" " + server.url.encode()
                        + b"\n")
            ready.flush()
        return session.record(stream)
    except _WriteFailed as failed:
        print(f"{type(failed.error).__name__}: {failed.error}", file=sys.stderr)
        return WRITE_FAILED
    except Exception as exc:
        # Whatever went wrong here, the rows already written stay in a finalized file.
        writer.add_metadata(RUN_METADATA, {"outcome": f"recorder-error: {exc}"})
        writer.close(keep=True)
        raise
    finally:
        if server is not None:  # never left behind: stopped before the file is closed
            server.stop()


WRITE_FAILED = 5  # this process's exit status after a failed write (the CLI's exit code too)


class _WriteFailed(HapticFmuError):
    """A write error already salvaged into a finalized file: ends the session."""

    def __init__(self, error: Exception) -> None:
        self.error = error


class _Session:
    """The frames after the header, the SDK's log and the write errors it reports."""

    def __init__(self, writer: RecordingWriter, plan: _Plan, sdk_log: SdkLog,
                 server: LiveServer | None, keep_partial: bool) -> None:
        self.writer, self.plan, self.sdk_log, self.server = writer, plan, sdk_log, server
        self.keep_partial = keep_partial
        self.rows = 0
        self.last_ns = plan.start_ns
        self.records: dict[str, dict[str, str]] = {}  # the run's metadata, once it finished

    def record(self, stream) -> int:
        try:
            return self._frames(stream)
        except RuntimeError as exc:  # the SDK's: a metadata or log write failed
            self.fail(self.sdk_log.write_error or self.writer.cause(exc), self.records)
            raise

    def _frames(self, stream) -> int:
        self.check()
        while (frame := read_frame(stream)) is not None:
            kind, payload = frame
            if kind == BLOCK:
                self.rows += self.plan.write_rows(payload)
                self.last_ns = self.plan.last_ns
            elif kind == APPLIED:
                if self.server is not None:
                    self.server.publish(json.loads(payload))
            elif kind == LOG:
                for entry in json.loads(payload):
                    self.writer.write_log(entry["time_ns"], entry["level"], entry["name"],
                                          entry["message"])
            elif kind == FINISH:
                return self.finish(json.loads(payload))
            self.check()
        return self.close({RUN_METADATA: {
            "outcome": "recorder-lost-run: the run process ended without finishing the file",
            "rows_received": str(self.rows),
            "non_finite_values": str(self.plan.non_finite),
        }}, keep=True)

    def check(self) -> None:
        """The SDK's pending log into the file; a failed write ends the recording."""
        for level, message in self.sdk_log.drain():
            self.writer.write_log(self.last_ns, level, "live", message)
        if self.sdk_log.write_error is not None:
            self.fail(self.sdk_log.write_error, self.records)

    def fail(self, cause: str, records: dict[str, dict[str, str]]) -> None:
        run_metadata = {**records.get(RUN_METADATA, {}),
                        "outcome": f"recorder-error: cannot write: {cause}",
                        "rows_received": str(self.rows),
                        "non_finite_values": str(self.plan.non_finite)}
        raise _WriteFailed(self.writer.salvage(cause, {**records, RUN_METADATA: run_metadata},
                                               keep=self.keep_partial))

    def finish(self, finish: dict) -> int:
        if self.server is not None:
            self.server.stop()
        run_metadata = dict(finish["metadata"])
        run_metadata["non_finite_values"] = str(self.plan.non_finite)
        return self.close({RUN_METADATA: run_metadata, **finish.get("records", {})},
                          keep=finish["keep"])

    def close(self, records: dict[str, dict[str, str]], keep: bool) -> int:
        """The summaries of the SDK's log, ``records`` (run, timing, tuning), the file closed:
        0, or 1 when the run process never finished it."""
        self.records = records
        for level, message in self.sdk_log.summary():
            self.writer.write_log(self.last_ns, level, "live", message)
        self.check()
        for name, record in records.items():
            self.writer.add_metadata(name, record)
        self.check()
        try:
            self.writer.close(keep=keep)
        except ResultsWriteError as exc:  # its summary could not be written: salvaged
            raise _WriteFailed(exc) from None
        lost = records[RUN_METADATA].get("outcome", "").startswith("recorder-lost-run")
        return 1 if lost else 0


def main() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # Below the run's priority: on a machine whose other core is busy, this process yields
    # the shared core to the loop and catches up while the loop waits (the pipe holds ~1 MB).
    with contextlib.suppress(OSError, AttributeError):
        os.nice(10)
    code = run(Path(sys.argv[1]), sys.stdin.buffer, sys.stdout.buffer)
    sys.stderr.flush()
    os._exit(code)  # the file is closed and in place; the run waits only for this exit


if __name__ == "__main__":
    main()
