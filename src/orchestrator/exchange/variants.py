"""Copies of our FMUs whose defaults are a scenario's values, for engines that apply none.

fmpy's SSP runner applies no parameter binding of an SSD, ecos applies a named parameter set
only when asked, and an FMU container or a tool importing a single FMU sees the FMU's own start
values. A copy made here starts from the scenario's parameter values and input start values
with nothing set by anyone: its model description's ``start`` attributes say them and its slave
takes them (``resources/hapticfmu_start.json``, read by fmus/hapticfmu_slave.py). The copy has a
GUID of its own, derived from the original's and the values, so tools that cache FMUs by GUID
keep the two apart, and its runtime manifest carries it. FMI 2.0 and FMI 3.0 FMUs alike (FMI 3:
the instantiation token, and the start on the variable's own element).
"""

from __future__ import annotations

import json
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from ..core.system import Component
from ..supply.build import MANIFEST

START_VALUES = "resources/hapticfmu_start.json"  # the slave's START_VALUES, in the archive


def starts_of(component: Component) -> dict[str, bool | int | float]:
    """What a copy of the component's FMU must start from: the scenario's parameter values
    and the start values of its unconnected inputs."""
    return {**component.parameters, **component.input_starts}


def is_ours(fmu: Path) -> bool:
    """An FMU run by hapticfmu's runtime (the only kind whose slave reads start values)."""
    with zipfile.ZipFile(fmu) as archive:
        return f"resources/{MANIFEST}" in archive.namelist()


def _start_text(kind: str, value: bool | int | float) -> str:
    if kind == "Boolean":
        return "true" if value else "false"
    if kind in ("Integer", "Int32"):
        return str(int(value))
    return repr(float(value))


def _typed_elements(root: ET.Element) -> dict[str, ET.Element]:
    """Variable name -> the element holding its start: FMI 2's <Real>, <Integer> or
    <Boolean> inside its ScalarVariable, FMI 3's variable element itself."""
    if root.get("fmiVersion", "").startswith("3"):
        listed = root.find("ModelVariables")
        return {v.get("name", ""): v for v in (listed if listed is not None else [])}
    return {v.get("name", ""): next(iter(v)) for v in root.iter("ScalarVariable")}


def with_start_values(fmu: Path, values: dict[str, bool | int | float], out: Path) -> Path:
    """Write at ``out`` a copy of our FMU ``fmu`` that starts from ``values`` (by variable
    name); returns ``out``. With no values the copy is the FMU itself, byte for byte."""
    with zipfile.ZipFile(fmu) as src:
        if not values:
            out.write_bytes(fmu.read_bytes())
            return out
        root = ET.fromstring(src.read("modelDescription.xml"))
        token = "instantiationToken" if root.get("fmiVersion", "").startswith("3") else "guid"
        guid = root.get(token, "")
        variables = _typed_elements(root)
        for name, value in values.items():
            typed = variables[name]
            typed.set("start", _start_text(typed.tag, value))
        fingerprint = json.dumps(values, sort_keys=True)
        new_guid = str(uuid.uuid5(uuid.NAMESPACE_OID, f"{guid} {fingerprint}"))
        root.set(token, new_guid)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item)
                if item.filename == "modelDescription.xml":
                    data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
                elif item.filename == f"resources/{MANIFEST}":
                    data = data.decode().replace(guid, new_guid).encode()
                dst.writestr(item, data)
            dst.writestr(START_VALUES, json.dumps(values, sort_keys=True, indent=1) + "\n")
    return out
