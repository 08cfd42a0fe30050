"""The one table of signal names, units and descriptions.

Every component model declares its inputs and outputs as :class:`Signal` rows and its parameters
as a frozen dataclass whose fields carry :func:`param` metadata. The FMU model descriptions, the
MCAP schemas and the docs are all generated from these rows, so a unit is written once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Literal

Causality = Literal["input", "output", "parameter"]
ValueType = Literal["Real", "Integer", "Boolean"]


@dataclass(frozen=True)
class Signal:
    """One FMI variable of a component.

    ``depends_on`` lists, for an output, the inputs it depends on *directly* (at the same
    instant); an empty tuple means the output is a function of the state only.
    """

    name: str
    causality: Causality
    unit: str
    description: str
    start: float | int | bool = 0.0
    type: ValueType = "Real"
    min: float | None = None
    max: float | None = None
    depends_on: tuple[str, ...] = ()
    tunable: bool = False  # a parameter a running FMU takes between steps (FMI "tunable")


def param(
    default: float | int | bool,
    unit: str,
    description: str,
    *,
    min: float | None = None,  # noqa: A002 - mirrors the FMI attribute name
    max: float | None = None,  # noqa: A002
    tunable: bool = False,
) -> Any:
    """A parameter field of a component's frozen parameter dataclass; ``tunable``: the model
    takes a new value between steps, keeping its state (its ``retune``)."""
    return dataclasses.field(
        default=default,
        metadata={"unit": unit, "description": description, "min": min, "max": max,
                  "tunable": tunable},
    )


def _value_type(value: object) -> ValueType:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    return "Real"


def parameter_signals(params_type: type) -> tuple[Signal, ...]:
    """The parameter rows of a component, read from its parameter dataclass."""
    rows = []
    for field in dataclasses.fields(params_type):
        meta = field.metadata
        if not isinstance(field.default, (bool, int, float)):
            raise TypeError(f"{params_type.__name__}.{field.name}: a parameter needs a number")
        rows.append(
            Signal(
                name=field.name,
                causality="parameter",
                unit=meta["unit"],
                description=meta["description"],
                start=field.default,
                type=_value_type(field.default),
                min=meta["min"],
                max=meta["max"],
                tunable=meta.get("tunable", False),
            )
        )
    return tuple(rows)
