"""Component models: pure numerics, each testable without FMI (see :mod:`.base`)."""

from typing import TYPE_CHECKING

__all__ = [
    "Component",
    "Controller",
    "Controller6",
    "DisturbanceObserver",
    "DisturbanceObserver6",
    "Hand",
    "Operator",
    "Operator6",
    "PassivityControl",
    "PassivityControl6",
    "Plant1DOF",
    "Plant6DOF",
    "PrescribedMotion",
    "VelocityEstimate",
    "VelocityFeedback",
    "VirtualCoupling",
    "VirtualWall",
    "VirtualWall6",
    "ZohDac",
    "Waveform",
    "ZohDac6",
]

# Each model is imported on first use: an FMU loads its own model only, a host that runs FMUs
# none, and the 1-DOF models load without numpy (the 6-DOF ones need it).
_LAZY = {"Component": "base", "VelocityEstimate": "base", "VelocityFeedback": "base",
         "Controller": "controller",
         "VirtualCoupling": "coupling", "DisturbanceObserver": "dob", "Hand": "hand",
         "PassivityControl": "passivity_control",
         "PassivityControl6": "passivity_control6",
         "PrescribedMotion": "motion", "Operator": "operator", "Waveform": "operator",
         "Plant1DOF": "plant", "VirtualWall": "virtual_wall", "ZohDac": "zoh_dac",
         "Plant6DOF": "plant6", "Operator6": "axes", "ZohDac6": "axes",
         "DisturbanceObserver6": "axes", "VirtualWall6": "axes", "Controller6": "axes"}

if TYPE_CHECKING:
    from .axes import Controller6, DisturbanceObserver6, Operator6, VirtualWall6, ZohDac6
    from .base import Component, VelocityEstimate, VelocityFeedback
    from .controller import Controller
    from .coupling import VirtualCoupling
    from .dob import DisturbanceObserver
    from .hand import Hand
    from .motion import PrescribedMotion
    from .operator import Operator, Waveform
    from .passivity_control import PassivityControl
    from .passivity_control6 import PassivityControl6
    from .plant import Plant1DOF
    from .plant6 import Plant6DOF
    from .virtual_wall import VirtualWall
    from .zoh_dac import ZohDac


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), *__all__})
