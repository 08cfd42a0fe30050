"""Write a run to MCAP, finalized on every exit path and replaced atomically.

The file is written as ``<name>.partial`` next to the target and renamed over it by ``close``,
so an existing result is never half-overwritten and an interrupted run still leaves a valid,
finalized file (summary and indexes present) holding every point recorded.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from mcap.writer import CompressionType, Writer

from .reader import ResultsFileError
from .schema import MESSAGE_ENCODING, SCHEMA_ENCODING, message_template, output_schema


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
        self.message_count = 0

    def add_channel(self, topic: str, schema_name: str,
                    fields: Sequence[tuple[str, str, str]]) -> int:
        schema_id = self._writer.register_schema(
            name=schema_name, encoding=SCHEMA_ENCODING, data=output_schema(schema_name, fields)
        )
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=schema_id
        )
        self._templates[channel_id] = message_template([name for name, _, _ in fields])
        return channel_id

    def write(self, channel_id: int, sequence: int, time_ns: int, values: tuple) -> None:
        data = (self._templates[channel_id] % values).encode()
        self._writer.add_message(channel_id, log_time=time_ns, data=data,
                                 publish_time=time_ns, sequence=sequence)
        self.message_count += 1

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
