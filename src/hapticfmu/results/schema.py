"""The MCAP layout of a run.

One channel per component, topic ``/<component>``, one message per recorded communication
point holding that component's outputs as flat float64 fields (what Foxglove's Plot panel
plots). The encoding is ROS 1's (schema ``ros1msg``, messages ``ros1``): a message of float64
fields is just their little-endian values, so a row of the signal vector is written as it
is (no encoding work, bit-identical, NaN and infinities kept), and Foxglove decodes it in
files and live. ``log_time`` = ``publish_time`` = simulation time [ns]; ``sequence`` counts a
channel's messages from 1. Metadata records ``hapticfmu.run`` and ``hapticfmu.parameters``;
the scenario file and each FMU's modelDescription.xml are attachments.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence

SCHEMA_ENCODING = "ros1msg"
MESSAGE_ENCODING = "ros1"
JSON_ENCODING = "json"  # the /log channel, and recordings of earlier versions
RUN_METADATA = "hapticfmu.run"
PARAMETERS_METADATA = "hapticfmu.parameters"
TUNING_METADATA = "hapticfmu.tuning"
TIMING_METADATA = "hapticfmu.timing"


def output_schema(fields: Sequence[tuple[str, str, str]]) -> bytes:
    """A ros1msg definition of float64 fields from (name, unit, description) rows; the unit
    ends each field's comment, ``[unit]``, where the reader finds it. A name that is not a
    ROS 1 field name (``plant.x``, an output of a loop exported as one FMU) is written as one
    (``plant_x``, what Foxglove shows), its own name first in the comment (``name=plant.x;``)."""
    lines: list[str] = []
    taken: set[str] = set()
    for name, unit, description in fields:
        field = _field_name(name, taken)
        own = "" if field == name else f"name={name}; "
        lines.append(f"float64 {field}  # {own}{description} [{unit or '1'}]\n")
    return "".join(lines).encode()


def _field_name(name: str, taken: set[str]) -> str:
    field = re.sub(r"\W", "_", name, flags=re.ASCII)
    if not re.match(r"[A-Za-z]", field):
        field = f"f_{field}"
    unique, n = field, 1
    while unique in taken:
        n += 1
        unique = f"{field}_{n}"
    taken.add(unique)
    return unique


_FIELD = re.compile(r"^\s*float64\s+(\w+)\s*(?:#(.*))?$")
_OWN_NAME = re.compile(r"^\s*name=([^;]+);")
_UNIT = re.compile(r"\[([^\]]*)\]\s*$")


def schema_fields(schema_data: bytes) -> list[tuple[str, str | None]]:
    """(name, unit or None) of each field of a definition ``output_schema`` wrote."""
    fields = []
    for line in schema_data.decode(errors="replace").splitlines():
        match = _FIELD.match(line)
        if match:
            comment = match.group(2) or ""
            unit = _UNIT.search(comment)
            own = _OWN_NAME.match(comment)
            fields.append((own.group(1) if own else match.group(1),
                           unit.group(1) if unit else None))
    return fields


LOG_SCHEMA_NAME = "foxglove.Log"
# foxglove.Log levels; FMI statuses map onto them (see LEVEL_OF_FMI_STATUS).
LOG_LEVELS = {"UNKNOWN": 0, "DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4, "FATAL": 5}
LEVEL_OF_FMI_STATUS = (2, 3, 3, 4, 5, 2)  # ok, warning, discard, error, fatal, pending


def log_schema() -> bytes:
    """Foxglove's foxglove.Log message as a JSON schema."""
    schema = {
        "title": LOG_SCHEMA_NAME,
        "type": "object",
        "properties": {
            "timestamp": {"type": "object", "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0}}},
            "level": {"type": "integer", "description": "0 unknown .. 5 fatal"},
            "message": {"type": "string"},
            "name": {"type": "string", "description": "The component that logged it"},
            "file": {"type": "string"},
            "line": {"type": "integer", "minimum": 0},
        },
    }
    return json.dumps(schema, separators=(",", ":")).encode()
