"""Recorded runs: the MCAP layout, its writer and its reader.

``read(path)`` returns a :class:`Recording`: numpy arrays keyed ``"component.variable"`` and the
time vector, e.g. ``rec = read("run.mcap"); rec.time, rec["plant.x"]``.
"""

from .reader import Recording, read, summarize
from .schema import SCHEMA_ENCODING, MESSAGE_ENCODING, output_schema
from .writer import RecordingWriter

__all__ = [
    "MESSAGE_ENCODING",
    "Recording",
    "RecordingWriter",
    "SCHEMA_ENCODING",
    "output_schema",
    "read",
    "summarize",
]
