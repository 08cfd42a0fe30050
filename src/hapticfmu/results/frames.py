"""The frames a run process sends to its recording process over a pipe.

The recording process answers the header with ``READY`` on its stdout once the file is open
(``ready ws://HOST:PORT`` when it serves a live view; live tuning requests follow on the same
stdout, see :mod:`.live`).

A frame is one type byte, a 4-byte little-endian payload length and the payload:

- ``H`` header (JSON): start/step [ns], channels with their fields and indices into the
  signal row, attachments (base64), metadata, and ``live`` (host, port, name, parameters) or
  null;
- ``B`` block of rows (float64): each row is the step index k followed by the signal vector;
- ``P`` parameter values the run applied (JSON {name: value}), for the live view;
- ``L`` log messages (JSON list of {time_ns, level, name, message});
- ``F`` finish (JSON): the run's metadata, other metadata ``records`` by name (timing,
  tuning) and whether to keep the file.
"""

from __future__ import annotations

import json
import struct
from typing import BinaryIO

HEADER, BLOCK, LOG, FINISH, APPLIED = b"H", b"B", b"L", b"F", b"P"
READY = b"ready\n"  # the recording process's answer to the header, on its stdout
_PREFIX = struct.Struct("<cI")


def encode(kind: bytes, payload: bytes) -> bytes:
    return _PREFIX.pack(kind, len(payload)) + payload


def encode_json(kind: bytes, data: object) -> bytes:
    return encode(kind, json.dumps(data, allow_nan=False).encode())


def read_frame(stream: BinaryIO) -> tuple[bytes, bytes] | None:
    """The next (kind, payload), or None at the end of the stream (or a truncated frame)."""
    prefix = stream.read(_PREFIX.size)
    if len(prefix) < _PREFIX.size:
        return None
    kind, size = _PREFIX.unpack(prefix)
    payload = stream.read(size)
    if len(payload) < size:
        return None
    return kind, payload
