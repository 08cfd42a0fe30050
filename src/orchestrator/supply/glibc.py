"""The glibc baseline of the binaries we compile: 2.17, what manylinux2014 wheels promise.

The FMU runtime, the 6-DOF plant's kernel and the stepper are compiled on the user's machine
by the user's compiler. :func:`compile_flags` force-includes ``glibc_baseline.h``, whose
``.symver`` directives bind our references to the old versions glibc keeps (the header says
why this rather than a toolchain that targets an old glibc); :func:`check` reads a built
binary's needs and warns once of any symbol above the baseline, so no user is silently left
with FMUs that an older Linux refuses. Used at build time only: the run path never imports
the ELF reader.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

BASELINE = (2, 17)
HEADER = Path(__file__).with_name("glibc_baseline.h")
_VERSION = re.compile(r"GLIBC_(\d+(?:\.\d+)*)$")


def _linux() -> bool:
    return sys.platform.startswith("linux")


def compile_flags() -> list[str]:
    """The compiler flags that hold the baseline (none off Linux)."""
    return ["-include", str(HEADER)] if _linux() else []


def _glibc() -> bool:
    try:
        return (os.confstr("CS_GNU_LIBC_VERSION") or "").startswith("glibc")
    except (AttributeError, OSError, ValueError):  # not glibc (musl), or no confstr
        return False


def dl_link_flags() -> list[str]:
    """Linker flags for a library that calls dlopen or pthread functions.

    Bound to their old versions, those live in libdl.so.2 and libpthread.so.0 on a glibc
    older than 2.34; a newer one has only stubs there, which the linker would drop: keep both
    as dependencies (``-l:`` names the file: glibc 2.34+ has no ``libdl.so``)."""
    if not (_linux() and _glibc()):
        return ["-ldl"]
    return ["-Wl,--push-state,--no-as-needed", "-l:libdl.so.2", "-l:libpthread.so.0",
            "-Wl,--pop-state"]


def versioned(version: str) -> tuple[int, ...] | None:
    """``GLIBC_2.34`` -> (2, 34); None for any other version name."""
    match = _VERSION.match(version)
    return tuple(int(part) for part in match.group(1).split(".")) if match else None


def glibc_needs(binary: Path) -> dict[str, str]:
    """Every undefined dynamic symbol of ``binary`` bound to a GLIBC_* version: name -> version."""
    # build time only (see the module docstring)
    from elftools.elf.elffile import ELFFile
    from elftools.elf.gnuversions import GNUVerNeedSection, GNUVerSymSection
    from elftools.elf.sections import SymbolTableSection

    with binary.open("rb") as stream:
        elf = ELFFile(stream)
        dynsym = elf.get_section_by_name(".dynsym")
        versym = elf.get_section_by_name(".gnu.version")
        verneed = elf.get_section_by_name(".gnu.version_r")
        if not (isinstance(dynsym, SymbolTableSection) and isinstance(versym, GNUVerSymSection)
                and isinstance(verneed, GNUVerNeedSection)):
            return {}  # linked statically, or no versioned symbol
        names = {aux["vna_other"]: aux.name
                 for _, auxes in verneed.iter_versions() for aux in auxes}
        needs = {}
        for index, symbol in enumerate(dynsym.iter_symbols()):
            ndx = versym.get_symbol(index)["ndx"]  # an int, or a name for local/global
            version = names.get(ndx) if isinstance(ndx, int) else None
            if symbol["st_shndx"] == "SHN_UNDEF" and version and versioned(version):
                needs[symbol.name] = version
        return needs


def above_baseline(binary: Path) -> dict[str, str]:
    """The symbols of ``binary`` that need a glibc newer than the baseline."""
    return {name: version for name, version in glibc_needs(binary).items()
            if (versioned(version) or ()) > BASELINE}


def check(binary: Path, what: str) -> list[str]:
    """Warn (one line on stderr) if ``binary`` needs a glibc above the baseline; returns the
    symbols that do, as ``name@version``. A binary it cannot read is not checked."""
    if not _linux():
        return []
    from elftools.common.exceptions import ELFError

    try:
        above = above_baseline(binary)
    except (ELFError, OSError) as exc:
        print(f"hapticfmu: warning: cannot read the glibc needs of {what} ({binary}): {exc}",
              file=sys.stderr)
        return []
    if not above:
        return []
    newest = max(above.values(), key=lambda v: versioned(v) or ())
    symbols = [f"{name}@{version}" for name, version in sorted(above.items())]
    print(f"hapticfmu: warning: {what} needs {', '.join(symbols)}: it loads only on glibc "
          f"{newest.removeprefix('GLIBC_')} or newer, not on every Linux since glibc "
          f"{'.'.join(map(str, BASELINE))} (see docs/fmus.md, 'What a machine needs')",
          file=sys.stderr)
    return symbols
