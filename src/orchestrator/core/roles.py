"""What each component is in the haptic loop, found from its FMU rather than from its name.

A scenario may call its wall ``haptic_wall``: the studies and the command line find the
components they need by role (:class:`Role`), from the model identifier of the FMU each
component is built from, and a study that needs a role a scenario lacks refuses it in one line
naming that role, instead of analysing the paper's defaults.
"""

from __future__ import annotations

from enum import Enum

from ..errors import ScenarioError
from ..supply.build import model_identifier
from .system import System


class Role(Enum):
    """A part of the haptic loop: (what it is called in messages, our FMUs that play it)."""

    OPERATOR = ("operator", ("operator", "operator6"))
    PLANT = ("haptic device (plant)", ("plant", "plant6"))
    MOTION = ("prescribed motion", ("motion",))
    ZOH = ("ZOH/DAC", ("zoh", "zoh6"))
    DOB = ("disturbance observer", ("dob", "dob6"))
    WALL = ("virtual wall", ("wall", "wall6"))
    CONTROLLER = ("transparency controller", ("controller", "controller6"))
    HAND = ("human hand", ("hand",))
    COUPLING = ("virtual coupling", ("coupling",))
    PASSIVITY_CONTROL = ("passivity controller", ("tdpa", "tdpa6"))

    @property
    def label(self) -> str:
        return self.value[0]

    @property
    def fmu_keys(self) -> tuple[str, ...]:
        return self.value[1]

    @property
    def key(self) -> str:
        """The role's short name, as in the paper scenarios' components: ``wall``."""
        return self.value[1][0]


_ROLE_OF = {model_identifier(key): role for role in Role for key in role.fmu_keys}
SIX_DOF = frozenset(model_identifier(key) for role in Role for key in role.fmu_keys[1:]
                    if key.endswith("6"))


def roles(system: System) -> dict[Role, list[str]]:
    """Every role the system's components play: role -> component names, in order."""
    found: dict[Role, list[str]] = {}
    for name, comp in system.components.items():
        role = _ROLE_OF.get(comp.model_description.coSimulation.modelIdentifier)
        if role is not None:
            found.setdefault(role, []).append(name)
    return found


def is_six_dof(system: System, name: str) -> bool:
    """Whether component ``name`` is built from one of our 6-DOF FMUs."""
    identifier = system.components[name].model_description.coSimulation.modelIdentifier
    return identifier in SIX_DOF


def component(system: System, role: Role, needed_by: str) -> str:
    """The one component that plays ``role``; a ScenarioError naming the role if there is
    none or more than one."""
    names = roles(system).get(role, [])
    if len(names) == 1:
        return names[0]
    which = "no" if not names else f"{len(names)} ({', '.join(names)}): more than one"
    raise ScenarioError(f"{needed_by}: scenario '{system.scenario.name}' has {which} "
                        f"{role.label} (a component built from the {role.key} FMU)")


def optional_component(system: System, role: Role, needed_by: str) -> str | None:
    """The component that plays ``role``, None if there is none; more than one is an error."""
    names = roles(system).get(role, [])
    return None if not names else component(system, role, needed_by)


def by_role(system: System, needed_by: str, required: tuple[Role, ...],
            optional: tuple[Role, ...] = ()) -> dict[Role, str]:
    """The components of the roles a study needs (all of ``required``, those of ``optional``
    the system has)."""
    found = {role: component(system, role, needed_by) for role in required}
    for role in optional:
        name = optional_component(system, role, needed_by)
        if name is not None:
            found[role] = name
    return found


def force_source(system: System, needed_by: str) -> str:
    """The component whose force ``F`` drives the handle: the operator, or the human hand
    where the loop has one instead; a ScenarioError naming the operator if it has neither."""
    hand = optional_component(system, Role.HAND, needed_by)
    if hand is not None and not roles(system).get(Role.OPERATOR):
        return hand
    return component(system, Role.OPERATOR, needed_by)


def role_parameters(system: System, components: dict[Role, str]) -> dict[str, str]:
    """The parameter values of ``components`` keyed by role: ``"wall.K"`` for the component
    that is the wall, whatever its name."""
    values = system.parameter_values()
    return {f"{role.key}.{key.partition('.')[2]}": value
            for role, name in components.items() for key, value in values.items()
            if key.partition(".")[0] == name}


def signal(system: System, role: Role, variable: str) -> str | None:
    """``component.variable`` of the one component that plays ``role`` (on the x axis of a
    6-DOF component: ``plant.x_x``); None where no single component plays it."""
    names = roles(system).get(role, [])
    if len(names) != 1:
        return None
    axis = "_x" if is_six_dof(system, names[0]) else ""
    return f"{names[0]}.{variable}{axis}"
