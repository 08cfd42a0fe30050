"""Parsed model descriptions of the built FMUs, kept beside them in the FMU cache: a run of
FMUs built before neither imports lxml nor checks, parses and validates their archives again
(~30 ms for six FMUs). Other FMUs are parsed in every process, as they come and go (a run of
an SSP archive extracts copies of its own)."""

from __future__ import annotations

import contextlib
import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from pathlib import Path

import fmpy
from fmpy.model_description import ModelDescription

from .build import cache_dir

FORMAT = 1  # bump when what is kept changes


def entry(path: Path) -> Path:
    """Where the description of this version of the file at ``path`` is kept."""
    # ctime too: no tool sets it, so a file rewritten in place under the same mtime and size
    # is still a new version
    st = path.stat()
    key = repr((str(path.absolute()), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns,
                st.st_ctime_ns, fmpy.__version__, FORMAT))
    return cache_dir() / "descriptions" / f"{hashlib.sha256(key.encode()).hexdigest()[:32]}"


def description(path: Path, parse: Callable[[], ModelDescription]) -> ModelDescription:
    """``parse()``'s result for this version of the file at ``path``: for an FMU of the
    cache, kept from an earlier process if one parsed it, else parsed now and kept (when the
    cache is writable)."""
    if not path.absolute().is_relative_to((cache_dir() / "fmus").absolute()):
        return parse()
    kept_at = entry(path)
    try:
        with kept_at.open("rb") as file:
            kept = pickle.load(file)
        if isinstance(kept, ModelDescription):
            return kept
    except Exception:  # noqa: BLE001 - missing, truncated or foreign: parse it again
        pass
    md = parse()
    try:
        _keep(kept_at, md)
    except Exception:  # noqa: BLE001 - a cache that cannot keep it (read only, full) is no error
        pass
    return md


def _keep(entry: Path, md: ModelDescription) -> None:
    entry.parent.mkdir(parents=True, exist_ok=True)
    handle, partial = tempfile.mkstemp(prefix=f".{entry.name}-", dir=entry.parent)
    try:
        with os.fdopen(handle, "wb") as file:
            pickle.dump(md, file, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(partial, entry)  # atomic: a concurrent reader sees all of it or nothing
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(partial)
