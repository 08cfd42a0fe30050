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
