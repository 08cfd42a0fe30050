"""The MCAP layout of a run.

One channel per component, topic ``/<component>``, one JSON message per recorded communication
point holding that component's outputs as flat numeric fields (what Foxglove's Plot panel
plots), with the unit in each field's schema description. ``log_time`` = ``publish_time`` =
simulation time [ns]; ``sequence`` = step index. Metadata records ``hapticfmu.run`` and
``hapticfmu.parameters``; the scenario file and each FMU's modelDescription.xml are attachments.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
RUN_METADATA = "hapticfmu.run"
PARAMETERS_METADATA = "hapticfmu.parameters"


def output_schema(
    schema_name: str, fields: Sequence[tuple[str, str, str]]
) -> bytes:
    """The JSON schema of a component channel from (name, unit, description) rows."""
    properties = {
        name: {"type": "number", "description": f"{description} [{unit or '1'}]"}
        for name, unit, description in fields
    }
    schema = {
        "title": schema_name,
        "type": "object",
        "properties": properties,
        "required": [name for name, _, _ in fields],
        "additionalProperties": False,
    }
    return json.dumps(schema, separators=(",", ":")).encode()


def message_template(field_names: Sequence[str]) -> str:
    """A %-template that renders the fields' floats as JSON; repr round-trips every float."""
    body = ",".join(f'"{name}":%r' for name in field_names)
    return "{" + body + "}"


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
