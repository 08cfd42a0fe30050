"""Complete pythonfmu's modelDescription.xml from the models' signal table.

pythonfmu writes no units, ranges or output dependencies. This adds UnitDefinitions, ``unit`` and
``min``/``max`` on Real variables, and a ModelStructure whose Outputs list the inputs each output
depends on *directly*: the plant's position depends on none, so importers see the feedback loop
as free of algebraic loops, which it is. It also declares the FMU state our slaves save
(``canGetAndSetFMUstate``, ``canSerializeFMUstate``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from hapticfmu.models.base import Component
from hapticfmu.signals import Signal, parameter_signals

# SI base-unit exponents of every unit the models use.
UNITS: dict[str, dict[str, int]] = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "kg": {"kg": 1},
    "N.s/m": {"kg": 1, "s": -1},
    "N/m": {"kg": 1, "s": -2},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "1": {},
    "rad/s": {"s": -1, "rad": 1},
    "rad": {"rad": 1},
    "rad/s2": {"s": -2, "rad": 1},
    "m/s2": {"m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg.m2": {"kg": 1, "m": 2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "J": {"kg": 1, "m": 2, "s": -2},
}

_CHILD_ORDER = ("CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
                "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure")


def _format_number(value: float) -> str:
    return repr(float(value))  # shortest text that round-trips


def signal_table(model_class: type[Component]) -> dict[str, Signal]:
    rows = (*parameter_signals(model_class.Params), *model_class.INPUTS, *model_class.OUTPUTS)
    return {row.name: row for row in rows}


def unit_definitions(used: set[str]) -> ET.Element:
    node = ET.Element("UnitDefinitions")
    for name in sorted(used):
        unit = ET.SubElement(node, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNITS[name].items()})
    return node


def _model_structure(variables: list[ET.Element], rows: dict[str, Signal]) -> ET.Element:
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    parameters = [index[n] for n, r in rows.items() if r.causality == "parameter"]
    node = ET.Element("ModelStructure")
    outputs = ET.SubElement(node, "Outputs")
    initial = ET.SubElement(node, "InitialUnknowns")
    for name, row in rows.items():
        if row.causality != "output":
            continue
        direct = sorted(index[d] for d in row.depends_on)
        ET.SubElement(outputs, "Unknown", index=str(index[name]),
                      dependencies=" ".join(map(str, direct)),
                      dependenciesKind=" ".join("dependent" for _ in direct))
        # Before the first step an output may also depend on any parameter (x0, K, ...).
        known = sorted(set(direct) | set(parameters))
        ET.SubElement(initial, "Unknown", index=str(index[name]),
                      dependencies=" ".join(map(str, known)),
                      dependenciesKind=" ".join("dependent" for _ in known))
    return node


def decorate(xml_bytes: bytes, model_class: type[Component], generation_tool: str) -> bytes:
    """Return the completed model description for an FMU of ``model_class``."""
    root = ET.fromstring(xml_bytes)
    rows = signal_table(model_class)
    root.set("generationTool", generation_tool)
    root.set("description", model_class.DESCRIPTION)
    cosimulation = root.find("CoSimulation")
    if cosimulation is not None:  # the slave saves its whole state (fmus/hapticfmu_slave.py)
        cosimulation.set("canGetAndSetFMUstate", "true")
        cosimulation.set("canSerializeFMUstate", "true")
    listed = root.find("ModelVariables")
    if listed is None:
        raise ValueError("the model description lists no ModelVariables")
    variables = listed.findall("ScalarVariable")
    used_units = set()
    for var in variables:
        row = rows[var.get("name", "")]
        var.set("description", row.description)
        typed = var.find("Real")
        number = _format_number
        if typed is not None:
            typed.set("unit", row.unit)
            used_units.add(row.unit)
        else:
            typed = var.find("Integer")
            number = lambda value: str(int(value))  # noqa: E731
        if typed is None:
            continue
        if row.min is not None:
            typed.set("min", number(row.min))
        if row.max is not None:
            typed.set("max", number(row.max))
    for stale in ("UnitDefinitions", "ModelStructure"):
        for node in root.findall(stale):
            root.remove(node)
    root.append(unit_definitions(used_units))
    root.append(_model_structure(variables, rows))
    root[:] = sorted(root, key=lambda child: _CHILD_ORDER.index(child.tag))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
