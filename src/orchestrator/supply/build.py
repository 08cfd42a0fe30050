"""Build the component FMUs with pythonfmu, into a content-addressed cache.

An FMU is rebuilt only when something it is made of changes: its slave script, the adapter, the
hapticfmu sources it bundles, this build code or the pythonfmu version. Each FMU bundles
``hapticfmu/{__init__,errors,signals}.py`` and ``hapticfmu/models`` so it runs wherever Python
and numpy are present.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.resources
import importlib.util
import marshal
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import hapticfmu

from ..errors import BuildError
from . import fmi3, glibc, model_xml
from .archive import file_version

# Built-in FMU key -> (slave script stem, model class name in hapticfmu.models). The key is
# what scenarios name.
_MODELS = {
    "operator": ("hapticfmu_operator", "Operator"),
    "plant": ("hapticfmu_plant", "Plant1DOF"),
    "zoh": ("hapticfmu_zoh", "ZohDac"),
    "dob": ("hapticfmu_dob", "DisturbanceObserver"),
    "wall": ("hapticfmu_wall", "VirtualWall"),
    "controller": ("hapticfmu_controller", "Controller"),
    "motion": ("hapticfmu_motion", "PrescribedMotion"),
    "hand": ("hapticfmu_hand", "Hand"),
    "coupling": ("hapticfmu_coupling", "VirtualCoupling"),
    "tdpa": ("hapticfmu_tdpa", "PassivityControl"),
    "plant6": ("hapticfmu_plant6", "Plant6DOF"),
    "operator6": ("hapticfmu_operator6", "Operator6"),
    "zoh6": ("hapticfmu_zoh6", "ZohDac6"),
    "dob6": ("hapticfmu_dob6", "DisturbanceObserver6"),
    "wall6": ("hapticfmu_wall6", "VirtualWall6"),
    "controller6": ("hapticfmu_controller6", "Controller6"),
    "tdpa6": ("hapticfmu_tdpa6", "PassivityControl6"),
}


class _BuiltinFmus(Mapping[str, tuple[str, Any]]):
    """Key -> (slave script stem, model class). The class is imported when asked for: a run
    of cached FMUs needs none of the host's models (the 6-DOF ones alone take ~30 ms)."""

    def __getitem__(self, key: str) -> tuple[str, Any]:
        from hapticfmu import models

        stem, name = _MODELS[key]
        return stem, getattr(models, name)

    def __contains__(self, key: object) -> bool:
        return key in _MODELS

    def __iter__(self) -> Iterator[str]:
        return iter(_MODELS)

    def __len__(self) -> int:
        return len(_MODELS)


BUILTIN_FMUS: Mapping[str, tuple[str, Any]] = _BuiltinFmus()
ADAPTER = "hapticfmu_slave.py"
# Our Linux FMU binary, in place of pythonfmu's: one library for every FMU of an FMI version
# (the core, and that version's entry layer), and what each FMU tells it (its GUID, the Python
# it was built with) in a manifest in its resources.
RUNTIME_SOURCES = ("runtime/hapticfmu_runtime.c", "runtime/python_embed.c")
RUNTIME_HEADERS = ("runtime/hapticfmu_runtime.h", "runtime/python_embed.h")
ENTRY_LAYERS = {2: "runtime/fmi2_entry.c", 3: "runtime/fmi3_entry.c"}  # FMI version -> layer
LOADER = "runtime/hapticfmu_loader.py"  # resources/hapticfmu_loader.py: the FMU's private imports
MANIFEST = "hapticfmu_runtime.txt"


def libpython() -> str | None:
    """The shared libpython of this interpreter, which C hosts will load (None: static)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / name
    return str(path) if path.is_file() else None


def runtime_manifest(guid: str, platform: str = "linux64") -> str:
    """resources/hapticfmu_runtime.txt: the FMU's GUID (FMI 3: instantiation token) and the
    Python it was built with."""
    lines = [f"# Read by hapticfmu's FMU runtime (binaries/{platform}): see docs/fmus.md, "
             "'Using the FMUs in another tool'.", f"guid {guid}",
             f"python {sys.version_info.major}.{sys.version_info.minor}"]
    if libpython():
        lines.append(f"libpython {libpython()}")
    return "\n".join(lines) + "\n"


def _c_compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc")


def _runtime_binary(cache: Path, fmi: int = 2) -> Path | None:
    """Our FMU binary for Linux of FMI version ``fmi``, compiled once per version of its
    sources, or None (with a warning) where it cannot be built."""
    import fmpy

    compiler = _c_compiler()
    if not sys.platform.startswith("linux") or compiler is None:
        print("hapticfmu: warning: FMUs built with pythonfmu's runtime, not ours (ours needs "
              "Linux and a C compiler): they load in Python hosts only", file=sys.stderr)
        return None
    compiled = (*RUNTIME_SOURCES, ENTRY_LAYERS[fmi])
    sources = [fmu_sources_dir() / name for name in (*compiled, *RUNTIME_HEADERS)]
    headers = Path(fmpy.__file__).parent / "c-code"
    # Only the FMI functions are exported: the runtime's own names (py, python_start) must
    # neither bind to a host's symbols nor to another FMU's runtime. Every source is held to
    # the glibc baseline (2.17) by the flags, not source by source.
    command = [compiler, "-shared", "-fPIC", "-O2", "-pthread", "-fvisibility=hidden", "-I",
               str(headers), *glibc.compile_flags()]
    digest = _hash_sources(" ".join(command), tuple(map(file_version, [*sources, glibc.HEADER])))
    out = cache / "runtime" / f"{digest}.so"
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    handle, partial_name = tempfile.mkstemp(prefix=f".{digest}-", suffix=".so", dir=out.parent)
    os.close(handle)
    partial = Path(partial_name)
    proc = subprocess.run([*command, "-o", str(partial),
                           *(str(fmu_sources_dir() / s) for s in compiled),
                           *glibc.dl_link_flags()], capture_output=True, text=True)
    if proc.returncode != 0:
        partial.unlink(missing_ok=True)
        raise BuildError(f"compiling {RUNTIME_SOURCES[0]} failed: {proc.stderr.strip()}")
    platform = "linux64" if fmi == 2 else fmi3.PLATFORM
    glibc.check(partial, f"the FMU runtime (binaries/{platform})")
    partial.replace(out)
    return out


def compile_kernel(kernel, out: Path) -> Path | None:
    """Compile a model's C kernel module (``SOURCE`` -> ``out``); None without a C compiler."""
    compiler = _c_compiler()
    if compiler is None:
        return None
    # No -ffast-math: the kernel must round like the numpy reference it is tested against.
    proc = subprocess.run([compiler, "-shared", "-fPIC", "-O2", *glibc.compile_flags(), "-o",
                           str(out), str(kernel.SOURCE), "-lm"], capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"compiling {kernel.SOURCE.name} failed: {proc.stderr.strip()}")
    glibc.check(out, f"the C kernel {kernel.SOURCE.name}")
    return out


def _compile_kernel(model_class: type, models_dir: Path) -> None:
    """Compile a model's C kernel into the bundled package, where the model looks for it."""
    kernel = getattr(model_class, "KERNEL", None)
    if kernel is None:
        return
    if compile_kernel(kernel, models_dir / kernel.LIBRARY.name) is None:
        print(f"hapticfmu: warning: no C compiler: {model_class.__name__} runs its numpy "
              "reference (slower, and C hosts may abort at exit)", file=sys.stderr)


@functools.cache  # where the package is installed: fixed for the process
def fmu_sources_dir() -> Path:
    """The slave scripts: inside the installed package, or fmus/ of a source checkout."""
    packaged = Path(str(importlib.resources.files("orchestrator"))) / "fmus"
    if packaged.is_dir():
        return packaged
    checkout = Path(__file__).resolve().parents[3] / "fmus"
    if checkout.is_dir():
        return checkout
    raise BuildError(f"FMU slave scripts not found (looked in {packaged} and {checkout})")


def cache_dir() -> Path:
    """``$HAPTICFMU_CACHE``, else ``$XDG_CACHE_HOME/hapticfmu``, else ``~/.cache/hapticfmu``."""
    if "HAPTICFMU_CACHE" in os.environ:
        return Path(os.environ["HAPTICFMU_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "hapticfmu"


def _bundled_sources() -> list[tuple[Path, str]]:
    """(file, path inside the bundled package) for every hapticfmu file an FMU carries."""
    root = Path(hapticfmu.__file__).parent
    models_dir = root / "models"
    files = [root / "__init__.py", root / "errors.py", root / "signals.py",
             *sorted(models_dir.glob("*.py")),
             *sorted(models_dir.glob("*.c"))]
    return [(f, f.relative_to(root).as_posix()) for f in files]


@functools.cache
def _toolchain() -> str:
    """What builds the FMUs besides their sources, once a process: asking the installed
    packages' metadata and searching PATH cost ~10 ms, and every scenario prepared asks for
    each of its FMUs (an analysis prepares hundreds)."""
    # The installed version, not pythonfmu.__version__: importing its builder costs ~15 ms
    from importlib.metadata import version

    return (f"pythonfmu {version('pythonfmu')}\npython {sys.version_info[:2]} libpython "
            f"{libpython()} cc {_c_compiler()}\n")


@functools.cache
def _source_files(key: str) -> tuple[Path, ...]:
    """The files whose content makes the FMU ``key``: found once a process (a new file in
    the installed package takes a new process, as a new version of the package does)."""
    script = fmu_sources_dir() / f"{_MODELS[key][0]}.py"
    runtime = (*RUNTIME_SOURCES, ENTRY_LAYERS[2], *RUNTIME_HEADERS, LOADER)
    parts = [script, fmu_sources_dir() / ADAPTER, *(fmu_sources_dir() / r for r in runtime),
             Path(__file__), Path(model_xml.__file__), Path(glibc.__file__),
             glibc.HEADER]
    return (*parts, *(f for f, _ in _bundled_sources()))


def _digest(key: str) -> str:
    # Each file's content is hashed once per version of it (stat decides): an edit between
    # two runs of one process still makes a new FMU.
    return _hash_sources(_toolchain(), tuple(map(file_version, _source_files(key))))


@functools.lru_cache(maxsize=256)
def _hash_sources(header: str, versions: tuple[tuple[str, int, int, int], ...]) -> str:
    """The sources' content hash, once per version of them; each file is read once per
    version (the FMUs share most of theirs, and a sweep asks at every point)."""
    h = hashlib.sha256()
    h.update(header.encode())
    for version in versions:
        h.update(Path(version[0]).name.encode())
        h.update(_file_hash(*version))
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1024)
def _file_hash(path: str, mtime_ns: int, size: int, inode: int) -> bytes:
    return hashlib.sha256(Path(path).read_bytes()).digest()


def model_identifier(key: str) -> str:
    return "Haptic" + _MODELS[key][0].removeprefix("hapticfmu_").capitalize()


@contextlib.contextmanager
def _isolated_imports() -> Iterator[None]:
    """pythonfmu imports the script and leaves its folder on sys.path: undo both."""
    saved_path = list(sys.path)
    saved_modules = set(sys.modules)
    try:
        yield
    finally:
        sys.path[:] = saved_path
        for name in set(sys.modules) - saved_modules:
            if name.startswith(("hapticfmu_", "pythonfmu_")):
                del sys.modules[name]


def _build_one(key: str, dest: Path, cache: Path) -> Path:
    from pythonfmu.builder import FmuBuilder

    stem, model_class = BUILTIN_FMUS[key]
    with tempfile.TemporaryDirectory(prefix="hapticfmu-build-") as tmp:
        staging = Path(tmp) / "hapticfmu"
        for source, rel in _bundled_sources():
            (staging / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, staging / rel)
        _compile_kernel(model_class, staging / "models")
        adapter = Path(tmp) / ADAPTER
        shutil.copy2(fmu_sources_dir() / ADAPTER, adapter)
        script = Path(tmp) / "script" / f"{stem}.py"
        script.parent.mkdir()
        shutil.copy2(fmu_sources_dir() / f"{stem}.py", script)
        raw = Path(tmp) / "raw.fmu"
        sys.path.insert(0, tmp)  # the script imports the adapter at build time
        with _isolated_imports():
            FmuBuilder.build_FMU(script, dest=raw, project_files=[staging, adapter],
                                 needsExecutionTool=False)
        tool = f"hapticfmu {hapticfmu.__version__} (PythonFMU)"
        out = dest / f"{model_identifier(key)}.fmu"
        with zipfile.ZipFile(raw) as src:
            guid = ET.fromstring(src.read("modelDescription.xml")).get("guid", "")
        runtime = _runtime_binary(cache)
        linux_binary = f"binaries/linux64/{model_identifier(key)}.so"
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item)
                if item.filename == "modelDescription.xml":
                    data = model_xml.decorate(data, model_class, tool)
                if item.filename == linux_binary and runtime is not None:
                    data = runtime.read_bytes()
                _write_source(dst, item.filename, data)
            if runtime is not None:
                dst.writestr(f"resources/{MANIFEST}", runtime_manifest(guid))
                _write_source(dst, "resources/hapticfmu_loader.py",
                              (fmu_sources_dir() / LOADER).read_bytes())
        return out


def _write_source(archive: zipfile.ZipFile, name: str, data: bytes) -> None:
    """A member, and for the FMU's Python its bytecode: compiling the ~30 modules an FMU
    imports took most of its fmi2Instantiate, on every run (each extracts afresh)."""
    archive.writestr(name, data)
    tag = sys.implementation.cache_tag
    if not (name.startswith("resources/") and name.endswith(".py")) or tag is None:
        return
    # Hash-checked (PEP 552): valid whatever the extracted file's mtime, and a source
    # edited in an extraction is still compiled afresh.
    code = compile(data, name, "exec", dont_inherit=True, optimize=0)
    folder, _, file = name.rpartition("/")
    archive.writestr(f"{folder}/__pycache__/{file[:-3]}.{tag}.pyc",
                     importlib.util.MAGIC_NUMBER + (3).to_bytes(4, "little")
                     + importlib.util.source_hash(data) + marshal.dumps(code))


def _digest3(key: str) -> str:
    """An FMI 3 FMU is made from its FMI 2 twin (see orchestrator.supply.fmi3), and its layer."""
    parts = (Path(fmi3.__file__), fmu_sources_dir() / ENTRY_LAYERS[3])
    return _hash_sources(f"fmi3 of {_digest(key)}\n", tuple(map(file_version, parts)))


def _build_fmi3(key: str, dest: Path, cache: Path) -> Path:
    fmi2 = ensure_fmu(key, cache)
    binary = _runtime_binary(cache, fmi=3)
    if binary is None:
        raise BuildError("FMI 3 FMUs run on our runtime only (Linux and a C compiler)")
    tool = f"hapticfmu {hapticfmu.__version__}"
    return fmi3.write_fmu(fmi2, dest / fmi2.name, BUILTIN_FMUS[key][1], tool, binary,
                          lambda token: runtime_manifest(token, fmi3.PLATFORM))


FMI_VERSIONS = (2, 3)


def ensure_fmu(key: str, cache: Path | None = None, fmi: int = 2) -> Path:
    """The path of the built FMU for ``key`` in FMI version ``fmi`` (2 or 3), building it
    first if the cache lacks it."""
    if key not in _MODELS:
        raise BuildError(f"unknown built-in FMU '{key}' (known: {', '.join(BUILTIN_FMUS)})")
    if fmi not in FMI_VERSIONS:
        raise BuildError(f"FMI version {fmi!r}: the FMUs are built in FMI 2 or 3")
    cache = cache or cache_dir()
    name = f"{key}-{_digest(key)}" if fmi == 2 else f"{key}-fmi3-{_digest3(key)}"
    final_dir = cache / "fmus" / name
    path = final_dir / f"{model_identifier(key)}.fmu"
    if path.is_file():
        return path
    cache.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=cache))
    try:
        if fmi == 2:
            _build_one(key, staging, cache)
        else:
            _build_fmi3(key, staging, cache)
        final_dir.parent.mkdir(parents=True, exist_ok=True)
        try:
            staging.rename(final_dir)  # atomic; loses only to a concurrent build of the same
        except OSError:
            if not path.is_file():
                raise
    except Exception as exc:  # noqa: BLE001 - any build failure becomes one named error
        raise BuildError(f"building FMU '{key}' failed: {exc}") from exc
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return path


def build_all(keys: Iterable[str] | None = None, out_dir: Path | None = None,
              fmi: int = 2) -> dict[str, Path]:
    """Ensure every FMU is built in FMI version ``fmi``; with ``out_dir``, also copy them
    there."""
    paths = {key: ensure_fmu(key, fmi=fmi) for key in (keys or BUILTIN_FMUS)}
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = {key: Path(shutil.copy2(p, out_dir / p.name)) for key, p in paths.items()}
    return paths
