"""The master's hot path compiled: a whole plan of FMI calls in one ctypes call (stepper.c).

:meth:`Loop.run <orchestrator.loop.Loop.run>` makes a plan's calls from Python, one ctypes call
and its argument conversion per FMI call, and copies each connection between ctypes arrays.
The stepper makes the same calls with the same arguments in the same order from C, so a 6-DOF
point (17 FMI calls, ~50 copies) costs one ctypes call. It is compiled once into the build
cache; without a C compiler, or with ``HAPTICFMU_NATIVE_LOOP=0``, the Python loop runs instead.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

Plan = Sequence[Any]  # a tuple of orchestrator.loop.FmiCall

SOURCE = Path(__file__).with_name("stepper.c")
_REAL = ctypes.sizeof(ctypes.c_double)


class _Copy(ctypes.Structure):
    _fields_ = [("destination", ctypes.c_void_p), ("source", ctypes.c_void_p)]


class _Call(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("handle", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
                ("step", ctypes.c_double), ("first_copy", ctypes.c_size_t),
                ("n_copies", ctypes.c_size_t)]


def enabled() -> bool:
    """False when ``HAPTICFMU_NATIVE_LOOP=0`` asks for the Python loop."""
    return os.environ.get("HAPTICFMU_NATIVE_LOOP", "1") != "0"


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL | None:
    """The compiled stepper (built into the cache on first use), or None without a compiler."""
    from .build import cache_dir

    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None or not SOURCE.is_file():
        return None
    command = [compiler, "-shared", "-fPIC", "-O2", "-fvisibility=hidden"]
    digest = hashlib.sha256(" ".join(command).encode() + SOURCE.read_bytes()).hexdigest()[:16]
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
        Path(partial).replace(out)  # atomic: parallel sweep workers may build it at once
    lib = ctypes.CDLL(str(out))
    lib.hapticfmu_run.restype = ctypes.c_long
    lib.hapticfmu_run.argtypes = [ctypes.POINTER(_Call), ctypes.c_size_t,
                                  ctypes.POINTER(_Copy), ctypes.c_double,
                                  ctypes.POINTER(ctypes.c_int)]
    lib.hapticfmu_within.restype = ctypes.c_int
    lib.hapticfmu_within.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double]
    return lib


class _Native:
    """One plan as the C structs, holding the arrays they point into."""

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        copies = [c for call in plan for c in call.copies]
        self.copies = (_Copy * max(len(copies), 1))(*(
            _Copy(ctypes.addressof(c.destination) + c.i * _REAL,
                  ctypes.addressof(c.source) + c.j * _REAL) for c in copies))
        self.calls = (_Call * max(len(plan), 1))()
        first = 0
        for slot, call in zip(self.calls, plan):
            slot.function = ctypes.cast(call.function, ctypes.c_void_p).value
            slot.first_copy, slot.n_copies = first, len(call.copies)
            first += len(call.copies)
            if call.name == "fmi2DoStep":
                handle, _now, slot.step, _ = call.args
            else:
                handle, vr, slot.n, values = call.args
                slot.vr, slot.values = ctypes.addressof(vr), ctypes.addressof(values)
            slot.handle = handle.value if isinstance(handle, ctypes.c_void_p) else handle
        self.keep = [call.args for call in plan]  # the arrays the structs point into


class Stepper:
    """Runs plans in C: ``run(plan)`` as ``Loop.run(plan)`` for every plan :meth:`prepare`
    was given, at the time in ``now``; any other plan goes to ``fallback`` (the Python loop).
    ``within`` checks the ``signals`` array."""

    def __init__(self, lib: ctypes.CDLL, signals: ctypes.Array, now: ctypes.c_double,
                 fallback: Callable[[Plan], None]) -> None:
        self._run = lib.hapticfmu_run
        self._within = lib.hapticfmu_within
        self._now = now
        self._fallback = fallback
        self._status = ctypes.c_int(0)
        self._status_ref = ctypes.byref(self._status)
        self._native: dict[int, _Native] = {}
        self._signals = ctypes.addressof(signals), len(signals)

    def prepare(self, versions: Iterable[Plan]) -> None:
        """Compile each plan of ``versions`` (a ``Plans.by_residue``)."""
        for plan in versions:
            self._native.setdefault(id(plan), _Native(plan))

    def run(self, plan: Plan) -> None:
        """Make the calls of ``plan`` (see ``Loop.run``), raising the failing FMU's error."""
        native = self._native.get(id(plan))
        if native is None or native.plan is not plan:
            self._fallback(plan)
            return
        now = self._now.value
        failed = self._run(native.calls, len(plan), native.copies, now, self._status_ref)
        if failed >= 0:
            call = plan[failed]
            raise call.instance.failure(call.name, self._status.value, now)

    def within(self, bound: float) -> bool:
        """Every output finite and within ``bound`` (NaN fails)."""
        return bool(self._within(*self._signals, bound))


def for_plans(versions: Iterable[Plan], signals: ctypes.Array, now: ctypes.c_double,
              fallback: Callable[[Plan], None]) -> Stepper | None:
    """A stepper over ``versions``, or None (no compiler, or switched off)."""
    lib = library() if enabled() else None
    if lib is None:
        return None
    stepper = Stepper(lib, signals, now, fallback)
    stepper.prepare(versions)
    return stepper
