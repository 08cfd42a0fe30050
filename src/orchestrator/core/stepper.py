"""The master's hot path compiled: a point's resolve, or its steps, in one ctypes call (stepper.c).

From Python (``orchestrator.core.hot_path``, the reference) every FMI call is a ctypes call
with its argument conversion, and every connection a ctypes array copy. The stepper makes the
same calls with the same arguments in the same order from C, with the divergence test and the
recorders' rows, so a 6-DOF point (17 FMI calls, ~50 copies) costs one ctypes call. It is
compiled once into the build cache; without a C compiler, or with ``HAPTICFMU_NATIVE_LOOP=0``,
the Python reference runs instead. The structs below mirror stepper.c's, which exports its
layout: a library whose layout differs from them is refused when it loads.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import BuildError

SOURCE = Path(__file__).with_name("stepper.c")
_REAL = ctypes.sizeof(ctypes.c_double)


class CCopy(ctypes.Structure):
    _fields_ = [("destination", ctypes.c_void_p), ("source", ctypes.c_void_p)]


class CCall(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("handle", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
                ("step", ctypes.c_double), ("first_copy", ctypes.c_size_t),
                ("n_copies", ctypes.c_size_t), ("kind", ctypes.c_int),
                ("event", ctypes.c_void_p), ("terminate", ctypes.c_void_p),
                ("early", ctypes.c_void_p), ("last", ctypes.c_void_p),
                ("every", ctypes.c_longlong)]


class CTap(ctypes.Structure):
    """A recorder's block as the C side fills it (``hot_path.Handover`` hands it over)."""

    _fields_ = [("block", ctypes.c_void_p), ("width", ctypes.c_size_t),
                ("count", ctypes.c_size_t), ("rows", ctypes.c_size_t),
                ("every", ctypes.c_longlong), ("extra", ctypes.c_void_p),
                ("n_extra", ctypes.c_size_t)]


class CLimit(ctypes.Structure):
    _fields_ = [("index", ctypes.c_size_t), ("limit", ctypes.c_double)]


class CPoint(ctypes.Structure):
    _fields_ = [("calls", ctypes.c_void_p), ("n", ctypes.c_size_t), ("copies", ctypes.c_void_p),
                ("signals", ctypes.c_void_p), ("n_signals", ctypes.c_size_t),
                ("bound", ctypes.c_double), ("limits", ctypes.c_void_p),
                ("n_limits", ctypes.c_size_t), ("taps", ctypes.c_void_p),
                ("n_taps", ctypes.c_size_t), ("status", ctypes.c_int)]


VALUES2, STEP2, VALUES3, STEP3 = range(4)  # a call's kind
WARNING = 1  # fmi2Warning, fmi3Warning: a status above it stops the run
KEPT, OUT_OF_BOUND, BLOCK_FULL = -1, -2, -3  # a point's outcomes besides a failing call
MIRROR = {"Copy": CCopy, "Call": CCall, "Tap": CTap, "Limit": CLimit, "Point": CPoint}
CONSTANTS = {"VALUES2": VALUES2, "STEP2": STEP2, "VALUES3": VALUES3, "STEP3": STEP3,
             "WARNING": WARNING, "KEPT": KEPT, "OUT_OF_BOUND": OUT_OF_BOUND,
             "BLOCK_FULL": BLOCK_FULL}


class _Layout(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("value", ctypes.c_longlong)]


def mirrored(structs: dict[str, type[ctypes.Structure]],
             constants: dict[str, int]) -> dict[str, int]:
    """The layout the ctypes side assumes: each struct's size and fields' offsets, by C name,
    and the constants."""
    found: dict[str, int] = {}
    for name, struct in structs.items():
        found[name] = ctypes.sizeof(struct)
        for field in struct._fields_:
            found[f"{name}.{field[0]}"] = getattr(struct, field[0]).offset
    return {**found, **constants}


def check_layout(lib: ctypes.CDLL, structs: dict[str, type[ctypes.Structure]] = MIRROR,
                 constants: dict[str, int] = CONSTANTS) -> None:
    """Raise BuildError naming the first size, offset or constant where the compiled stepper
    (its ``hapticfmu_layout`` table) and the ctypes mirror differ."""
    lib.hapticfmu_layout.restype = ctypes.POINTER(_Layout)
    lib.hapticfmu_layout.argtypes = [ctypes.POINTER(ctypes.c_size_t)]
    n = ctypes.c_size_t(0)
    table = lib.hapticfmu_layout(ctypes.byref(n))
    in_c = {table[i].name.decode(): table[i].value for i in range(n.value)}
    in_python = mirrored(structs, constants)
    for name in sorted(in_c.keys() | in_python.keys()):
        c, py = in_c.get(name, "absent"), in_python.get(name, "absent")
        if c != py:
            raise BuildError(f"{SOURCE.name} and {Path(__file__).name} disagree: {name} is "
                             f"{c} in C, {py} in the ctypes mirror")


def enabled() -> bool:
    """False when ``HAPTICFMU_NATIVE_LOOP=0`` asks for the Python reference."""
    return os.environ.get("HAPTICFMU_NATIVE_LOOP", "1") != "0"


def _compiled() -> Path | None:
    """The stepper's library in the cache (compiled on first use), None without a compiler."""
    from ..supply import glibc
    from ..supply.build import cache_dir

    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None or not SOURCE.is_file():
        return None
    command = [compiler, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", *glibc.compile_flags()]
    digest = hashlib.sha256(" ".join(command).encode() + SOURCE.read_bytes()
                            + glibc.HEADER.read_bytes()).hexdigest()[:16]
    out = cache_dir() / "stepper" / f"{digest}.so"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        handle, partial = tempfile.mkstemp(prefix=".stepper-", suffix=".so", dir=out.parent)
        os.close(handle)
        proc = subprocess.run([*command, "-o", partial, str(SOURCE), "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            Path(partial).unlink(missing_ok=True)
            return None
        glibc.check(Path(partial), "the master's stepper")
        Path(partial).replace(out)  # atomic: parallel sweep workers may build it at once
    return out


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL | None:
    """The compiled stepper, its layout checked against the mirror; None without a compiler."""
    out = _compiled()
    if out is None:
        return None
    lib = ctypes.CDLL(str(out))
    check_layout(lib)
    for name in ("hapticfmu_point", "hapticfmu_step"):
        function = getattr(lib, name)
        function.restype = ctypes.c_long
        function.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_longlong]
    return lib


# The instance's logger behind hapticfmu_log: (instance, status, category, formatted text)
TextLogger = ctypes.CFUNCTYPE(None, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                              ctypes.c_char_p)


def log_formatter() -> int | None:
    """The address of hapticfmu_log, an FMI logger that formats each message and hands it to
    the ``TextLogger`` given as componentEnvironment; None without the compiled stepper."""
    lib = library()
    return None if lib is None else ctypes.cast(lib.hapticfmu_log, ctypes.c_void_p).value


Plan = Sequence[Any]  # (decimation, orchestrator.core.plans.FmiCall) pairs: Plans.calls


class _Native:
    """A plan's calls as the C structs (each with its decimation), holding what they point
    into."""

    def __init__(self, plan: Plan) -> None:
        self.plan = tuple(call for _, call in plan)
        copies = [c for call in self.plan for c in call.copies]
        self.copies = (CCopy * max(len(copies), 1))(*(
            CCopy(ctypes.addressof(c.destination) + c.i * _REAL,
                  ctypes.addressof(c.source) + c.j * _REAL) for c in copies))
        self.calls = (CCall * max(len(plan), 1))()
        first = 0
        for slot, (every, call) in zip(self.calls, plan):
            slot.function = ctypes.cast(call.function, ctypes.c_void_p).value
            slot.first_copy, slot.n_copies, slot.every = first, len(call.copies), every
            first += len(call.copies)
            fmi3 = call.name.startswith("fmi3")
            if call.name.endswith("DoStep"):
                handle, _now, slot.step = call.args[:3]
                slot.kind = STEP3 if fmi3 else STEP2
                if fmi3:  # where fmi3DoStep writes its outputs: the instance's
                    slot.event, slot.terminate, slot.early, slot.last = map(
                        ctypes.addressof, call.instance.step_outputs)
            else:
                handle, vr, slot.n, values = call.args[:4]
                slot.vr, slot.values = ctypes.addressof(vr), ctypes.addressof(values)
                slot.kind = VALUES3 if fmi3 else VALUES2
            slot.handle = handle.value if isinstance(handle, ctypes.c_void_p) else handle
        self.keep = [call.args for call in self.plan]  # the arrays the structs point into


class CPoints:
    """A run's points made from C: ``resolve(resolve_handle, t, k)`` makes the resolve's calls
    due at k, tests every output (finite, within ``bound`` and its own limit) and keeps the
    row in each tap due; it returns KEPT, BLOCK_FULL, OUT_OF_BOUND or the failing call's index
    (``failed`` raises its error). ``step(step_handle, t, k)`` steps from point k: -1 or the
    failing call's index (``step_failed``)."""

    def __init__(self, lib: ctypes.CDLL, resolve: Plan, steps: Plan, signals: ctypes.Array,
                 bound: float, limits: Sequence[tuple[int, float]],
                 taps: Sequence[CTap]) -> None:
        self.resolve, self.step = lib.hapticfmu_point, lib.hapticfmu_step
        self._limits = (CLimit * max(len(limits), 1))(*(CLimit(i, v) for i, v in limits))
        self._taps = (ctypes.POINTER(CTap) * max(len(taps), 1))(
            *(ctypes.pointer(tap) for tap in taps))
        self._native = _Native(resolve), _Native(steps)
        self._points = tuple(
            CPoint(ctypes.addressof(native.calls), len(native.plan),
                   ctypes.addressof(native.copies), ctypes.addressof(signals), len(signals),
                   bound, ctypes.addressof(self._limits), len(limits),
                   ctypes.addressof(self._taps), len(taps), 0)
            for native in self._native)
        self._points[1].n_signals = 0  # (a step tests nothing)
        self.resolve_handle, self.step_handle = map(ctypes.addressof, self._points)

    def failed(self, code: int, t: float, blame: Any) -> None:
        """Raise what stopped point t: ``blame(t)`` for an output out of bound, or the error
        of the failing call."""
        if code == OUT_OF_BOUND:
            blame(t)
        self._raise(0, code, t)

    def step_failed(self, code: int, t: float) -> None:
        self._raise(1, code, t)

    def _raise(self, which: int, code: int, t: float) -> None:
        call = self._native[which].plan[code]
        raise call.instance.failure(call.name, self._points[which].status, t)
