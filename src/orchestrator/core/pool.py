"""FMU instances kept from run to run in one process: reset (fmi2Reset, fmi3Reset) rather than
extracted, loaded and instantiated again. A sweep's points and a study's runs take them."""

from __future__ import annotations

import os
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
    own; only the owner frees them and removes the extraction directory."""

    def __init__(self) -> None:
        import tempfile
        import threading

        self._owner = os.getpid()
        self._dir = tempfile.TemporaryDirectory(prefix="hapticfmu-pool-")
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
