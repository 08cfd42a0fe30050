"""Poses of the 6-DOF device around home: a grid, which of them the legs reach, and each axis's
1-DOF mass and damping there (pure numpy, on :class:`hapticfmu.models.stewart.StewartGough`).

Two reductions of the 6x6 M(q), B(q) = b_leg J^T J to one axis i:

- **locked**: the diagonal M_ii, B_ii, exactly the axis's dynamics when the other five are
  held still. That is what the paper's locked-axis identification measures, what the DOB's
  per-axis nominal model (``M_n``, ``B_n``) stands for, and what ``HOME_MASS`` and
  ``HOME_DAMPING`` hold at home: the per-axis nominal model's own view.
- **free**: the other five axes free (no force on them). The axis's admittance is then
  Y_ii(s) = [(M s + B)^-1]_ii = a/s - c/s^2 + ..., a = (M^-1)_ii, c = (M^-1 B M^-1)_ii, so at
  high frequency (where a sampled wall turns unstable) it is m s + b with m = 1/a, the
  effective mass, and b = c/a^2.

The truth of a 6-DOF loop lies between: the other axes are held by the loop's own walls, stiff
at low frequency and yielding at high.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..models.axis_names import AXES

# Half-widths of the grid [m, m, m, rad, rad, rad]: the workspace the device's docs and tests use.
HALF_WIDTHS = (0.02, 0.02, 0.02, 0.15, 0.15, 0.15)
STROKE = 0.02  # [m] each leg's travel either side of its home length (the model declares none)
MAX_CONDITION = 10.0  # of the length-scaled leg Jacobian (1.56 at home)


@dataclass(frozen=True)
class Pose:
    name: str
    q: tuple[float, float, float, float, float, float]  # [m, m, m, rad, rad, rad] from home


def pose_name(q: Sequence[float]) -> str:
    """A pose's name.

    Parameters
    ----------
    q : sequence of 6 float
        The pose from home [m, m, m, rad, rad, rad].

    Returns
    -------
    str
        ``home``, or its non-zero coordinates, each kind's unit once: ``x+20mm``,
        ``x+20 y-20 z+20mm``, ``rx-0.075 ry+0.075rad``, ``z+10mm ry-0.15rad``.
    """
    moved = [(a, v) for a, v in zip(AXES, q) if v != 0.0]
    kinds = [(" ".join(f"{a}{v * 1e3:+g}" for a, v in moved if len(a) == 1), "mm"),
             (" ".join(f"{a}{v:+g}" for a, v in moved if len(a) == 2), "rad")]
    return " ".join(text + unit for text, unit in kinds if text) or "home"


def pose_grid(half_widths: Sequence[float] = HALF_WIDTHS, levels: int = 2,
              corners: bool = True) -> list[Pose]:
    """Home, the axis lines and the corners of the two cubes.

    Parameters
    ----------
    half_widths : sequence of 6 float
        How far each axis goes from home [m, m, m, rad, rad, rad].
    levels : int
        Poses on each axis line either side of home, evenly spaced up to its half-width (the
        lines show each coordinate's own effect).
    corners : bool
        Also the 8 corners of the translation cube at the half-widths and the 8 of the rotation
        cube at half of them (where the effects combine, the legs longest or shortest).

    Returns
    -------
    list of Pose
        Home first, then the lines axis by axis, then the corners.
    """
    if levels < 1:
        raise ValueError(f"levels {levels}: at least 1")
    qs: list[tuple[float, ...]] = [(0.0,) * 6]
    for k, width in enumerate(half_widths):
        for step in range(1, levels + 1):
            for sign in (-1.0, 1.0):
                q = [0.0] * 6
                q[k] = sign * width * step / levels
                qs.append(tuple(q))
    for block, scale in ((range(3), 1.0), (range(3, 6), 0.5)) if corners else ():
        for signs in itertools.product((-1.0, 1.0), repeat=3):
            q = [0.0] * 6
            for k, sign in zip(block, signs):
                q[k] = sign * half_widths[k] * scale
            qs.append(tuple(q))
    return [Pose(pose_name(q), q) for q in qs]  # type: ignore[arg-type]


@dataclass(frozen=True)
class Reach:
    reachable: bool
    why: str  # why not ('' when reachable)
    lengths: tuple[float, ...]  # [m]
    condition: float  # of the length-scaled leg Jacobian


def reach(device, q: Sequence[float], stroke: float = STROKE,
          max_condition: float = MAX_CONDITION) -> Reach:
    """Whether the legs reach pose ``q``.

    Parameters
    ----------
    device : hapticfmu.models.stewart.StewartGough
        The device.
    q : sequence of 6 float
        The pose from home [m, m, m, rad, rad, rad].
    stroke : float
        Each leg's travel either side of its home length [m].
    max_condition : float
        The largest condition number of the leg Jacobian, its rotational columns scaled by the
        platform radius, taken as well conditioned.

    Returns
    -------
    Reach
        Reachable when every leg is within ``stroke``, the Jacobian within ``max_condition``
        and the forward kinematics from home returns to ``q`` to 1e-9 (the same assembly);
        else why not, naming the leg. The lengths [m] and the condition either way.
    """
    pose = np.asarray(q, dtype=float)
    home = device.inverse_kinematics(np.zeros(6))
    lengths = device.inverse_kinematics(pose)
    scale = np.r_[np.ones(3), np.full(3, device.geometry.platform_radius)]
    condition = float(np.linalg.cond(device.jacobian(pose) / scale))
    travel = lengths - home
    worst = int(np.argmax(np.abs(travel)))
    why = ""
    if abs(travel[worst]) > stroke:
        why = (f"leg {worst + 1} at {lengths[worst] * 1e3:.1f} mm, {travel[worst] * 1e3:+.1f} "
               f"mm from home: beyond the stroke of +-{stroke * 1e3:g} mm")
    elif condition > max_condition:
        why = f"leg Jacobian condition {condition:.3g} > {max_condition:g}"
    else:
        try:
            back = device.forward_kinematics(lengths)
        except ValueError:
            back = None
        if back is None or np.max(np.abs(back - pose)) > 1e-9:
            why = "forward kinematics from home does not return to the pose"
    return Reach(not why, why, tuple(lengths.tolist()), condition)


@dataclass(frozen=True)
class AxisModel:
    """One axis's 1-DOF model at a pose [kg or kg m2, N s/m or N m s/rad]."""

    m_locked: float
    b_locked: float
    m_free: float
    b_free: float


def axis_models(device, b_leg: float, q: Sequence[float]) -> dict[str, AxisModel]:
    """Each axis's mass and damping at pose ``q``, locked and free (see the module).

    Parameters
    ----------
    device : hapticfmu.models.stewart.StewartGough
        The device.
    b_leg : float
        Viscous friction of each actuator [N s/m]: B(q) = b_leg J^T J.
    q : sequence of 6 float
        The pose from home [m, m, m, rad, rad, rad].

    Returns
    -------
    dict of str to AxisModel
        By axis name: the diagonal M_ii, B_ii and, the other axes free, 1/(M^-1)_ii and
        (M^-1 B M^-1)_ii / ((M^-1)_ii)^2 [kg or kg m2, N s/m or N m s/rad].
    """
    t = device.terms(np.asarray(q, dtype=float), np.zeros(6))
    B = b_leg * t.J.T @ t.J
    M_inv = np.linalg.inv(t.M)
    a = np.diag(M_inv)
    c = np.diag(M_inv @ B @ M_inv)
    return {axis: AxisModel(float(t.M[i, i]), float(B[i, i]), float(1.0 / a[i]),
                            float(c[i] / a[i] ** 2)) for i, axis in enumerate(AXES)}
