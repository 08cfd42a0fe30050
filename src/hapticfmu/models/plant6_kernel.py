"""The compiled 6-DOF plant (plant6_kernel.c) through ctypes: building it and calling it.

The FMU build (orchestrator.supply.build.compile_kernel) compiles the kernel next to this module
inside the FMU (``LIBRARY``), so the
plant6 FMU runs its numerics in C and imports no numpy. Without the library the plant falls
back to the numpy reference model in :mod:`.stewart`.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

from ..errors import HapticFmuError

SOURCE = Path(__file__).with_name("plant6_kernel.c")
LIBRARY = Path(__file__).with_name("_plant6_kernel.so")

_Vec3 = ctypes.c_double * 3
_Vec6 = ctypes.c_double * 6


class Device(ctypes.Structure):
    """Mirror of ``Device`` in plant6_kernel.c."""

    _fields_ = [("base", _Vec3 * 6), ("anchor", _Vec3 * 6), ("home_height", ctypes.c_double),
                ("gravity", _Vec3), ("platform_mass", ctypes.c_double), ("inertia", _Vec3),
                ("com", _Vec3), ("piston_mass", ctypes.c_double),
                ("cylinder_mass", ctypes.c_double), ("cylinder_offset", ctypes.c_double),
                ("actuator_mass", ctypes.c_double), ("b_leg", ctypes.c_double),
                ("f_coulomb", ctypes.c_double), ("v_coulomb", ctypes.c_double),
                ("M_n", _Vec6), ("B_n", _Vec6)]


class State(ctypes.Structure):
    """Mirror of ``State`` in plant6_kernel.c."""

    _fields_ = [("q", _Vec6), ("qd", _Vec6), ("force", _Vec6), ("M", _Vec6 * 6),
                ("passive", _Vec6), ("out", ctypes.c_double * 24)]


ERRORS = {1: "the mass matrix is not positive definite (or not a number)",
          2: "a leg length is zero or not a number"}


class KernelError(HapticFmuError, RuntimeError):
    """The compiled kernel does not match its source, or failed in a step (a mass matrix not
    positive definite, a leg of zero length)."""

    exit_code = 3


class Kernel:
    """The library's three entry points, with argument types declared once."""

    def __init__(self, path: Path) -> None:
        lib = ctypes.CDLL(str(path))
        expected = ctypes.sizeof(Device) * 1000 + ctypes.sizeof(State)
        if lib.hf6_layout() != expected:
            raise KernelError(f"{path}: built from another version of plant6_kernel.c "
                              f"(layout {lib.hf6_layout()}, expected {expected})")
        dev, state = ctypes.POINTER(Device), ctypes.POINTER(State)
        pd = ctypes.POINTER(ctypes.c_double)
        lib.hf6_terms.argtypes = [dev, pd, pd, pd, pd, pd, pd, pd, pd]
        lib.hf6_reset.argtypes = [dev, state]
        lib.hf6_advance.argtypes = [dev, state, pd, ctypes.c_double, ctypes.c_int]
        for f in (lib.hf6_terms, lib.hf6_reset, lib.hf6_advance):
            f.restype = ctypes.c_int
        self.path = path
        self.terms = lib.hf6_terms
        self.reset = lib.hf6_reset
        self.advance = lib.hf6_advance


def shipped() -> Kernel | None:
    """The kernel compiled into this package (as inside the FMU), if it is there."""
    return Kernel(LIBRARY) if LIBRARY.is_file() else None
