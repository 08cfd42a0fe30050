"""The six axes of the 6-DOF device and their units (no numpy: the six-axis FMUs import this)."""

from __future__ import annotations

AXES = ("x", "y", "z", "rx", "ry", "rz")
STEP_AXIS = "x"  # the axis of the paper's experiment, its 2 N step


def one_dof_names(name: str) -> tuple[str, str]:
    """A 1-DOF loop's signal NAME, then the 6-DOF loop's name for it on the step axis."""
    return name, f"{name}_{STEP_AXIS}"

# Units of a quantity on a rotational axis, from its translational unit.
ROTATIONAL_UNITS = {"m": "rad", "m/s": "rad/s", "N": "N.m", "kg": "kg.m2",
                    "N.s/m": "N.m.s/rad", "N/m": "N.m/rad", "m/s2": "rad/s2"}


def axis_unit(unit: str, axis: str) -> str:
    return ROTATIONAL_UNITS.get(unit, unit) if axis.startswith("r") else unit


# The default device's home-pose diagonal of M_x and B_x (StewartGough.terms at q = 0), what the
# paper's locked-axis identification measures; x equals the paper's m and b.
HOME_MASS = {"x": 0.6576, "y": 0.6576, "z": 0.735178, "rx": 0.00224109, "ry": 0.00224109,
             "rz": 0.00388681}
HOME_DAMPING = {"x": 1.566, "y": 1.566, "z": 3.29038, "rx": 0.0164519, "ry": 0.0164519,
                "rz": 0.0305888}
