"""Time-domain passivity on the 6-DOF device through the FMUs (scenario paper6-tdpa): what
:mod:`.tdpa` reads from a 1-DOF run, per axis and on the 6-D port.

Per axis a: the observed energy's least value (``tdpa.E_a``), the true work of the controller's
force and of the actuator's on the plant's own pose (``-sum_k F_a,k (q_a,k+1 - q_a,k)``: the
pose coordinates' generalized forces are conjugate to q, so a held force's work is exact) and
chatter, the RMS of the controller's force above 50 Hz over the run's second half. On the
6-D port: ``tdpa.E_port``'s least value and the axes' true works summed. On the step's axis x:
J (Eq. 11 against the x wall's Yv) and the force error of the 2 N step. Held: every sample
finite, the translations within 10 mm and the rotations within 0.01 rad, and no axis's
oscillation growing (its peak-to-peak over the run's last tenth at most twice its first
tenth's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.transparency import index_time_domain
from hapticfmu.models.axis_names import AXES

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role, is_six_dof
from ..errors import DivergenceError
from ..runner import prepare
from .tdpa import HELD_M, chatter, port_work

HELD_RAD = 0.01
_ROLES = (Role.PLANT, Role.WALL, Role.OPERATOR, Role.ZOH, Role.PASSIVITY_CONTROL)


@dataclass(frozen=True)
class AxisPassivity:
    """One axis's figures; energies [J], chatter [N] or [N.m]."""

    axis: str
    observed_min: float
    controller_energy_min: float
    display_energy_min: float
    chatter: float


@dataclass(frozen=True)
class PassivityReading6:
    """One 6-DOF run's figures (see the module's docstring)."""

    K: float  # the x wall [N/m]
    mode: int
    port: int
    held: bool
    axes: tuple[AxisPassivity, ...]
    observed_port_min: float
    controller_energy_min: float  # the 6-D port's true work, the axes' summed
    display_energy_min: float
    J: float  # [m^2/s], x
    force_error: float  # [N], x


def _held(q: np.ndarray, limit: float) -> bool:
    """Finite, within ``limit`` and not growing: the peak-to-peak over the run's last tenth at
    most twice its first tenth's (a limit cycle is held; the plain loop past the Z-width
    doubles every 0.1 s; the scenario's divergence bound is loose, see paper6-tdpa)."""
    tenth = max(1, len(q) // 10)
    return bool(np.all(np.isfinite(q)) and np.max(np.abs(q)) < limit
                and np.ptp(q[-tenth:]) <= 2.0 * max(np.ptp(q[:tenth]), 1e-12))


def is_six_dof_loop(scenario: str, base: Base = ()) -> bool:
    """Whether the scenario's passivity controller is the 6-DOF one (``tdpa6``)."""
    system = prepare(scenario, changes=as_changes(base))
    name = by_role(system, "the passivity study", (Role.PASSIVITY_CONTROL,))
    return is_six_dof(system, name[Role.PASSIVITY_CONTROL])


def read(scenario: str, base: Base = (), *, stop_time: float = 5.0) -> PassivityReading6:
    """Run the 6-DOF scenario (a loop with ``tdpa6``) and read it."""
    system = prepare(scenario, changes=as_changes(base), stop_time=stop_time)
    names = by_role(system, "the passivity study", _ROLES)
    values = system.parameter_values()
    wall, tdpa = names[Role.WALL], names[Role.PASSIVITY_CONTROL]
    K, mode, port = (float(values[f"{wall}.K_x"]), int(values[f"{tdpa}.mode_x"]),
                     int(values[f"{tdpa}.port"]))
    try:
        y, t = simulate_to_arrays(system)
    except DivergenceError:  # the plain loop past the Z-width
        return PassivityReading6(K, mode, port, False, (), *(math.nan,) * 3,
                                 math.inf, math.inf)
    plant, step = names[Role.PLANT], system.experiment.step
    pose = {a: y[f"{plant}.x_{a}"] for a in AXES}
    held = all(_held(q, HELD_RAD if a.startswith("r") else HELD_M) for a, q in pose.items())
    own = {a: port_work(y[f"{tdpa}.F_{a}"], pose[a]) for a in AXES}
    display = {a: port_work(y[f"{names[Role.ZOH]}.F_{a}"], pose[a]) for a in AXES}
    axes = tuple(AxisPassivity(
        a, float(np.min(y[f"{tdpa}.E_{a}"])), float(np.min(own[a])),
        float(np.min(display[a])),
        chatter(y[f"{tdpa}.F_{a}"][len(t) // 2:], step) if held else math.inf)
        for a in AXES)
    push, force = y[f"{names[Role.OPERATOR]}.F_x"], y[f"{tdpa}.F_x"]
    wall_law = LoopParams(K=K, B=float(values[f"{wall}.B_x"]), T=step)
    last = t >= t[-1] - 1.0
    return PassivityReading6(
        K, mode, port, held, axes, float(np.min(y[f"{tdpa}.E_port"])),
        float(np.min(sum(own.values()))), float(np.min(sum(display.values()))),
        index_time_domain(wall_law, push, y[f"{plant}.v_x"]) if held else math.inf,
        float(np.mean(force[last] + push[last])))


def price(scenario: str, walls: list[float], modes: tuple[int, ...] = (0, 1, 2),
          base: Base = (), stop_time: float = 5.0) -> list[PassivityReading6]:
    """``read`` for each x wall stiffness [N/m] and controller mode, set on every axis (0:
    off, the plain loop); the other axes' walls and ``tdpa.port`` as the scenario has them."""
    system = prepare(scenario, changes=as_changes(base))
    names = by_role(system, "the passivity study", (Role.WALL, Role.PASSIVITY_CONTROL))
    wall, tdpa = names[Role.WALL], names[Role.PASSIVITY_CONTROL]
    return [read(scenario, [*as_changes(base), Changes(
        {f"{wall}.K_x": K, **{f"{tdpa}.mode_{a}": mode for a in AXES}},
        origin="the passivity study")], stop_time=stop_time)
        for K in walls for mode in modes]
