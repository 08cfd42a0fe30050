"""Whole states as bytes, built on :mod:`.state`: a model with its parameters (:func:`save`,
:func:`load`), and a host's (:func:`save_host`, :func:`read_host`: what an FMU slave saves).

Both are a magic, a u16 layout version, the content as typed fields (:mod:`.state`), and the
CRC-32 of everything before it. Reading checks the magic, then the version, then the
checksum, then the identity and every field's kind, before anything is changed.

A host's state (``HFMUSTAT``, version 1): the host's identity as three strings (u16 length +
UTF-8: its model identifier, its GUID, its build), then four fields: ``L`` the host's own
scalars (an FMU slave: start time and time), ``L`` the parameters, ``L`` the inputs last set,
and the model (``O``, or ``n`` before it is built).
"""

from __future__ import annotations

import dataclasses
import struct
import zlib
from collections.abc import Sequence
from typing import Any, NamedTuple

from .state import (
    U32,
    Reader,
    StateError,
    check,
    encode,
    encode_values,
    restore,
    same,
    scalars,
    tag_of,
)

MAGIC = b"HFMS"  # a model's state (save)
HOST_MAGIC = b"HFMUSTAT"  # a host's (save_host)
VERSION = 1
_U16 = struct.Struct("<H")
IDENTITY = ("model identifier", "GUID", "build")


def _sealed(out: bytearray) -> bytes:
    out += U32.pack(zlib.crc32(out))
    return bytes(out)


def _opened(data: bytes, magic: bytes, what: str) -> Reader:
    """A reader of the content between the header and the checksum, once both are right."""
    data = bytes(data)
    if len(data) < len(magic) + 6 or data[:len(magic)] != magic:
        raise StateError(f"not {what} ({len(data)} bytes starting {data[:8]!r})")
    version = _U16.unpack_from(data, len(magic))[0]
    if version != VERSION:
        raise StateError(f"layout version {version}; this code reads version {VERSION}")
    if zlib.crc32(data[:-4]) != U32.unpack_from(data, len(data) - 4)[0]:
        raise StateError(f"corrupted or truncated ({len(data)} bytes; the checksum does not "
                         "match)")
    return Reader(data, len(magic) + 2, len(data) - 4)


def _finished(reader: Reader) -> None:
    if reader.pos != reader.end:
        raise StateError(f"{reader.end - reader.pos} bytes after the state")


def save(model: Any) -> bytes:
    """The state of a component model and its parameters: ``MAGIC``, u16 ``VERSION``, the
    parameters (an ``L`` of scalars in the Params dataclass's field order), the model's ``O``
    record, and the CRC-32."""
    out = bytearray(MAGIC + _U16.pack(VERSION))
    encode_values([getattr(model.p, f.name) for f in dataclasses.fields(model.p)], out)
    encode(model, out)
    return _sealed(out)


def load(model: Any, data: bytes) -> None:
    """Restore ``save``'s bytes into ``model``, built with the same fixed parameters (a
    tunable one comes back to its saved value through the model's ``retune``)."""
    reader = _opened(data, MAGIC, "a saved model state")
    fields = dataclasses.fields(model.p)
    current = [getattr(model.p, f.name) for f in fields]
    saved = scalars(reader.value(), [tag_of(v) for v in current], "parameters")
    tree = reader.value()
    _finished(reader)
    check(model, tree, type(model).__name__)
    for f, value, now in zip(fields, saved, current):
        if not f.metadata.get("tunable") and not same(value, now):
            raise StateError(f"parameter {f.name} is {value!r} in the state, {now!r} in this "
                             "model (not tunable)")
    if not all(map(same, saved, current)):
        model.retune(type(model.p)(**dict(zip((f.name for f in fields), saved))))
    restore(model, tree)


class HostState(NamedTuple):
    """A host's state read back: its scalars, parameters and inputs as values, and its
    model's tree (None: no model), to check against the model it goes into."""

    host: list
    params: list
    inputs: list
    model: Any


def save_host(identity: Sequence[str], host: Sequence[Any], params: Sequence[Any],
              inputs: Sequence[float], model: Any) -> bytes:
    """The bytes of a host's state (see the module's docstring)."""
    out = bytearray(HOST_MAGIC + _U16.pack(VERSION))
    for text in identity:
        raw = text.encode()
        out += _U16.pack(len(raw)) + raw
    for values in (host, params, inputs):
        encode_values(values, out)
    encode(model, out)
    return _sealed(out)


def read_host(data: bytes, identity: Sequence[str], host_kinds: Sequence[str],
              param_kinds: Sequence[str], n_inputs: int) -> HostState:
    """``save_host``'s bytes read and checked: the identity must be ``identity`` (an empty
    string in it matches any), the fields of these kinds (``state.tag_of`` of each value)."""
    reader = _opened(data, HOST_MAGIC, "a hapticfmu FMU state")
    saved = [reader.text(_U16) for _ in IDENTITY]
    for what, theirs, ours in zip(IDENTITY, saved, identity):
        if theirs != ours and ours:
            raise StateError(f"the state of another FMU: its {what} is {theirs!r}, this FMU's "
                             f"is {ours!r} (the state is of {saved[0]}, {saved[1]})")
    host = scalars(reader.value(), host_kinds, "the FMU's time")
    params = scalars(reader.value(), param_kinds, "parameters")
    inputs = scalars(reader.value(), "d" * n_inputs, "inputs")
    model = reader.value()
    _finished(reader)
    return HostState(host, params, inputs, None if model[0] == "n" else model)
