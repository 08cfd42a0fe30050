"""Read a recorded run back into numpy arrays."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from .errors import ResultsFileError
from .schema import LOG_SCHEMA_NAME, SCHEMA_ENCODING, schema_fields


@dataclass(frozen=True)
class LogEntry:
    time_ns: int
    level: int  # foxglove.Log level: 2 info, 3 warning, 4 error, 5 fatal
    name: str  # the component
    message: str


@dataclass
class Recording(Mapping[str, np.ndarray]):
    """Signals keyed ``"component.variable"`` [SI units], sampled at ``time`` [s].

    For pandas: ``pandas.DataFrame(rec.signals, index=rec.time)``.
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    time_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    log: list[LogEntry] = field(default_factory=list)  # the FMUs' log messages
    units: dict[str, str] = field(default_factory=dict)  # "comp.var" -> unit, from the schemas

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.signals)

    def __len__(self) -> int:
        return len(self.signals)


MAGIC = b"\x89MCAP0\r\n"  # the MCAP specification's magic, at both ends of a file


def _open(path: str | Path):
    """The file, open, once its first bytes say it is MCAP."""
    try:
        file = open(path, "rb")  # noqa: SIM115 - returned to a with block
    except OSError as exc:
        raise ResultsFileError(f"{path}: cannot open: {exc.strerror}") from None
    if file.read(len(MAGIC)) != MAGIC:
        file.close()
        raise ResultsFileError(f"{path}: not an MCAP file")
    file.seek(0)
    return file


def read(path: str | Path) -> Recording:
    """Read every component channel of a recording written by hapticfmu.

    Parameters
    ----------
    path : str or Path
        An MCAP file (``hapticfmu run -o``).

    Returns
    -------
    Recording
        The signals keyed ``"component.variable"`` [SI units] at ``time`` [s], the metadata
        records, the units of every signal and the FMUs' log.

    Raises
    ------
    ResultsFileError
        The file cannot be opened or is not a readable MCAP file (one line, naming it).
    """
    with _open(path) as f:
        try:
            reader = make_reader(f)
            # What we write is in time order already: read in the file's order, the library's
            # merge by log time skipped (~40 % of a read); a file that is not is read again,
            # merged (ties in the file's order, so the two readings are the same).
            found = _Messages()
            if not found.take(reader.iter_messages(log_time_order=False)):
                found = _Messages()
                found.take(reader.iter_messages(log_time_order=True))
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except (McapError, json.JSONDecodeError, ValueError, EOFError, KeyError) as exc:
            raise ResultsFileError(f"{path}: not a readable MCAP recording: {exc}") from None
    times, columns, names, log, units = (found.times, found.columns, found.names, found.log,
                                         found.units)
    if not times:
        return Recording(np.zeros(0), {}, metadata, log=log, units=units)
    # A recording cut short (a full disk: see salvage) may end inside a point, its last row
    # in some channels only: the points every channel has are kept.
    reference = min(times.values(), key=len)
    for component, t in times.items():
        if t[:len(reference)] != reference or len(t) > len(reference) + 1:
            raise ResultsFileError(f"{path}: channel '/{component}' has other times")
    signals = {}
    for component, rows in columns.items():
        table = np.vstack(rows)[:len(reference)]
        for i, name in enumerate(names[component]):
            signals[f"{component}.{name}"] = table[:, i].copy()
    time_ns = np.asarray(reference, dtype=np.int64)
    return Recording(time_ns / 1e9, signals, metadata, time_ns, log, units)


class _Messages:
    """A recording's messages by component (and its log), as they come."""

    def __init__(self) -> None:
        self.columns: dict[str, list[np.ndarray]] = {}  # per component: blocks of rows, or JSON
        self.times: dict[str, list[int]] = {}
        self.log: list[LogEntry] = []
        self.units: dict[str, str] = {}
        self.names: dict[str, list[str]] = {}

    def take(self, messages) -> bool:
        """Every message; False at the first one earlier than the message before it."""
        last = -1
        for schema, channel, message in messages:
            if message.log_time < last:
                return False
            last = message.log_time
            if schema is not None and schema.name == LOG_SCHEMA_NAME:
                entry = json.loads(message.data)
                self.log.append(LogEntry(message.log_time, entry["level"], entry["name"],
                                         entry["message"]))
                continue
            if schema is not None and schema.name.startswith("foxglove."):
                continue  # the 3D scene (/tf, /scene): hapticfmu.results.scene_reader
            component = channel.topic.lstrip("/")
            if component not in self.times:
                self.names[component] = _declare(component, schema, self.units)
            self.times.setdefault(component, []).append(message.log_time)
            self.columns.setdefault(component, []).append(_values(message.data, schema,
                                                                  self.names[component]))
        return True


def _declare(component: str, schema, units: dict[str, str]) -> list[str]:
    """A channel's field names, its units added to ``units``."""
    if schema is None or schema.encoding not in (SCHEMA_ENCODING, "jsonschema"):
        return []  # the 3D scene's protobuf
    if schema.encoding == SCHEMA_ENCODING:
        fields = schema_fields(schema.data)
        units.update({f"{component}.{n}": u for n, u in fields if u is not None})
        return [n for n, _ in fields]
    units.update(_units(component, schema.data))  # jsonschema (recordings before 0.2)
    return _fields(schema.data)


def _values(data: bytes, schema, names: list[str]) -> np.ndarray:
    """One message's values in ``names`` order: float64 little-endian (ros1), or JSON."""
    if schema is not None and schema.encoding == SCHEMA_ENCODING:
        if len(data) != 8 * len(names):
            raise ValueError(f"a {schema.name} message of {len(data)} bytes, not "
                             f"{8 * len(names)}")
        return np.frombuffer(data, dtype="<f8")
    fields = json.loads(data)
    return np.array([np.nan if fields[n] is None else fields[n] for n in names], dtype=float)


def _units(component: str, schema_data: bytes) -> dict[str, str]:
    """Units from a channel schema's field descriptions, which end in '[unit]'."""
    try:
        properties = json.loads(schema_data).get("properties", {})
    except (json.JSONDecodeError, AttributeError):
        return {}
    units = {}
    for name, prop in properties.items():
        match = re.search(r"\[([^\]]*)\]\s*$", str(prop.get("description", "")))
        if match:
            units[f"{component}.{name}"] = match.group(1)
    return units


def _fields(schema_data: bytes) -> list[str]:
    """The field names a channel's JSON schema declares."""
    try:
        return list(json.loads(schema_data).get("properties", {}))
    except (ValueError, AttributeError):
        return []


def summarize(path: str | Path) -> dict:
    """The channels, time range, metadata and attachments of a recording, from its summary.

    Parameters
    ----------
    path : str or Path
        An MCAP file.

    Returns
    -------
    dict
        ``channels`` (topic, schema, messages, fields), ``messages``, ``start_ns``, ``end_ns``,
        ``metadata`` and ``attachments``.

    Raises
    ------
    ResultsFileError
        The file cannot be read, or has no summary (it was not finalized).
    """
    with _open(path) as f:
        try:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise ResultsFileError(f"{path}: no summary section (file not finalized)")
            stats = summary.statistics
            counts = stats.channel_message_counts if stats else {}
            channels = [
                {"topic": ch.topic, "schema": summary.schemas[ch.schema_id].name,
                 "messages": counts.get(ch_id, 0),
                 "fields": _declare("", summary.schemas[ch.schema_id], {})}
                for ch_id, ch in sorted(summary.channels.items())
            ]
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            attachments = [a.name for a in reader.iter_attachments()]
        except McapError as exc:
            raise ResultsFileError(f"{path}: not a readable MCAP file: {exc}") from None
    return {
        "channels": channels,
        "messages": stats.message_count if stats else 0,
        "start_ns": stats.message_start_time if stats else 0,
        "end_ns": stats.message_end_time if stats else 0,
        "metadata": metadata,
        "attachments": attachments,
    }

