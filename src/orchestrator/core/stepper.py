"""The master's hot path compiled: a whole plan of FMI calls in one ctypes call (stepper.c).

:meth:`Loop.run <orchestrator.core.plans.Loop.run>` makes a plan's calls from Python, one ctypes
call and its argument conversion per FMI call, and copies each connection between ctypes arrays.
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Plan = Sequence[Any]  # a tuple of orchestrator.core.plans.FmiCall

SOURCE = Path(__file__).with_name("stepper.c")
_REAL = ctypes.sizeof(ctypes.c_double)


class _Copy(ctypes.Structure):
    _fields_ = [("destination", ctypes.c_void_p), ("source", ctypes.c_void_p)]


class _Call(ctypes.Structure):
    _fields_ = [("function", ctypes.c_void_p), ("handle", ctypes.c_void_p),
                ("vr", ctypes.c_void_p), ("n", ctypes.c_size_t), ("values", ctypes.c_void_p),
                ("step", ctypes.c_double), ("first_copy", ctypes.c_size_t),
                ("n_copies", ctypes.c_size_t), ("kind", ctypes.c_int),
                ("event", ctypes.c_void_p), ("terminate", ctypes.c_void_p),
                ("early", ctypes.c_void_p), ("last", ctypes.c_void_p)]


VALUES2, STEP2, VALUES3, STEP3 = range(4)  # a call's kind (stepper.c)


def enabled() -> bool:
    """False when ``HAPTICFMU_NATIVE_LOOP=0`` asks for the Python loop."""
    return os.environ.get("HAPTICFMU_NATIVE_LOOP", "1") != "0"


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL | None:
    """The compiled stepper (built into the cache on first use), or None without a compiler."""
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
    lib = ctypes.CDLL(str(out))
    lib.hapticfmu_run.restype = ctypes.c_long
    lib.hapticfmu_run.argtypes = [ctypes.POINTER(_Call), ctypes.c_size_t,
                                  ctypes.POINTER(_Copy), ctypes.c_double,
                                  ctypes.POINTER(ctypes.c_int)]
    lib.hapticfmu_point.restype = ctypes.c_long
    lib.hapticfmu_point.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double]
    lib.hapticfmu_within.restype = ctypes.c_int
    lib.hapticfmu_within.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double]
    return lib


# The instance's logger behind hapticfmu_log: (instance, status, category, formatted text)
TextLogger = ctypes.CFUNCTYPE(None, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                              ctypes.c_char_p)


def log_formatter() -> int | None:
    """The address of hapticfmu_log, an FMI logger that formats each message and hands it to
    the ``TextLogger`` given as componentEnvironment; None without the compiled stepper."""
    lib = library()
    return None if lib is None else ctypes.cast(lib.hapticfmu_log, ctypes.c_void_p).value


class Tap(ctypes.Structure):
    """A recorder's block as the C side fills it (see ``Stepper.points``)."""

    _fields_ = [("block", ctypes.c_void_p), ("width", ctypes.c_size_t),
                ("count", ctypes.c_size_t), ("rows", ctypes.c_size_t)]


class _Point(ctypes.Structure):
    _fields_ = [("calls", ctypes.c_void_p), ("n", ctypes.c_size_t), ("copies", ctypes.c_void_p),
                ("signals", ctypes.c_void_p), ("n_signals", ctypes.c_size_t),
                ("bound", ctypes.c_double), ("tap", ctypes.c_void_p), ("status", ctypes.c_int)]


KEPT, OUT_OF_BOUND, BLOCK_FULL = -1, -2, -3  # hapticfmu_point's outcomes besides a failure


class Points:
    """Resolving points from C: ``function(address(plan), t, k)`` runs the resolve ``plan``,
    tests every output against the bound and keeps the row in ``tap``; it returns KEPT,
    OUT_OF_BOUND, BLOCK_FULL or the failing call's index (``raise_failure``)."""

    def __init__(self, stepper: Stepper, bound: float, tap: Tap | None) -> None:
        self.function = stepper.lib.hapticfmu_point
        self._points = {key: _Point(ctypes.addressof(native.calls), len(native.plan),
                                    ctypes.addressof(native.copies), stepper.signals[0],
                                    stepper.signals[1], bound,
                                    ctypes.addressof(tap) if tap is not None else None, 0)
                        for key, native in stepper.native.items()}
        self._addresses = {key: ctypes.addressof(p) for key, p in self._points.items()}
        self._plans = {key: native.plan for key, native in stepper.native.items()}

    def address(self, plan: Plan) -> int:
        """The C side of a prepared plan (KeyError for any other)."""
        if self._plans[id(plan)] is not plan:
            raise KeyError("a plan the stepper was not given")
        return self._addresses[id(plan)]

    def raise_failure(self, plan: Plan, failed: int, t: float) -> None:
        """Raise the error of ``plan``'s call ``failed``."""
        call = plan[failed]
        raise call.instance.failure(call.name, self._points[id(plan)].status, t)


@dataclass(frozen=True)
class RowTap:
    """Rows the master writes from C instead of calling an observer's ``record`` per point.

    ``block`` holds ``count`` rows of ``width`` doubles, each [k, every Real output...] in
    ``Signals.values``' order. ``filled(rows, last_k)`` is called when its first ``rows`` rows
    hold points up to ``last_k`` (the block is full, an FMU logged, or the run ended; rows may
    be 0) and the block is then refilled from its first row. An observer offers one through
    ``row_tap()``; the master takes it where its plans run from C, and calls ``record``
    otherwise.
    """

    block: ctypes.Array
    width: int
    count: int
    filled: Callable[[int, int], None]


class Handover:
    """The master's side of a RowTap: the C side's ``tap`` fills it; this hands it over."""

    def __init__(self, row_tap: RowTap, n_signals: int) -> None:
        if row_tap.width != 1 + n_signals or row_tap.count < 1:
            raise ValueError(f"a row tap of {row_tap.width} values a row for {n_signals} "
                             "signals")
        self.row_tap = row_tap
        self.tap = Tap(ctypes.addressof(row_tap.block), row_tap.width, row_tap.count, 0)
        self._row_bytes = row_tap.width * _REAL
        self._closed = False

    def handover(self, last_k: int) -> None:
        rows, self.tap.rows = self.tap.rows, 0
        self.row_tap.filled(rows, last_k)

    def logged(self, k: int) -> None:
        """Hand over the rows before point k's, then move its row (the last) to the first."""
        rows = self.tap.rows
        self.tap.rows = rows - 1
        self.handover(k - 1)
        if rows > 1:
            base = self.tap.block
            ctypes.memmove(base, base + (rows - 1) * self._row_bytes, self._row_bytes)
        self.tap.rows = 1

    def after(self, k: int, logged: bool, logs: int) -> int:
        """After point k was kept with new log messages (which go after the rows before it)
        or a full block; returns ``logs``, the messages now seen."""
        if logged:
            self.logged(k)
        else:
            self.handover(k)
        return logs

    def close(self, last_k: int) -> None:
        if not self._closed:
            self._closed = True
            self.handover(last_k)


def handover_for(observers: Sequence[Any], signals: ctypes.Array) -> tuple[Any, Handover | None]:
    """The first observer offering a RowTap (``row_tap()``), and its Handover."""
    for obs in observers:
        offer = getattr(obs, "row_tap", None)
        row_tap = offer() if offer is not None else None
        if row_tap is not None:
            return obs, Handover(row_tap, len(signals))
    return None, None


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
        self.keep = [call.args for call in plan]  # the arrays the structs point into


class Stepper:
    """Runs plans in C: ``run(plan)`` as ``Loop.run(plan)`` for every plan :meth:`prepare`
    was given, at the time in ``now``; any other plan goes to ``fallback`` (the Python loop).
    ``within`` checks the ``signals`` array."""

    def __init__(self, lib: ctypes.CDLL, signals: ctypes.Array, now: ctypes.c_double,
                 fallback: Callable[[Plan], None]) -> None:
        self.lib = lib
        self._run = lib.hapticfmu_run
        self._within = lib.hapticfmu_within
        self._now = now
        self._fallback = fallback
        self._status = ctypes.c_int(0)
        self._status_ref = ctypes.byref(self._status)
        self.native: dict[int, _Native] = {}
        self.signals = ctypes.addressof(signals), len(signals)

    def prepare(self, versions: Iterable[Plan]) -> None:
        """Compile each plan of ``versions`` (a ``Plans.by_residue``)."""
        for plan in versions:
            self.native.setdefault(id(plan), _Native(plan))

    def run(self, plan: Plan) -> None:
        """Make the calls of ``plan`` (see ``Loop.run``), raising the failing FMU's error."""
        native = self.native.get(id(plan))
        if native is None or native.plan is not plan:
            self._fallback(plan)
            return
        now = self._now.value
        failed = self._run(native.calls, len(plan), native.copies, now, self._status_ref)
        if failed >= 0:
            call = plan[failed]
            raise call.instance.failure(call.name, self._status.value, now)

    def points(self, bound: float, tap: Tap | None = None) -> Points:
        """Resolve points from C, with the divergence test at ``bound``, into ``tap``."""
        return Points(self, bound, tap)

    def within(self, bound: float) -> bool:
        """Every output finite and within ``bound`` (NaN fails)."""
        return bool(self._within(*self.signals, bound))


def for_plans(versions: Iterable[Plan], signals: ctypes.Array, now: ctypes.c_double,
              fallback: Callable[[Plan], None]) -> Stepper | None:
    """A stepper over ``versions``, or None (no compiler, or switched off)."""
    lib = library() if enabled() else None
    if lib is None:
        return None
    stepper = Stepper(lib, signals, now, fallback)
    stepper.prepare(versions)
    return stepper
