"""The studies' progress as one line on stderr, while a command works: only on a terminal
(piped, nothing is shown, so ``--json`` and logs stay clean)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from .app import err


@contextlib.contextmanager
def shown() -> Iterator[None]:
    """Within the block, what the studies say they do is drawn: "Fig. 12: Eq. 11 co-simulated
    at each Bc ━━━━━━━━━━━ 11/21 0:00:42"; it is gone when the block ends."""
    if not err.is_terminal:
        yield
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    from ..studies import progress  # (here: a run imports no study)

    bar = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                   MofNCompleteColumn(), TimeElapsedColumn(), console=err, transient=True)
    current: dict[str, object] = {}

    def show(label: str, done: int, total: int) -> None:
        if current.get("label") != label:
            if "task" in current:
                bar.remove_task(current["task"])  # type: ignore[arg-type]
            current["label"] = label
            current["task"] = bar.add_task(label, total=total or None)
        bar.update(current["task"], completed=done)  # type: ignore[arg-type]

    with bar, progress.shown(show):
        yield
