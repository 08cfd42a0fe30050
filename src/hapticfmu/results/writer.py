"""Write a run to MCAP, finalized on every exit path and replaced atomically.

The file is written as ``<name>.partial`` next to the target and renamed over it by ``close``,
so an existing result is never half-overwritten and an interrupted run still leaves a valid,
finalized file (summary and indexes present) holding every point recorded. Beside it,
``<name>.reserve`` holds ``RESERVE`` bytes of disk while the file is written: when the disk
fills (or another write fails), the reserve is given up and the file finalized up to its last
complete chunk (``salvage``, see :mod:`.salvage`).

The writer is the Foxglove SDK's (Rust, zstd chunks): ~1.2 us a message from Python, against
~4 us for the pure-Python ``mcap`` writer. Its context can also feed a live WebSocket server
(:mod:`.live`), so a live view gets exactly the channels and schemas of the file.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

import foxglove
from foxglove import Channel, Context, Schema
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from .errors import ResultsFileError, ResultsWriteError
from .schema import (
    JSON_ENCODING,
    LOG_SCHEMA_NAME,
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    log_schema,
    output_schema,
)

RESERVE = 1 << 20  # the room a salvage needs: a few kB, ~100 bytes a chunk (~4 s at 1 kHz)


class RecordingWriter:
    """Context manager: ``with RecordingWriter(path) as w: w.add_channel(...); w.write(...)``.

    Lifecycle: channels, metadata and attachments may be added at any time before ``close``;
    messages go in non-decreasing ``time_ns``. ``context`` is the SDK context the channels live
    in (a live server started on it streams every channel).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._partial = self.path.with_name(self.path.name + ".partial")
        self.context = Context()
        try:
            open(self._partial, "wb").close()  # the SDK's own error would not name the path
            # compression_threads=0: compress on the writer's thread, never on the loop's core
            options = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_threads=0)
            self._writer = foxglove.open_mcap(self._partial, allow_overwrite=True,
                                              context=self.context, writer_options=options)
        except OSError as exc:
            raise ResultsFileError(f"{self.path}: cannot write: {exc.strerror}") from None
        self._reserve = self.path.with_name(self.path.name + ".reserve")
        _reserve(self._reserve)
        self._channels: list[Channel] = []
        self._log: Channel | None = None
        self._closed = False
        self.message_count = 0

    def add_channel(self, topic: str, schema_name: str,
                    fields: Sequence[tuple[str, str, str]]) -> int:
        """A channel of float64 fields (name, unit, description); its id for ``write``."""
        schema = Schema(name=schema_name, encoding=SCHEMA_ENCODING,
                        data=output_schema(fields))
        self._channels.append(Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                      context=self.context))
        return len(self._channels) - 1

    def log_function(self, channel_id: int):
        """The SDK's ``log(data, time_ns, sink_id)`` of a channel: the recording process's hot
        path calls it directly."""
        return self._channels[channel_id].base.log

    def write(self, channel_id: int, time_ns: int, data: bytes) -> None:
        """One message: the fields' float64 values, little-endian (see :mod:`.schema`)."""
        self._channels[channel_id].base.log(data, time_ns, None)
        self.message_count += 1

    def add_log_channel(self, topic: str = "/log") -> None:
        """A channel of foxglove.Log messages (Foxglove's Log panel shows it)."""
        schema = Schema(name=LOG_SCHEMA_NAME, encoding="jsonschema", data=log_schema())
        self._log = Channel(topic, schema=schema, message_encoding=JSON_ENCODING,
                            context=self.context)

    def write_log(self, time_ns: int, level: int, name: str, message: str) -> None:
        if self._log is None:
            self.add_log_channel()
        assert self._log is not None
        data = json.dumps({
            "timestamp": {"sec": time_ns // 1_000_000_000, "nsec": time_ns % 1_000_000_000},
            "level": level, "message": message, "name": name, "file": "", "line": 0,
        }).encode()
        self._log.base.log(data, time_ns, None)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.write_metadata(name, {k: str(v) for k, v in data.items()})

    def add_attachment(self, name: str, media_type: str, data: bytes, time_ns: int = 0) -> None:
        self._writer.attach(log_time=time_ns, create_time=time_ns, name=name,
                            media_type=media_type, data=data)

    def close(self, keep: bool = True) -> None:
        """Write the summary, then move the file into place (``keep``) or delete it. Idempotent.

        With ``keep=False`` an existing file at the target path is left as it was. A write that
        failed (here or before) raises :class:`ResultsWriteError`, the file salvaged.
        """
        if self._closed:
            return
        self._reserve.unlink(missing_ok=True)  # its room is the summary's
        try:
            self._writer.close()
        except RuntimeError as exc:  # the SDK's FoxgloveError: a write failed, summary or before
            raise self.salvage(self.cause(exc), {}, keep) from None
        self._closed = True
        if keep:
            os.replace(self._partial, self.path)
        else:
            self._partial.unlink(missing_ok=True)

    def cause(self, error: BaseException) -> str:
        """Why the SDK's write failed: its own words name no errno ("I/O error from writing"),
        so a disk without free blocks is named as such."""
        with contextlib.suppress(OSError):
            if os.statvfs(self._partial.parent).f_bavail == 0:
                return os.strerror(errno.ENOSPC)
        return str(error).removeprefix("FoxgloveError: ")

    def salvage(self, cause: str, metadata: dict[str, dict[str, str]],
                keep: bool = True) -> ResultsWriteError:
        """After a failed write (``cause``, e.g. "No space left on device"): the file cut after
        its last complete chunk, ``metadata`` added, finalized and put in place (``keep``);
        the error that says so. Idempotent with ``close``."""
        from .salvage import finalize_truncated

        self._closed = True
        with contextlib.suppress(Exception):  # it refuses every write after a failed one
            self._writer.close()
        self._reserve.unlink(missing_ok=True)
        what = f"{self.path}: cannot write: {cause}"
        if not keep:
            self._partial.unlink(missing_ok=True)
            return ResultsWriteError(f"{what}; the partial file removed")
        try:
            messages, last_ns = finalize_truncated(self._partial, metadata)
            os.replace(self._partial, self.path)
        except Exception as exc:  # noqa: BLE001 - whatever it was, the partial file stays
            return ResultsWriteError(f"{what}; it could not be finalized either "
                                     f"({getattr(exc, 'strerror', None) or exc}): "
                                     f"{self._partial} is left as written")
        kept = (f"the points up to t = {last_ns * 1e-9:.9g} s (its last complete chunk)"
                if last_ns is not None else "no point")
        return ResultsWriteError(f"{what}; finalized with {kept}")

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _reserve(path: Path) -> None:
    """``RESERVE`` bytes of disk at ``path``, allocated now; none where the disk has no room
    even for that (a failed write then finalizes in whatever its truncation frees)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    except OSError:
        return
    try:
        os.posix_fallocate(fd, 0, RESERVE)
    except (OSError, AttributeError):  # (no posix_fallocate: not Linux)
        os.close(fd)
        path.unlink(missing_ok=True)
        return
    os.close(fd)
