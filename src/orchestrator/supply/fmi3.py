"""FMI 3.0 co-simulation FMUs of our components: the FMI 2.0 FMU's model and runtime, another
entry layer and model description.

An FMI 3 FMU is made from its FMI 2 twin: the same resources (the model's Python, its bytecode,
the loader), the runtime's core compiled with the FMI 3 entry layer under
``binaries/x86_64-linux``, a manifest with an instantiation token of its own (so the two are two
private namespaces in one process) and the value reference of ``time``, and a model description
written here. pythonfmu writes FMI 2 only, and its runtime is FMI 2 only: the FMI 3 FMU has our
runtime or is not made.

The model description is the FMI 2 one's variables in FMI 3 form, from the signal table: the
same names, value references (the slave's), causality, variability and start values; Float64
variables with their units, ranges and descriptions, Int32 and Boolean parameters; the
independent variable ``time``; event-free co-simulation; Output and InitialUnknown dependencies
as in FMI 2, by value reference.
"""

from __future__ import annotations

import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from pathlib import Path

from hapticfmu.models.base import Component

from .model_xml import signal_table, unit_definitions

PLATFORM = "x86_64-linux"  # FMI 3's name of the platform FMI 2 calls linux64
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}  # signal type -> FMI 3
TIME = "time"
_LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi3Warning status."),
                   ("logStatusDiscard", "Log messages with fmi3Discard status."),
                   ("logStatusError", "Log messages with fmi3Error status."),
                   ("logStatusFatal", "Log messages with fmi3Fatal status."),
                   ("logAll", "Log all messages."))


def _number(kind: str, value) -> str:
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Integer":
        return str(int(value))
    return repr(float(value))


def instantiation_token(guid: str) -> str:
    """The FMI 3 twin's token, derived from the FMI 2 FMU's GUID."""
    return str(uuid.uuid5(uuid.NAMESPACE_OID, f"{guid} fmi3"))


def model_description(fmi2_xml: bytes, model_class: type[Component],
                      tool: str) -> tuple[bytes, int]:
    """The FMI 3 model description of the FMI 2 FMU described by ``fmi2_xml``, and the value
    reference of its ``time``."""
    fmi2 = ET.fromstring(fmi2_xml)
    rows = signal_table(model_class)
    scalars = fmi2.findall("ModelVariables/ScalarVariable")
    if sorted(v.get("name", "") for v in scalars) != sorted(rows):
        raise ValueError(f"{model_class.__name__}: the FMI 2 variables are not the signal table's")
    vr = {v.get("name", ""): int(v.get("valueReference", "")) for v in scalars}
    time_vr = max(vr.values(), default=-1) + 1
    cs = fmi2.find("CoSimulation")
    identifier = cs.get("modelIdentifier", "") if cs is not None else ""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": fmi2.get("modelName", identifier),
        "instantiationToken": instantiation_token(fmi2.get("guid", "")),
        "description": model_class.DESCRIPTION, "generationTool": tool,
        **{k: fmi2.get(k, "") for k in ("author", "license", "version",
                                         "generationDateAndTime") if fmi2.get(k)}})
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier, "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true", "canHandleVariableCommunicationStepSize": "true",
        "hasEventMode": "false"})
    root.append(unit_definitions({r.unit for r in rows.values() if r.type == "Real"}))
    categories = ET.SubElement(root, "LogCategories")
    for name, text in _LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text)
    experiment = fmi2.find("DefaultExperiment")
    if experiment is not None:
        ET.SubElement(root, "DefaultExperiment", dict(experiment.attrib))
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", name=TIME, valueReference=str(time_vr),
                  causality="independent", variability="continuous",
                  description="Simulation time")
    for scalar in scalars:
        variables.append(_variable(scalar, rows[scalar.get("name", "")]))
    root.append(_model_structure(rows, vr))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True), time_vr


def _variable(scalar: ET.Element, row) -> ET.Element:
    """An FMI 2 ScalarVariable (its value reference, causality, variability, initial and
    start: the slave's) as the FMI 3 element of its type, with the row's unit and range."""
    typed = next(iter(scalar))
    attrs = {k: scalar.get(k, "") for k in ("name", "valueReference", "causality",
                                            "variability", "initial") if scalar.get(k)}
    attrs["description"] = row.description
    if typed.get("start") is not None:
        attrs["start"] = _number(row.type, row.start)
    if row.type == "Real":
        attrs["unit"] = row.unit
    if row.type != "Boolean":
        for bound in ("min", "max"):
            if getattr(row, bound) is not None:
                attrs[bound] = _number(row.type, getattr(row, bound))
    return ET.Element(TYPES[row.type], attrs)


def _model_structure(rows, vr: dict[str, int]) -> ET.Element:
    """Outputs: the inputs each depends on directly; InitialUnknowns: those and every
    parameter (x0, K, ...), as the FMI 2 description says them by index."""
    parameters = [vr[n] for n, r in rows.items() if r.causality == "parameter"]
    node = ET.Element("ModelStructure")
    outputs = [(n, r) for n, r in rows.items() if r.causality == "output"]
    for tag, extra in (("Output", []), ("InitialUnknown", parameters)):
        for name, row in sorted(outputs, key=lambda item: vr[item[0]]):
            known = sorted({vr[d] for d in row.depends_on} | set(extra))
            ET.SubElement(node, tag, valueReference=str(vr[name]),
                          dependencies=" ".join(map(str, known)),
                          dependenciesKind=" ".join("dependent" for _ in known))
    return node


def write_fmu(fmi2: Path, out: Path, model_class: type[Component], tool: str, binary: Path,
              manifest: Callable[[str], str]) -> Path:
    """Write at ``out`` the FMI 3 twin of our FMI 2 FMU ``fmi2``: its resources, ``binary``
    (the runtime with the FMI 3 layer) and ``manifest(token)`` plus the time's value
    reference as resources/hapticfmu_runtime.txt."""
    with zipfile.ZipFile(fmi2) as src:
        xml, time_vr = model_description(src.read("modelDescription.xml"), model_class, tool)
        token = ET.fromstring(xml).get("instantiationToken", "")
        identifier = ET.fromstring(xml).find("CoSimulation").get("modelIdentifier")  # type: ignore[union-attr]
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            dst.writestr("modelDescription.xml", xml)
            dst.write(binary, f"binaries/{PLATFORM}/{identifier}.so")
            for item in src.infolist():
                if item.filename == "resources/hapticfmu_runtime.txt":
                    dst.writestr(item, manifest(token) + f"time {time_vr}\n")
                elif item.filename.startswith("resources/"):
                    dst.writestr(item, src.read(item))
    return out
