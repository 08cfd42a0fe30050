"""FMU instances kept from run to run in one process: reset (fmi2Reset, fmi3Reset) rather than
extracted, loaded and instantiated again. A sweep's points and a study's runs take them."""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import tempfile
from pathlib import Path

from ..supply.archive import file_version
from .fmu import FmuInstance, LogSink
from .system import Component


class InstancePool:
    """FMU instances kept across the runs of one process (a sweep's points, and later sweeps):
    a run takes an instance of the same FMU file if one is free, and ``initialize`` resets it
    (fmi2Reset, fmi3Reset) rather than extracting, loading and instantiating the FMU again.
    Thread-safe.

    A process forked from the owner inherits copies of the free instances and uses them as its
    own; only the owner frees them and removes the extraction directory. The directory's
    ``.owner`` file is locked while the owner or a process forked from it lives: a pool that
    starts removes the directories of pools whose processes all died (killed, or ended in
    ``os._exit``) before they could remove their own."""

    def __init__(self) -> None:
        import threading

        remove_abandoned_folders()
        self._owner = os.getpid()
        self._dir = tempfile.TemporaryDirectory(prefix=FOLDER_PREFIX)
        self._owner_lock = _lock_owner_file(Path(self._dir.name))
        self._free: dict[tuple, list[FmuInstance]] = {}
        self._lock = threading.Lock()
        self._made = 0

    @staticmethod
    def _key(component: Component) -> tuple:
        # The file's identity too: an FMU rebuilt or replaced at the same path is a new FMU.
        return component.name, *file_version(Path(component.fmu_path))

    def take(self, component: Component, log_sink: LogSink) -> FmuInstance:
        key = self._key(component)
        with self._lock:
            free_ones = self._free.get(key)
            if free_ones:
                inst = free_ones.pop()
                inst.rebind(component, log_sink)
                return inst
            older_versions = [k for k in self._free if k[:2] == key[:2]]
            stale = [i for k in older_versions for i in self._free.pop(k)]
            self._made += 1
            # pid: a forked process adds its own beside the owner's, in the owner's directory
            workdir = Path(self._dir.name) / f"{os.getpid()}-{self._made}"
        for inst in stale:
            inst.close()
        workdir.mkdir()
        inst = FmuInstance(component, workdir, log_sink)
        inst.pool_key = key
        return inst

    def give_back(self, inst: FmuInstance) -> None:
        if not inst.reusable or inst.pool_key is None:
            inst.close()
            return
        with self._lock:
            self._free.setdefault(inst.pool_key, []).append(inst)

    def close(self) -> None:
        with self._lock:
            instances = [i for free_ones in self._free.values() for i in free_ones]
            self._free.clear()
        if os.getpid() != self._owner:
            return  # a forked copy: the instances' originals and their files are the owner's
        for inst in instances:
            inst.close()
        self._dir.cleanup()
        os.close(self._owner_lock)
        remove_abandoned_folders()


FOLDER_PREFIX = "hapticfmu-pool-"
OWNER_FILE = ".owner"


def _lock_owner_file(folder: Path) -> int:
    """The folder's owner file, locked (flock: the kernel releases it when the last process
    holding it dies, however it dies); made under another name and renamed, so that no
    other process ever sees it unlocked."""
    making = folder / (OWNER_FILE + ".new")
    handle = os.open(making, os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC, 0o600)
    fcntl.flock(handle, fcntl.LOCK_EX)
    os.rename(making, folder / OWNER_FILE)
    return handle


def remove_abandoned_folders() -> None:
    """Remove the pool folders in the temporary directory whose owner file nobody holds
    locked: every process that used the folder has died. (A folder without one, say still
    being made, is left alone.)"""
    folders: list[Path] = []
    with contextlib.suppress(OSError), os.scandir(tempfile.gettempdir()) as entries:
        folders = [Path(e.path) for e in entries if e.name.startswith(FOLDER_PREFIX)]
    for folder in folders:
        try:
            handle = os.open(folder / OWNER_FILE, os.O_RDONLY | os.O_CLOEXEC)
        except OSError:
            continue  # none (yet), or another user's
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            continue  # held: its process lives
        finally:
            os.close(handle)  # (a lock taken is released with it)
        shutil.rmtree(folder, ignore_errors=True)


_pool: InstancePool | None = None


def process_pool() -> InstancePool:
    """This process's FMU instances, reused from run to run (a study's runs, a sweep's points,
    later sweeps): fmi2Reset, no extraction, no instantiation (a 1 ms run of paper-proposed
    119 -> 4 ms of CPU); workers forked from this process inherit the free ones."""
    global _pool
    if _pool is None:
        _pool = InstancePool()
    return _pool


def close_pool() -> None:
    """Free this process's kept FMU instances and their extracted files."""
    global _pool
    if _pool is not None:
        _pool.close()
        _pool = None
