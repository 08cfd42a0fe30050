"""The Stewart–Gough device's geometry and masses, numpy-free (the C kernel's inputs too)."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Geometry:
    base_radius: float
    platform_radius: float
    base_half_angle: float  # rad, half the angle between the two joints of a base pair
    platform_half_angle: float
    home_height: float


@dataclass(frozen=True)
class MassProperties:
    platform_mass: float
    platform_inertia: tuple[float, float, float]  # principal, about the centre of mass
    platform_com: tuple[float, float, float]  # in platform axes, from the platform origin
    piston_mass: float
    cylinder_mass: float
    cylinder_offset: float  # distance of the cylinder's mass from the base joint along the leg
    actuator_mass: float  # reflected inertia of the actuator along the leg [kg]


Point = tuple[float, float, float]


def joint_coordinates(g: Geometry) -> tuple[list[Point], list[Point]]:
    """Base joints B_i (base frame) and platform joints a_i (platform frame), leg i joins both.

    Joints come in pairs 120° apart; each leg runs from a base joint to the nearest joint of the
    neighbouring platform pair, the usual zig-zag that makes the Jacobian well conditioned.
    """
    base, platform = [], []
    for k in range(3):
        centre_b = math.radians(120.0 * k)
        for sign in (-1.0, 1.0):
            theta_b = centre_b + sign * g.base_half_angle
            theta_p = centre_b + sign * (math.radians(60.0) - g.platform_half_angle)
            base.append((g.base_radius * math.cos(theta_b), g.base_radius * math.sin(theta_b), 0.0))
            platform.append((g.platform_radius * math.cos(theta_p),
                             g.platform_radius * math.sin(theta_p), 0.0))
    return base, platform
