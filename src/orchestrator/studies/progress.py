"""What a long study is doing, for whoever shows it (the command line's progress bar on a
terminal): a label, how many of how many. A study says it with ``each`` or ``task``; nothing
is shown, and nothing costs, unless a caller set a ``shown`` callback."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextvars import ContextVar
from typing import TypeVar

T = TypeVar("T")

# (label, done, total) each time a task starts or advances
Shown = Callable[[str, int, int], None]
_shown: ContextVar[Shown | None] = ContextVar("hapticfmu_progress", default=None)


@contextlib.contextmanager
def shown(callback: Shown) -> Iterator[None]:
    """Within the block, the studies' progress goes to ``callback(label, done, total)``."""
    token = _shown.set(callback)
    try:
        yield
    finally:
        _shown.reset(token)


def task(label: str, total: int) -> Callable[[], None]:
    """Say that ``label`` starts, ``total`` parts; the function returned says one more is
    done ("Fig. 12: 11 of 21 points")."""
    callback = _shown.get()
    if callback is None:
        return _nothing
    done = 0
    callback(label, done, total)

    def advance() -> None:
        nonlocal done
        done += 1
        callback(label, done, total)

    return advance


def each(label: str, items: Sequence[T] | Iterable[T]) -> Iterator[T]:
    """``items``, one by one, each said done once the caller asks for the next."""
    items = list(items)
    advance = task(label, len(items))
    for item in items:
        yield item
        advance()


def _nothing() -> None:
    pass


@contextlib.contextmanager
def stage(name: str) -> Iterator[None]:
    """Within the block, every task's label is prefixed with ``name`` ("Fig. 12: ...");
    the stage itself is said at once, as a task of no known size."""
    callback = _shown.get()
    if callback is None:
        yield
        return
    callback(name, 0, 0)
    token = _shown.set(lambda label, done, total: callback(f"{name}: {label}", done, total))
    try:
        yield
    finally:
        _shown.reset(token)
