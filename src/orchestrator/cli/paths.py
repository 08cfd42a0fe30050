"""Output paths checked before any work starts: a command that would compute for a minute and
then fail on its output path refuses it at once instead, in one line (exit 2)."""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path

from ..errors import ScenarioError


def picture_kinds() -> tuple[str, ...]:
    """The file extensions matplotlib can write ('.png', '.pdf', '.svg', ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{kind}" for kind in sorted(FigureCanvasBase.get_supported_filetypes()))


def writable_file(path: Path | None, option: str, kinds: tuple[str, ...] = (),
                  what: str = "") -> Path | None:
    """``path`` (None passes) if a file can be written there: its extension one of
    ``kinds`` (any if empty), its directory there and writable. ``what`` names the file in
    the message ("the table"). Nothing is left behind by the check."""
    if path is None:
        return None
    if kinds and path.suffix.lower() not in kinds:
        kind = f"a '{path.suffix}' file" if path.suffix else "a file without an extension"
        raise ScenarioError(f"{option} {path}: cannot write {kind} (expected "
                            f"{', '.join(kinds)})")
    refusal = f"{option} {path}: cannot write{' ' + what if what else ''}"
    if path.is_dir():
        raise ScenarioError(f"{refusal}: {os.strerror(errno.EISDIR)}")
    if path.exists():
        try:
            with open(path, "ab"):  # opened, not changed
                pass
        except OSError as exc:
            raise ScenarioError(f"{refusal}: {exc.strerror}") from None
        return path
    parent = path.parent
    if not parent.is_dir():
        raise ScenarioError(f"{refusal}: {_missing(parent)}")
    _probe(parent, refusal)
    return path


def writable_dir(path: Path | None, option: str) -> Path | None:
    """``path`` (None passes) if files can be made in it, or in the nearest directory above
    it that exists (the command makes the rest)."""
    if path is None:
        return None
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    refusal = f"{option} {path}: cannot write"
    if not existing.is_dir():
        raise ScenarioError(f"{refusal}: {os.strerror(errno.ENOTDIR)}")
    _probe(existing, refusal)
    return path


def _missing(directory: Path) -> str:
    """Why ``directory`` cannot hold a file: it is missing, or a file is on its way."""
    above = directory
    while not above.exists() and above != above.parent:
        above = above.parent
    return os.strerror(errno.ENOENT if above.is_dir() else errno.ENOTDIR)


def _probe(directory: Path, refusal: str) -> None:
    """A file made and removed in ``directory`` (permissions alone do not say it: root, a
    read-only mount, /sys)."""
    try:
        probe = tempfile.NamedTemporaryFile(dir=directory, prefix=".hapticfmu-check-")
    except OSError as exc:
        raise ScenarioError(f"{refusal}: {exc.strerror}") from None
    with contextlib.suppress(OSError):
        probe.close()
