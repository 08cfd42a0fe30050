"""Component models: pure numerics, each testable without FMI (see :mod:`.base`)."""

from .base import Component, VelocityEstimate
from .controller import Controller
from .coupling import VirtualCoupling
from .dob import DisturbanceObserver
from .hand import Hand
from .motion import PrescribedMotion
from .operator import Operator, Waveform
from .plant import Plant1DOF
from .virtual_wall import VirtualWall
from .zoh_dac import ZohDac

__all__ = [
    "Component",
    "Controller",
    "Controller6",
    "DisturbanceObserver",
    "DisturbanceObserver6",
    "Hand",
    "Operator",
    "Operator6",
    "Plant1DOF",
    "Plant6DOF",
    "PrescribedMotion",
    "VelocityEstimate",
    "VirtualCoupling",
    "VirtualWall",
    "VirtualWall6",
    "ZohDac",
    "Waveform",
    "ZohDac6",
]

# The 6-DOF models need numpy; imported on first use so the 1-DOF FMUs load without it.
_LAZY = {"Plant6DOF": "plant6", "Operator6": "axes", "ZohDac6": "axes",
         "DisturbanceObserver6": "axes", "VirtualWall6": "axes", "Controller6": "axes"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
