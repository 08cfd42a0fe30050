"""Write a run to MCAP, finalized on every exit path and replaced atomically.

The file is written as ``<name>.partial`` next to the target and renamed over it by ``close``,
so an existing result is never half-overwritten and an interrupted run still leaves a valid,
finalized file (summary and indexes present) holding every point recorded.

The writer is the Foxglove SDK's (Rust, zstd chunks): ~1.2 us a message from Python, against
~4 us for the pure-Python ``mcap`` writer. Its context can also feed a live WebSocket server
(:mod:`.live`), so a live view gets exactly the channels and schemas of the file.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

import foxglove
from foxglove import Channel, Context, Schema
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from .errors import ResultsFileError
from .schema import (
    JSON_ENCODING,
    LOG_SCHEMA_NAME,
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    log_schema,
    output_schema,
)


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

        With ``keep=False`` an existing file at the target path is left as it was.
        """
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.close()
        finally:
            if keep:
                os.replace(self._partial, self.path)
            else:
                self._partial.unlink(missing_ok=True)

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
