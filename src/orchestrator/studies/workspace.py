"""Workspace maps of the 6-DOF device: at each pose of a grid around home, each axis as a 1-DOF
loop with the pose's own mass and damping (``hapticfmu.analysis.poses``: the locked diagonal,
and the other axes free beside it), its Z-width and passivity bound by the 1-DOF analysis
(``pole_boundary``, ``damping_edge``, ``passivity_boundary``, as ``studies.zwidth``), the rest
of the loop (wall, controller, DOB, DAC) the scenario's own on that axis. The worst pose of
an axis is the one with the least stable K at the wall's B; the worst overall the one whose
worst axis has lost most against home (and the same by the passivity bound). Identification
through the FMUs at chosen poses (``studies.identify`` with ``pose``) is the independent check
of the reduction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.poses import MAX_CONDITION, STROKE, AxisModel, Pose, Reach, axis_models
from hapticfmu.analysis.poses import reach as reach_pose
from hapticfmu.models.axis_names import AXES
from hapticfmu.models.plant6 import Plant6DOFParams, device

from ..core.changes import Base, as_changes
from ..core.roles import Role, by_role, is_six_dof, role_parameters
from ..core.system import System
from ..errors import ScenarioError
from ..runner import prepare
from .analysable import LOOP, LOOP_OPTIONAL
from .progress import each

REDUCTIONS = ("locked", "free")


@dataclass(frozen=True)
class Bounds:
    """One axis's 1-DOF loop at one pose, by one reduction (SI, rotational units on r*)."""

    m: float
    b: float
    K_stable: float  # the pole boundary at the wall's B: stable below it
    K_passive: float  # Colgate & Schenkel for the wall's velocity, clipped to K_stable (nan:
    # not computed, the free reduction's: it costs most, and only b enters it)
    edge_B: float  # the damping edge: no K > 0 stable above it


@dataclass(frozen=True)
class PoseBounds:
    pose: Pose
    reach: Reach
    axes: dict[str, dict[str, Bounds]]  # axis -> reduction -> bounds, the axes analysed


@dataclass(frozen=True)
class WorkspaceMap:
    scenario: str
    loops: dict[str, LoopParams]  # each axis's loop at home (locked), the scenario's own
    stroke: float
    max_condition: float
    poses: list[PoseBounds]  # the reachable ones, home first
    unreachable: list[tuple[Pose, Reach]]

    def worst(self, axis: str, bound: str = "K_stable") -> PoseBounds:
        """The pose with the least ``bound`` (a field of Bounds, locked) on ``axis``."""
        return min(self.poses, key=lambda p: getattr(p.axes[axis]["locked"], bound))

    def loss(self, pose: PoseBounds, axis: str, bound: str = "K_stable") -> float:
        """``bound`` at ``pose`` over ``bound`` at home, on ``axis`` (locked)."""
        return (getattr(pose.axes[axis]["locked"], bound)
                / getattr(self.poses[0].axes[axis]["locked"], bound))

    def worst_overall(self, bound: str = "K_stable") -> tuple[PoseBounds, str, float]:
        """The pose, its axis and the ratio to home where some axis's ``bound`` falls most."""
        return min(((p, a, self.loss(p, a, bound)) for p in self.poses for a in p.axes),
                   key=lambda item: item[2])


def plant_params(system: System, plant: str) -> Any:  # made by make_dataclass: no static type
    """The 6-DOF plant's parameters as the scenario sets them (a ``Plant6DOFParams``)."""
    values = system.parameter_values()
    return Plant6DOFParams(**{f.name: float(values[f"{plant}.{f.name}"])
                              for f in fields(Plant6DOFParams) if f"{plant}.{f.name}" in values})


def axis_loops(system: System, home: dict[str, AxisModel]) -> dict[str, LoopParams]:
    """Each axis's 1-DOF loop: the wall's, controller's, DOB's and DAC's parameters of that
    axis, the plant's mass and damping ``home`` (locked), its Coulomb friction."""
    components = by_role(system, "workspace", LOOP, LOOP_OPTIONAL)
    values = role_parameters(system, components)
    loops = {}
    for axis in AXES:
        suffix = f"_{axis}"
        own: dict[str, object] = {k.removesuffix(suffix): v for k, v in values.items()
                                  if not k.startswith("plant.") and k.endswith(suffix)}
        own.update({"plant.m": home[axis].m_locked, "plant.b": home[axis].b_locked,
                    "plant.f_coulomb": values.get("plant.f_coulomb", "0")})
        try:
            loops[axis] = LoopParams.from_parameters(own, system.experiment.step,
                                                     system.experiment.master)
        except (KeyError, NotImplementedError) as exc:
            raise ScenarioError(f"workspace: scenario '{system.scenario.name}', axis {axis}: "
                                f"{exc.args[0]}") from None
    return loops


def bounds(loop: LoopParams, passive: bool = True) -> Bounds:
    """The Z-width at the loop's own B and (``passive``) its passivity bound
    (``studies.zwidth``'s ``ZPoint``: the condition's K clipped to the stable one)."""
    from hapticfmu.analysis.passivity import passivity_boundary
    from hapticfmu.analysis.stability import damping_edge, pole_boundary

    from .zwidth import ZPoint

    stable = pole_boundary(loop)
    passive_K = math.nan
    if passive and loop.coupling is None:
        passive_K = ZPoint(loop.B, stable, passivity_boundary(loop, loop.wall_bd)).passive_K
    return Bounds(loop.m, loop.b, stable, passive_K, damping_edge(loop))


def _six_dof(system: System) -> str:
    plant = by_role(system, "workspace", (Role.PLANT,))[Role.PLANT]
    if not is_six_dof(system, plant):
        raise ScenarioError(f"workspace: scenario '{system.scenario.name}' is not a 6-DOF loop "
                            "(it needs the six-axis plant, as paper6-typical has)")
    return plant


def workspace_map(scenario: str, grid: Sequence[Pose], *, axes: Sequence[str] = AXES,
                  base: Base = (), stroke: float = STROKE,
                  max_condition: float = MAX_CONDITION) -> WorkspaceMap:
    """Each axis's Z-width and passivity bound at each reachable pose of ``grid``.

    Parameters
    ----------
    scenario : str
        A 6-DOF scenario file or built-in name.
    grid : sequence of Pose
        The poses (``hapticfmu.analysis.poses.pose_grid``); home is added first if missing.
    axes : sequence of str
        The axes analysed (each costs ~0.2 s of CPU a pose).
    base : sequence of str or Changes
        Changes to the scenario.
    stroke : float
        Each leg's travel either side of its home length [m].
    max_condition : float
        The largest condition number of the length-scaled leg Jacobian taken as reachable.

    Returns
    -------
    WorkspaceMap
        The reachable poses (home first) with their bounds, the unreachable ones with why.
    """
    unknown = [a for a in axes if a not in AXES]
    if unknown or not axes:
        raise ScenarioError(f"workspace: unknown axis '{unknown[0]}' (axes: {', '.join(AXES)})"
                            if unknown else "workspace: no axis to analyse")
    system = prepare(scenario, changes=as_changes(base))
    p = plant_params(system, _six_dof(system))
    model = device(p)
    home = Pose("home", (0.0,) * 6)
    poses = [home, *(g for g in grid if any(g.q))]
    loops = axis_loops(system, axis_models(model, p.b_leg, home.q))
    reachable, unreachable = [], []
    for pose in each(f"{scenario}: workspace, poses", poses):
        where = reach_pose(model, pose.q, stroke, max_condition)
        if not where.reachable:
            if not any(pose.q):
                raise ScenarioError(f"workspace: the home pose is not reachable: {where.why}")
            unreachable.append((pose, where))
            continue
        models = axis_models(model, p.b_leg, pose.q)
        reachable.append(PoseBounds(pose, where, {axis: {
            "locked": bounds(replace(loops[axis], m=models[axis].m_locked,
                                     b=models[axis].b_locked)),
            "free": bounds(replace(loops[axis], m=models[axis].m_free, b=models[axis].b_free),
                           passive=False),
        } for axis in axes}))
    return WorkspaceMap(scenario, loops, stroke, max_condition, reachable, unreachable)


@dataclass(frozen=True)
class Identified:
    """Identification through the FMUs at a pose, against the locked reduction there."""

    pose: Pose
    axis: str
    M: float
    B: float
    m_analytic: float
    b_analytic: float
    fit_error: float


def identify_at(scenario: str, poses: Sequence[Pose], axes: Sequence[str] = AXES, *,
                base: Base = (), duration: float = 6.0) -> list[Identified]:
    """Identification through the FMUs at each pose and axis, against the diagonal there.

    Parameters
    ----------
    scenario : str
        A 6-DOF scenario file or built-in name.
    poses : sequence of Pose
        Where (``studies.identify`` with ``pose``: the plant started and locked there).
    axes : sequence of str
        The axes identified at each pose.
    base : sequence of str or Changes
        Changes to the scenario.
    duration : float
        The chirp [s] (then a 2 s quiet tail).

    Returns
    -------
    list of Identified
        The fitted M, B and fit error beside M_ii(q), B_ii(q), pose by pose, axis by axis.
    """
    from .identify import identify

    system = prepare(scenario, changes=as_changes(base))
    p = plant_params(system, _six_dof(system))
    model = device(p)
    found = []
    for pose, axis in each(f"{scenario}: identification at poses",
                           [(pose, axis) for pose in poses for axis in axes]):
        analytic = axis_models(model, p.b_leg, pose.q)[axis]
        result = identify(scenario, axis, duration=duration, base=base, pose=pose.q)
        found.append(Identified(pose, axis, result.M, result.B, analytic.m_locked,
                                analytic.b_locked, result.fit_error))
    return found


def rows(result: WorkspaceMap) -> list[dict[str, object]]:
    """The map as one row per pose and axis (the --table and --json form)."""
    out = []
    for pose in result.poses:
        for axis, by in pose.axes.items():
            locked, free = by["locked"], by["free"]
            out.append({"pose": pose.pose.name, "q": list(pose.pose.q), "axis": axis,
                        "m_locked": locked.m, "b_locked": locked.b, "m_free": free.m,
                        "b_free": free.b, "K_stable": locked.K_stable,
                        "K_stable_free": free.K_stable, "K_passive": locked.K_passive,
                        "edge_B": locked.edge_B, "edge_B_free": free.edge_B,
                        "K_stable_vs_home": result.loss(pose, axis),
                        "K_passive_vs_home": result.loss(pose, axis, "K_passive")})
    return out
