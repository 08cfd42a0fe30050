"""The one call behind which a run's points are made: the C stepper, or its Python reference.

``points(loop, master, bound, taps)`` gives the same interface whatever the rates, the pacing,
the recording decimation or the FMI versions: ``resolve(resolve_handle, t, k)`` resolves point
k (Gauss-Seidel or Jacobi), tests every output and keeps its row in each recorder's tap that
asks for it; ``step(step_handle, t, k)`` steps from it. The C stepper (``stepper.CPoints``) is
the path wherever it compiles; :class:`ReferencePoints` makes the same calls from Python, the
tested reference, taken without a C compiler or with ``HAPTICFMU_NATIVE_LOOP=0``.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from typing import Any

from . import stepper
from .observers import RowTap
from .plans import Loop, Plans
from .stepper import BLOCK_FULL, KEPT, CPoints, CTap


class Handover:
    """The master's side of a RowTap: the rows are kept into its ``tap`` (from C, or by
    :meth:`keep`), and handed over to the observer from here."""

    def __init__(self, row_tap: RowTap, signals: ctypes.Array) -> None:
        extra = row_tap.extra
        n_extra = len(extra) if extra is not None else 0
        if row_tap.width != 1 + len(signals) + n_extra or row_tap.count < 1 \
                or row_tap.every < 1:
            raise ValueError(f"a row tap of {row_tap.width} values a row, {row_tap.count} "
                             f"rows, every {row_tap.every} for {len(signals)} signals")
        self.row_tap = row_tap
        self.tap = CTap(ctypes.addressof(row_tap.block), row_tap.width, row_tap.count, 0,
                        row_tap.every, ctypes.addressof(extra) if extra is not None else None,
                        n_extra)
        self._row_bytes = row_tap.width * ctypes.sizeof(ctypes.c_double)
        self._view = memoryview(row_tap.block).cast("B").cast("d")
        self._signals = memoryview(signals).cast("B").cast("d")
        self._extra = memoryview(extra).cast("B").cast("d") if extra is not None else None
        self._closed = False

    def keep(self, k: int) -> bool:
        """Keep point k's row if the tap asks for it (the Python reference of stepper.c's);
        True if the block is now full."""
        if self.tap.every != 1 and k % self.tap.every:
            return False
        return self._row(k)

    def _row(self, k: int) -> bool:
        tap = self.tap
        base, n = tap.rows * tap.width, len(self._signals)
        self._view[base] = k
        self._view[base + 1:base + 1 + n] = self._signals
        if self._extra is not None:
            self._view[base + 1 + n:base + tap.width] = self._extra
        tap.rows += 1
        return tap.rows == tap.count

    def handover(self, last_k: int) -> None:
        rows, self.tap.rows = self.tap.rows, 0
        self.row_tap.filled(rows, last_k)

    def after(self, k: int, logged: bool) -> None:
        """After point k, with new log messages (which go after the rows before point k's) or
        a full block."""
        tap = self.tap
        if not logged:
            if tap.rows == tap.count:
                self.handover(k)
            return
        if tap.every != 1 and k % tap.every:  # point k kept no row
            self.handover(k - 1)
            return
        rows = tap.rows
        tap.rows = rows - 1
        self.handover(k - 1)
        if rows > 1:
            base = tap.block
            ctypes.memmove(base, base + (rows - 1) * self._row_bytes, self._row_bytes)
        tap.rows = 1

    def close(self, last_k: int, completed: bool) -> None:
        """Hand over the rows left; a completed run's last point is always kept."""
        if not self._closed:
            self._closed = True
            if completed and self.tap.every != 1 and last_k % self.tap.every:
                self._row(last_k)
            self.handover(last_k)


def handovers(observers: Sequence[Any], signals: ctypes.Array) -> list[tuple[Any, Handover]]:
    """Each observer offering a RowTap (``row_tap()``), with its Handover."""
    found = []
    for obs in observers:
        offer = getattr(obs, "row_tap", None)
        row_tap = offer() if offer is not None else None
        if row_tap is not None:
            found.append((obs, Handover(row_tap, signals)))
    return found


class ReferencePoints:
    """The points of ``stepper.CPoints`` made from Python: the same calls (``Loop.run``), the
    same test (``Loop.check``), the same rows (``Handover.keep``); its failures raise at once."""

    resolve_handle: int | None = None  # (what the C side's functions take first)
    step_handle: int | None = None

    def __init__(self, loop: Loop, resolve: Plans, steps: Plans, bound: float,
                 taps: Sequence[Handover]) -> None:
        self._loop, self._resolve, self._steps = loop, resolve, steps
        self._bound = bound
        self._taps = tuple(taps)

    def resolve(self, _handle: int | None, t: float, k: int) -> int:
        self._loop.run(self._resolve.at(k))
        self._loop.check(t, self._bound)
        outcome = KEPT
        for tap in self._taps:
            if tap.keep(k):
                outcome = BLOCK_FULL
        return outcome

    def step(self, _handle: int | None, t: float, k: int) -> int:
        self._loop.run(self._steps.at(k))
        return -1

    def failed(self, code: int, t: float, blame: Any) -> None:
        raise AssertionError(f"the Python reference returned {code}")  # it raises instead

    def step_failed(self, code: int, t: float) -> None:
        raise AssertionError(f"the Python reference returned {code}")


def points(loop: Loop, master: str, bound: float,
           taps: Sequence[Handover]) -> CPoints | ReferencePoints:
    """The run's points, ``master`` ("gauss-seidel" or "jacobi") resolving them: from C where
    the stepper compiles and is not switched off, else from the Python reference."""
    resolve = loop.jacobi if master == "jacobi" else loop.gauss_seidel
    lib = stepper.library() if stepper.enabled() else None
    if lib is None:
        return ReferencePoints(loop, resolve, loop.steps, bound, taps)
    return CPoints(lib, resolve.calls, loop.steps.calls, loop.signals, bound, loop.limits,
                   [tap.tap for tap in taps])
