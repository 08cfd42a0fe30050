"""Recorded runs: the MCAP layout, its writer and its reader.

``read(path)`` returns a :class:`Recording`: numpy arrays keyed ``"component.variable"`` and the
time vector, e.g. ``rec = read("run.mcap"); rec.time, rec["plant.x"]``.
"""

from __future__ import annotations

from typing import Any

from .errors import ResultsFileError

__all__ = ["Recording", "RecordingWriter", "ResultsFileError", "read", "summarize"]

# Imported on first use, so the recording process (hapticfmu.results.sink) starts without numpy.
_LAZY = {"Recording": "reader", "read": "reader", "summarize": "reader",
         "RecordingWriter": "writer"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
