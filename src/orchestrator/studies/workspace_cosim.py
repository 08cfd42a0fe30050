"""The workspace map's stable K through the FMUs: at a pose, the wall on one axis and every other
axis held still by identification's stiff lock (``studies.identify.LOCK``: the locked
reduction's premise), a kick of the handle rings down below the map's K and grows above it.

The rate is that of the wall's mode: the peaks of |v| on the axis after the start-up, their log
fitted against time by least squares (the mode is lightly damped near the boundary, so a
straight line on a log scale is what it draws)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hapticfmu.models.axis_names import AXES

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role
from ..errors import ScenarioError
from ..runner import prepare

KICK = 0.01  # [m/s or rad/s] the handle's initial rate on the axis


def decay_rate(scenario: str, pose: Sequence[float], axis: str, K: float, *,
               base: Base = (), stop_time: float = 6.0, settle: float = 1.0,
               lock: bool = True) -> float:
    """The growth rate of the wall's mode on ``axis`` at ``pose``, the other axes locked.

    Parameters
    ----------
    scenario : str
        A 6-DOF scenario file or built-in name (its DOB and controller as it has them).
    pose : sequence of 6 float
        Where [m, m, m, rad, rad, rad]: the plant starts there, every wall holds it there.
    axis : str
        The wall's axis; it keeps the scenario's B, its K is ``K``.
    K : float
        The wall's stiffness [N/m or N m/rad].
    base : sequence of str or Changes
        Changes to the scenario.
    stop_time, settle : float
        The run [s], and the start-up left out of the fit [s].
    lock : bool
        Hold the other axes by the lock; else by the scenario's own walls (moved to the pose).

    Returns
    -------
    float
        sigma [1/s]: < 0 the mode rings down, > 0 it grows.
    """
    from .identify import LOCK

    base = as_changes(base)
    roles = by_role(prepare(scenario, changes=base), "workspace",
                    (Role.PLANT, Role.WALL, Role.OPERATOR))
    plant, wall, operator = roles[Role.PLANT], roles[Role.WALL], roles[Role.OPERATOR]
    values: dict[str, bool | int | float] = {f"{plant}.v0_{axis}": KICK, f"{wall}.K_{axis}": K}
    for a, q in zip(AXES, pose):
        values.update({f"{plant}.x0_{a}": float(q), f"{wall}.x_w_{a}": float(q),
                       f"{operator}.amplitude_{a}": 0.0})
        if a != axis and lock:
            lock_K, lock_B = LOCK["rotational" if a.startswith("r") else "translational"]
            values.update({f"{wall}.K_{a}": lock_K, f"{wall}.B_{a}": lock_B})
    arrays, t = simulate_to_arrays(prepare(
        scenario, changes=[*base, Changes(values, origin="workspace")], stop_time=stop_time))
    speed = np.abs(arrays[f"{plant}.v_{axis}"][t >= settle])
    inner = speed[1:-1]
    peaks = np.flatnonzero((inner > speed[:-2]) & (inner >= speed[2:])) + 1
    if len(peaks) < 4:
        raise ScenarioError(f"workspace: the wall's mode on {axis} shows {len(peaks)} peaks "
                            f"after {settle:g} s: too few to fit its rate (a longer run?)")
    return float(np.polyfit(t[t >= settle][peaks], np.log(speed[peaks]), 1)[0])
