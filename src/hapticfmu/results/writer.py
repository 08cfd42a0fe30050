"""Write a run to MCAP, finalized on every exit path and replaced atomically.

The file is written as ``<name>.partial`` next to the target and renamed over it by ``close``,
so an existing result is never half-overwritten and an interrupted run still leaves a valid,
finalized file (summary and indexes present) holding every point recorded.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from mcap.writer import CompressionType, Writer

from .errors import ResultsFileError
from .schema import (
    LOG_SCHEMA_NAME,
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    log_schema,
    message_template,
    output_schema,
)


class RecordingWriter:
    """Context manager: ``with RecordingWriter(path) as w: w.add_channel(...); w.write(...)``."""

    def __init__(self, path: str | Path, library: str) -> None:
        self.path = Path(path)
        self._partial = self.path.with_name(self.path.name + ".partial")
        try:
            self._file = open(self._partial, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise ResultsFileError(f"{self.path}: cannot write: {exc.strerror}") from None
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=library)
        self._templates: dict[int, str] = {}
        self._fields: dict[int, list[str]] = {}
        self._log_channel = -1
        self._log_count = 0
        self.message_count = 0
        self.non_finite_count = 0

    def add_channel(self, topic: str, schema_name: str,
                    fields: Sequence[tuple[str, str, str]]) -> int:
        schema_id = self._writer.register_schema(
            name=schema_name, encoding=SCHEMA_ENCODING, data=output_schema(schema_name, fields)
        )
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=schema_id
        )
        self._templates[channel_id] = message_template([name for name, _, _ in fields])
        self._fields[channel_id] = [name for name, _, _ in fields]
        return channel_id

    def write(self, channel_id: int, sequence: int, time_ns: int, values: tuple) -> None:
        if math.isfinite(sum(values)):
            data = (self._templates[channel_id] % values).encode()
        else:  # JSON has no NaN or Infinity: write null, and count it
            data = self._with_nulls(channel_id, values)
        self._writer.add_message(channel_id, log_time=time_ns, data=data,
                                 publish_time=time_ns, sequence=sequence)
        self.message_count += 1

    def write_finite(self, channel_id: int, sequence: int, time_ns: int, values: tuple) -> None:
        """``write`` for values known to be finite (the recording process checks whole rows)."""
        self._writer.add_message(channel_id, log_time=time_ns,
                                 data=(self._templates[channel_id] % values).encode(),
                                 publish_time=time_ns, sequence=sequence)
        self.message_count += 1

    def _with_nulls(self, channel_id: int, values: tuple) -> bytes:
        cleaned = []
        for v in values:
            if math.isfinite(v):
                cleaned.append(v)
            else:
                cleaned.append(None)
                self.non_finite_count += 1
        return json.dumps(dict(zip(self._fields[channel_id], cleaned))).encode()

    def add_log_channel(self, topic: str = "/log") -> int:
        """A channel of foxglove.Log messages (Foxglove's Log panel shows it)."""
        schema_id = self._writer.register_schema(
            name=LOG_SCHEMA_NAME, encoding=SCHEMA_ENCODING, data=log_schema()
        )
        self._log_channel = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=schema_id
        )
        return self._log_channel

    def write_log(self, time_ns: int, level: int, name: str, message: str) -> None:
        data = json.dumps({
            "timestamp": {"sec": time_ns // 1_000_000_000, "nsec": time_ns % 1_000_000_000},
            "level": level, "message": message, "name": name, "file": "", "line": 0,
        }).encode()
        self._writer.add_message(self._log_channel, log_time=time_ns, data=data,
                                 publish_time=time_ns, sequence=self._log_count)
        self._log_count += 1

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, {k: str(v) for k, v in data.items()})

    def add_attachment(self, name: str, media_type: str, data: bytes, time_ns: int = 0) -> None:
        self._writer.add_attachment(create_time=time_ns, log_time=time_ns, name=name,
                                    media_type=media_type, data=data)

    def close(self, keep: bool = True) -> None:
        """Write the summary, then move the file into place (``keep``) or delete it. Idempotent.

        With ``keep=False`` an existing file at the target path is left as it was.
        """
        if self._file.closed:
            return
        try:
            self._writer.finish()
        finally:
            self._file.close()
            if keep:
                os.replace(self._partial, self.path)
            else:
                self._partial.unlink(missing_ok=True)

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
