"""Which loops the linear 1-DOF analysis models, without importing it (python-control takes a
second to import, and sweep workers that do not analyse never do)."""

from __future__ import annotations

from ..core.roles import Role, by_role, is_six_dof, roles
from ..core.system import System
from ..errors import ScenarioError

LOOP = (Role.PLANT, Role.WALL)  # what the linear loop analysis needs
# and reads where the loop has them
LOOP_OPTIONAL = (Role.CONTROLLER, Role.DOB, Role.ZOH, Role.HAND, Role.COUPLING)


def analysis_refusal(system: System, needed_by: str = "the loop analysis") -> str | None:
    """Why the linear 1-DOF loop analysis does not model ``system``; None where it does."""
    try:
        components = by_role(system, needed_by, LOOP, LOOP_OPTIONAL)
    except ScenarioError as exc:
        return str(exc)
    if roles(system).get(Role.PASSIVITY_CONTROL):
        return (f"{needed_by}: scenario '{system.scenario.name}' has a passivity controller, "
                "a damper that depends on the energy observed: the linear analysis does not "
                "model it")
    if is_six_dof(system, components[Role.PLANT]):
        return (f"{needed_by}: scenario '{system.scenario.name}' is a 6-DOF loop; the linear "
                "analysis models the 1-DOF loop")
    slow = [(name, system.components[name].decimation) for name in components.values()
            if system.components[name].decimation > 1]
    if slow:
        name, n = slow[0]
        return (f"{needed_by}: scenario '{system.scenario.name}': component '{name}' steps "
                f"every {n} base steps; the linear analysis models a single-rate loop")
    return None
