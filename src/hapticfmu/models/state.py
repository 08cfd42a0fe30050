"""A model's state, declared once per class; snapshot, restore and bytes are built from it.

A model's state is everything ``outputs`` and ``advance`` read that ``reset`` sets, and the
coefficients it keeps between steps (a cache keyed by the step size is state too: restoring
it with its key makes the restored model bit-identical without recomputing anything). Each
class names those attributes, in order, in ``STATE``; an attribute that is itself a stateful
object (a velocity estimate, the six channels of a six-axis component, the 6-DOF plant's
engine) is declared there too and declares its own. Everything else a model holds is made
from its parameters when it is built or retuned, and is not saved. A class may define
``state_restored()``, called after its fields are restored, to rebuild what it derives from
them (the numpy engine's terms at the current pose).

The bytes are typed fields in the declared order, never a pickle: a one-byte tag, then the
value (little-endian). Scalars: ``d`` float64, ``q`` int64, ``?`` bool, ``n`` None.
Containers: ``L`` list, ``T`` tuple, ``Q`` deque (u32 count, then the items). ``O`` a stateful
object: its class name (u8 length + ASCII), the CRC-32 of its declaration (the names in
``STATE`` joined by commas), the u32 field count, then the fields. ``A`` a float64 numpy array
(u8 ndim, u32 dims, the data), ``C`` a ctypes structure or array (u32 size, its bytes).

Reading is in two passes, :class:`Reader` (the bytes into a tree of ``(tag, value)``, checking
their structure) and :func:`check` (the tree against the object it will go into: classes,
declarations, kinds and sizes), before :func:`apply` changes anything, so a bad state leaves
the model as it was. Runs on CPython 3.9 (inside the FMUs); numpy only for numpy values.
"""

from __future__ import annotations

import ctypes
import struct
import zlib
from collections import deque
from typing import Any

from ..errors import HapticFmuError

SCALARS = {"d": struct.Struct("<d"), "q": struct.Struct("<q"), "?": struct.Struct("<?")}
U8, U32 = struct.Struct("<B"), struct.Struct("<I")
_CONTAINERS: dict[type, str] = {list: "L", tuple: "T", deque: "Q"}
_MAKE: dict[str, Any] = {"L": list, "T": tuple, "Q": deque}
KINDS = {"d": "a float", "q": "an integer", "?": "a boolean", "n": "None", "L": "a list",
          "T": "a tuple", "Q": "a deque", "O": "an object", "A": "an array", "C": "a C struct"}
_DECLARATIONS: dict[type, tuple[tuple[str, ...], int]] = {}


class StateError(HapticFmuError, ValueError):
    """A state that cannot be read, or does not fit the object it is restored into."""

    exit_code = 2


def declaration(cls: type) -> tuple[tuple[str, ...], int]:
    """``cls.STATE`` and its CRC-32; a class that declares none is refused."""
    known = _DECLARATIONS.get(cls)
    if known is None:
        names = cls.__dict__.get("STATE")
        if names is None:
            names = getattr(cls, "STATE", None)
        if names is None or isinstance(names, str):
            raise StateError(f"{cls.__name__} declares no STATE (a tuple of attribute names)")
        known = tuple(names), zlib.crc32(",".join(names).encode())
        _DECLARATIONS[cls] = known
    return known


def tag_of(value: Any) -> str:
    if isinstance(value, bool):
        return "?"
    if isinstance(value, float):
        return "d"
    if isinstance(value, int):
        return "q"
    if value is None:
        return "n"
    container = _CONTAINERS.get(type(value))
    if container is not None:
        return container
    if isinstance(value, (ctypes.Structure, ctypes.Array)):
        return "C"
    if type(value).__module__ == "numpy" and hasattr(value, "dtype"):
        return "A"
    if hasattr(type(value), "STATE"):
        return "O"
    raise StateError(f"cannot save a {type(value).__name__} (declare its own STATE)")


def encode(value: Any, out: bytearray) -> None:
    """Append ``value`` (a declared attribute's) to ``out``."""
    tag = tag_of(value)
    out += tag.encode()
    if tag in SCALARS:
        out += SCALARS[tag].pack(value)
    elif tag in _MAKE:
        out += U32.pack(len(value))
        for item in value:
            encode(item, out)
    elif tag == "O":
        encode_object(value, out, with_tag=False)
    elif tag == "C":
        out += U32.pack(ctypes.sizeof(value))
        out += bytes(value)
    elif tag == "A":
        if value.dtype.str != "<f8":
            raise StateError(f"cannot save an array of {value.dtype} (float64 only)")
        out += U8.pack(value.ndim)
        for n in value.shape:
            out += U32.pack(n)
        out += value.tobytes()


def encode_object(obj: Any, out: bytearray, with_tag: bool = True) -> None:
    """Append the declared state of ``obj``."""
    names, crc = declaration(type(obj))
    name = type(obj).__name__.encode()
    if with_tag:
        out += b"O"
    out += U8.pack(len(name)) + name + U32.pack(crc) + U32.pack(len(names))
    for field in names:
        encode(getattr(obj, field), out)


class Reader:
    """Reads tagged values from ``data`` at ``pos``; every read is bounds-checked."""

    def __init__(self, data: bytes, pos: int = 0, end: int | None = None) -> None:
        self.data = bytes(data)
        self.pos = pos
        self.end = len(self.data) if end is None else end

    def take(self, n: int) -> bytes:
        pos = self.pos
        if n < 0 or pos + n > self.end:
            raise StateError(f"truncated: {n} bytes wanted at byte {pos} of {self.end}")
        self.pos = pos + n
        return self.data[pos:pos + n]

    def unpack(self, packer: struct.Struct) -> Any:
        pos = self.pos
        if pos + packer.size > self.end:
            raise StateError(f"truncated: {packer.size} bytes wanted at byte {pos} of "
                             f"{self.end}")
        self.pos = pos + packer.size
        return packer.unpack_from(self.data, pos)[0]

    def text(self, length: struct.Struct) -> str:
        raw = self.take(self.unpack(length))
        try:
            return raw.decode()
        except UnicodeDecodeError:
            raise StateError(f"malformed text at byte {self.pos - len(raw)}") from None

    def value(self, depth: int = 0) -> tuple[str, Any]:
        """One tagged value as ``(tag, value)``; containers and objects hold such pairs."""
        if depth > 16:
            raise StateError("nested too deep")
        tag = chr(self.take(1)[0])
        if tag in SCALARS:
            return tag, self.unpack(SCALARS[tag])
        if tag == "n":
            return tag, None
        if tag in _MAKE:
            count = self.unpack(U32)
            if count > self.end - self.pos:  # every item takes a byte at least
                raise StateError(f"a {KINDS[tag][2:]} of {count} items in "
                                 f"{self.end - self.pos} bytes")
            return tag, [self.value(depth + 1) for _ in range(count)]
        if tag == "O":
            return tag, self.object_fields(depth)
        if tag == "C":
            return tag, self.take(self.unpack(U32))
        if tag == "A":
            shape = tuple(self.unpack(U32) for _ in range(self.unpack(U8)))
            size = 8
            for n in shape:
                size *= n
            return tag, (shape, self.take(size))
        raise StateError(f"unknown field type {tag!r} at byte {self.pos - 1}")

    def object_fields(self, depth: int = 0) -> tuple[str, int, list]:
        name = self.text(U8)
        crc, count = self.unpack(U32), self.unpack(U32)
        if count > self.end - self.pos:
            raise StateError(f"{name}: {count} fields in {self.end - self.pos} bytes")
        return name, crc, [self.value(depth + 1) for _ in range(count)]


def check(target: Any, tree: tuple[str, Any], where: str) -> None:
    """Raise StateError unless ``tree`` can be restored over ``target`` (an attribute's
    current value) without a change of kind, class, declaration or size."""
    tag, value = tree
    expected = tag_of(target)
    if tag != expected:
        raise StateError(f"{where}: the state holds {KINDS.get(tag, tag)}, this model "
                         f"{KINDS[expected]}")
    if tag == "O":
        check_object(target, value, where)
    elif tag in _MAKE:
        objects = [item for item in target if tag_of(item) == "O"]
        if objects and len(objects) != len(value):
            raise StateError(f"{where}: {len(value)} items, this model has {len(target)}")
        for i, item in enumerate(value):
            if objects:
                check(objects[i], item, f"{where}[{i}]")
            elif item[0] in ("O", "C"):
                raise StateError(f"{where}[{i}]: the state holds {KINDS[item[0]]}")
    elif tag == "C" and len(value) != ctypes.sizeof(target):
        raise StateError(f"{where}: {len(value)} bytes, this model's {type(target).__name__} "
                         f"has {ctypes.sizeof(target)}")


def check_object(obj: Any, fields: tuple[str, int, list], where: str) -> None:
    name, crc, values = fields
    names, own_crc = declaration(type(obj))
    if name != type(obj).__name__:
        raise StateError(f"{where}: a state of {name}, this model has {type(obj).__name__}")
    if crc != own_crc or len(values) != len(names):
        raise StateError(f"{where}: {name} declared another STATE when this state was saved")
    for field, item in zip(names, values):
        check(getattr(obj, field), item, f"{where}.{field}")


def restore(target: Any, tree: tuple[str, Any]) -> Any:
    """What the attribute becomes; objects, and C structs, are restored in place."""
    tag, value = tree
    if tag == "O":
        apply_object(target, value)
        return target
    if tag == "C":
        ctypes.memmove(ctypes.addressof(target), value, len(value))
        return target
    if tag in _MAKE:
        if any(tag_of(item) == "O" for item in target):
            for item, sub in zip(target, value):
                restore(item, sub)
            return target
        return _MAKE[tag](_plain(item) for item in value)
    if tag == "A":
        import numpy as np

        shape, data = value
        return np.frombuffer(data, dtype="<f8").reshape(shape).copy()
    return value


def _plain(tree: tuple[str, Any]) -> Any:
    tag, value = tree
    return _MAKE[tag](_plain(item) for item in value) if tag in _MAKE else value


def apply_object(obj: Any, fields: tuple[str, int, list]) -> None:
    """Restore a checked object tree into ``obj``."""
    names = declaration(type(obj))[0]
    for field, item in zip(names, fields[2]):
        setattr(obj, field, restore(getattr(obj, field), item))
    restored = getattr(obj, "state_restored", None)
    if restored is not None:
        restored()


def encode_values(values: Any, out: bytearray) -> None:
    """Append a flat list of scalars (a parameter record, an input vector) as one ``L``."""
    out += b"L" + U32.pack(len(values))
    for value in values:
        tag = tag_of(value)
        out += tag.encode() + SCALARS[tag].pack(value)


def scalars(tree: tuple[str, Any], kinds: Any, where: str) -> list:
    """The values of a decoded ``L`` of scalars whose tags must be ``kinds``, in order."""
    tag, items = tree
    if tag != "L" or len(items) != len(kinds):
        count = len(items) if tag == "L" else 0
        raise StateError(f"{where}: {count} values in the state, {len(kinds)} expected")
    for i, ((item_tag, _), kind) in enumerate(zip(items, kinds)):
        if item_tag != kind:
            raise StateError(f"{where}[{i}]: the state holds {KINDS.get(item_tag, item_tag)}, "
                             f"{KINDS[kind]} expected")
    return [value for _, value in items]



def same(a: Any, b: Any) -> bool:
    """Equal to the bit (0.0 is not -0.0: a restored model must compute what the saved one
    did)."""
    if isinstance(a, float) and isinstance(b, float):
        return SCALARS["d"].pack(a) == SCALARS["d"].pack(b)
    return bool(a == b)

