"""A recording whose writing failed (disk full), finalized up to its last complete chunk.

When a write fails the SDK's MCAP writer refuses every later one, summary included, and the
file ends in a half-written record. :func:`finalize_truncated` scans the file's records, cuts
it after the last complete one, appends the metadata records given (the run's outcome) and
writes the summary a finished writer would have (schemas, channels, statistics and the
indexes of chunks, metadata and attachments) with its footer. Any MCAP reader then reads every
message of those chunks. The space it needs is small (a few kB, ~100 bytes a chunk); the
recording process keeps a reserve of it beside the file (see :mod:`.writer`).
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")


@dataclass
class _Scan:
    """What the file's complete records hold, and where the last one ends."""

    end: int = len(MAGIC)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkIndex] = field(default_factory=list)
    chunk_channels: list[set[int]] = field(default_factory=list)  # the channels of each chunk
    metadata: list[MetadataIndex] = field(default_factory=list)
    attachments: list[AttachmentIndex] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)
    last: dict[int, int] = field(default_factory=dict)  # each channel's last log time
    start_ns: int | None = None
    end_ns: int = 0

    def add_chunk(self, offset: int, length: int, chunk: Chunk) -> None:
        seen: set[int] = set()
        for record in breakup_chunk(chunk):
            self._add(record)
            if isinstance(record, Message):
                seen.add(record.channel_id)
        self.chunks.append(ChunkIndex(
            message_start_time=chunk.message_start_time, message_end_time=chunk.message_end_time,
            chunk_start_offset=offset, chunk_length=length, message_index_offsets={},
            message_index_length=0, compression=chunk.compression,
            compressed_size=len(chunk.data), uncompressed_size=chunk.uncompressed_size))
        self.chunk_channels.append(seen)

    def _add(self, record: McapRecord) -> None:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
        elif isinstance(record, Message):
            self.counts[record.channel_id] = self.counts.get(record.channel_id, 0) + 1
            self.last[record.channel_id] = max(self.last.get(record.channel_id, 0),
                                               record.log_time)
            if self.start_ns is None or record.log_time < self.start_ns:
                self.start_ns = record.log_time
            self.end_ns = max(self.end_ns, record.log_time)

    def add(self, opcode: int, offset: int, body: bytes) -> bool:
        """Take one complete record; False where the data section ends (or is not ours)."""
        stream, length = ReadDataStream(io.BytesIO(body)), _RECORD.size + len(body)
        if opcode == Opcode.HEADER and offset != len(MAGIC):
            return False
        if opcode == Opcode.CHUNK:
            self.add_chunk(offset, length, Chunk.read(stream))
        elif opcode == Opcode.MESSAGE_INDEX and self.chunks:
            index = self.chunks[-1]
            index.message_index_offsets[MessageIndex.read(stream).channel_id] = offset
            index.message_index_length += length
        elif opcode == Opcode.METADATA:
            self.metadata.append(MetadataIndex(offset, length, Metadata.read(stream).name))
        elif opcode == Opcode.ATTACHMENT:
            att = Attachment.read(stream)
            self.attachments.append(AttachmentIndex(
                offset=offset, length=length, log_time=att.log_time,
                create_time=att.create_time, data_size=len(att.data), name=att.name,
                media_type=att.media_type))
        elif opcode == Opcode.SCHEMA:
            self._add(Schema.read(stream))
        elif opcode == Opcode.CHANNEL:
            self._add(Channel.read(stream))
        elif opcode == Opcode.MESSAGE:
            self._add(Message.read(stream, len(body)))
        elif opcode != Opcode.HEADER:
            return False  # DATA_END, a summary record, or not MCAP: the file ends here
        self.end = offset + length
        return True


def _records(file) -> Iterator[tuple[int, int, bytes]]:
    """(opcode, offset, body) of each complete record after the magic. (A chunk being
    written has a length still to be filled in: 0, or anything.)"""
    offset, size_of_file = len(MAGIC), os.fstat(file.fileno()).st_size
    while True:
        prefix = file.read(_RECORD.size)
        if len(prefix) < _RECORD.size:
            return
        opcode, size = _RECORD.unpack(prefix)
        if offset + _RECORD.size + size > size_of_file:
            return
        body = file.read(size)
        yield opcode, offset, body
        offset += _RECORD.size + size


def _scan(path: Path, until: int | None = None) -> _Scan:
    """The complete records of ``path`` (those before ``until``, if given). A chunk whose
    message indexes were cut short is left out too: readers take a chunk with its indexes."""
    scan = _Scan()
    with open(path, "rb") as file:
        if file.read(len(MAGIC)) != MAGIC:  # not even the start was written
            scan.end = 0
            return scan
        for opcode, offset, body in _records(file):
            if until is not None and offset >= until:
                break
            try:
                if not scan.add(opcode, offset, body):
                    break
            except Exception:  # noqa: BLE001 - a damaged record: the data ends before it
                break
    if scan.chunks and not scan.chunk_channels[-1] <= set(scan.chunks[-1].message_index_offsets):
        return _scan(path, scan.chunks[-1].chunk_start_offset)
    return scan


def _group(builder: RecordBuilder, records, opcode: int, base: int,
           offsets: list[SummaryOffset]) -> None:
    start = base + builder.count
    for record in records:
        record.write(builder)
    if base + builder.count > start:
        offsets.append(SummaryOffset(opcode, start, base + builder.count - start))


def _summary(scan: _Scan, start: int) -> bytes:
    """The summary section from ``start``, its summary offsets and the footer, then magic."""
    builder, offsets = RecordBuilder(), list[SummaryOffset]()
    stats = Statistics(
        message_count=sum(scan.counts.values()), schema_count=len(scan.schemas),
        channel_count=len(scan.channels), attachment_count=len(scan.attachments),
        metadata_count=len(scan.metadata), chunk_count=len(scan.chunks),
        message_start_time=scan.start_ns or 0, message_end_time=scan.end_ns,
        channel_message_counts=dict(scan.counts))
    _group(builder, scan.schemas.values(), Opcode.SCHEMA, start, offsets)
    _group(builder, scan.channels.values(), Opcode.CHANNEL, start, offsets)
    _group(builder, [stats], Opcode.STATISTICS, start, offsets)
    _group(builder, scan.chunks, Opcode.CHUNK_INDEX, start, offsets)
    _group(builder, scan.attachments, Opcode.ATTACHMENT_INDEX, start, offsets)
    _group(builder, scan.metadata, Opcode.METADATA_INDEX, start, offsets)
    summary_offset_start = start + builder.count
    for offset in offsets:
        offset.write(builder)
    Footer(summary_start=start, summary_offset_start=summary_offset_start,
           summary_crc=0).write(builder)
    return builder.end() + MAGIC


def finalize_truncated(path: str | Path,
                       metadata: dict[str, dict[str, str]]) -> tuple[int, int | None]:
    """Cut ``path`` after its last complete record, append ``metadata`` (records by name) and a
    summary: (the messages kept, the log time of the last [ns] or None). Raises OSError if even
    that cannot be written."""
    path = Path(path)
    scan = _scan(path)
    tail = RecordBuilder()
    if scan.end == 0:  # a file of its own: magic and header first
        tail.write(MAGIC)
        Header(profile="", library="hapticfmu salvage").write(tail)
    for name, data in metadata.items():
        offset = scan.end + tail.count
        Metadata(name=name, metadata=dict(data)).write(tail)
        scan.metadata.append(MetadataIndex(offset, scan.end + tail.count - offset, name))
    DataEnd(data_section_crc=0).write(tail)
    data = tail.end()
    data += _summary(scan, scan.end + len(data))
    with open(path, "r+b") as file:
        file.truncate(scan.end)  # first: frees the half-written record's space
        file.seek(scan.end)
        file.write(data)
        file.flush()
        os.fsync(file.fileno())
    return sum(scan.counts.values()), _last_point(scan)


def _last_point(scan: _Scan) -> int | None:
    """The time of the last point every signal channel has [ns] (the last chunk may end
    inside a point), or None."""
    signals = [t for channel, t in scan.last.items() if channel in scan.channels
               and scan.schemas.get(scan.channels[channel].schema_id, None) is not None
               and not scan.schemas[scan.channels[channel].schema_id].name.startswith(
                   "foxglove.")]  # the log and the 3D scene (at most 60 Hz) are no signals
    return min(signals) if signals else None
