"""Output paths checked before any work starts: a command that would compute for a minute and
then fail on its output path refuses it at once instead, in one line (exit 2)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..errors import ScenarioError


def picture_kinds() -> tuple[str, ...]:
    """The file extensions matplotlib can write ('.png', '.pdf', '.svg', ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(f".{kind}" for kind in sorted(FigureCanvasBase.get_supported_filetypes()))


def writable_file(path: Path | None, option: str, kinds: tuple[str, ...] = (),
                  parents: bool = False) -> Path | None:
    """``path`` (None passes) if a file can be written there: its extension one of
    ``kinds`` (any if empty), not a directory, its directory there (or made, with
    ``parents``) and writable. Nothing is left behind by the check."""
    if path is None:
        return None
    if kinds and path.suffix.lower() not in kinds:
        raise ScenarioError(f"{option} {path}: cannot write a '{path.suffix}' file (expected "
                            f"{', '.join(kinds)})")
    if path.is_dir():
        raise ScenarioError(f"{option} {path}: is a directory")
    parent = path.parent if parents else _existing_parent(path, option)
    if path.exists():
        try:
            with open(path, "ab"):
                pass
        except OSError as exc:
            raise ScenarioError(f"{option} {path}: cannot write: {exc.strerror}") from None
        return path
    writable_dir(parent, option, shown=path)
    return path


def writable_dir(path: Path | None, option: str, shown: Path | None = None) -> Path | None:
    """``path`` (None passes) if files can be made in it, or in the nearest directory above
    it that exists (the command makes the rest)."""
    if path is None:
        return None
    shown = shown or path
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ScenarioError(f"{option} {shown}: {existing} is not a directory")
    try:
        probe = tempfile.NamedTemporaryFile(dir=existing, prefix=".hapticfmu-check-")
    except OSError as exc:
        raise ScenarioError(f"{option} {shown}: cannot write in {existing}: "
                            f"{exc.strerror}") from None
    with contextlib.suppress(OSError):
        probe.close()
    return path


def _existing_parent(path: Path, option: str) -> Path:
    parent = path.parent if str(path.parent) else Path(os.curdir)
    if not parent.is_dir():
        raise ScenarioError(f"{option} {path}: no such directory: {parent}")
    return parent
