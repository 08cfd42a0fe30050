"""FMU archives: checked before use, extracted only inside the directory given."""

from __future__ import annotations

import zipfile
from pathlib import Path, PurePosixPath

from ..errors import FmuError


def _escapes(member: str) -> bool:
    name = member.replace("\\", "/")
    return name.startswith("/") or ":" in name or ".." in PurePosixPath(name).parts


def file_version(path: Path) -> tuple[str, int, int, int]:
    """(path, mtime, size, inode): what keys work done once per version of a file."""
    st = path.stat()
    return str(path), st.st_mtime_ns, st.st_size, st.st_ino


def check_archive(fmu_path: Path) -> list[str]:
    """The member names of an FMU; refuses a non-zip and members that escape the archive."""
    try:
        with zipfile.ZipFile(fmu_path) as archive:
            names = archive.namelist()
    except zipfile.BadZipFile:
        raise FmuError(f"{fmu_path}: not an FMU (not a zip archive)") from None
    except OSError as exc:
        raise FmuError(f"{fmu_path}: cannot read: {exc.strerror}") from None
    for member in names:
        if _escapes(member):
            raise FmuError(f"{fmu_path}: archive member '{member}' escapes the FMU (refused)")
    if "modelDescription.xml" not in names:
        raise FmuError(f"{fmu_path}: not an FMU (no modelDescription.xml)")
    return names


def safe_extract(fmu_path: Path, dest: Path, platform: str | None = None) -> None:
    """Extract a checked FMU archive into ``dest``; with ``platform`` (``binaries/`` folder
    name), the binaries of other platforms are left out, as a host loads its own only."""
    names = check_archive(fmu_path)
    if platform is not None:
        names = [n for n in names if not _foreign_binary(n, platform)]
    with zipfile.ZipFile(fmu_path) as archive:
        archive.extractall(dest, names)


def _foreign_binary(member: str, platform: str) -> bool:
    parts = member.replace("\\", "/").split("/")
    return len(parts) > 2 and parts[0] == "binaries" and parts[1] != platform
