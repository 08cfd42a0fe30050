"""Component models: pure numerics, each testable without FMI (see :mod:`.base`)."""

from .base import Component, VelocityEstimate
from .controller import Controller
from .dob import DisturbanceObserver
from .motion import PrescribedMotion
from .operator import Operator
from .plant import Plant1DOF
from .virtual_wall import VirtualWall
from .zoh_dac import ZohDac

__all__ = [
    "Component",
    "Controller",
    "DisturbanceObserver",
    "Operator",
    "Plant1DOF",
    "PrescribedMotion",
    "VelocityEstimate",
    "VirtualWall",
    "ZohDac",
]
