"""The whole closed loop as one co-simulation FMU, for tools that import a single FMU.

Built with fmu-manipulation-toolbox's FMU container: a C co-simulation master packed in an FMU
with the inner FMUs under its resources. Its default stepping is Jacobi (every inner FMU steps
from the values exchanged at the start of the step), bit for bit our ``--master jacobi``; at
t0 it propagates the initial outputs once along the links. The inner FMUs are copies that start
from the scenario's values (:mod:`.variants`), so the container needs no start values of its
own.

The container's inputs are the loop's open ports: what the human operator drives (the operator
stays outside unless asked, so the importing tool closes the loop with its own human model),
named after the input it drives (``F_h``, or ``F_h_x`` ... on the 6-DOF loop), and any inner
input nothing drives (``component.input``). Its outputs are every Real output of every inner
component, ``component.output`` as in our recordings, with their units. An input set at t_k
acts over [t_k, t_k+1); an output read at t_k is the value exchanged at t_k, so no output
depends directly on an input and an importer sees no algebraic loop in closing the loop.

FMI 2.0 or FMI 3.0, as the scenario's built-in FMUs are (``--fmi 3``): the container's own
interface and the inner FMUs are then both FMI 3 (the toolbox's container.so has both).
"""

from __future__ import annotations

import logging
import re
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections import defaultdict
from pathlib import Path

from ..core.system import Component, System, kind
from ..errors import ScenarioError
from ..supply import model_xml
from ..supply.build import model_identifier
from .variants import is_ours, starts_of, with_start_values

OPERATORS = frozenset(model_identifier(key) for key in ("operator", "operator6"))


def operators(system: System) -> list[str]:
    """The components that are the human operator (built from our operator FMUs)."""
    return [name for name, comp in system.components.items()
            if comp.model_description.coSimulation.modelIdentifier in OPERATORS]


def _inner_file(name: str) -> str:
    # Not "<name>.fmu": the container names its link variables "<file stem>.<port>", which
    # would clash with the outputs it exposes as "<component>.<output>".
    return f"{name}_fmu.fmu"


def _open_inputs(system: System, outside: set[str]) -> dict[str, list[tuple[str, str]]]:
    """Container input name -> the inner (component, input) pairs it drives."""
    by_source: dict[tuple[str, str], list[tuple[str, str]]] = defaultdict(list)
    driven = set()
    for c in system.connections:
        driven.add((c.dst, c.dst_var))
        if c.src in outside and c.dst not in outside:
            by_source[(c.src, c.src_var)].append((c.dst, c.dst_var))
    named = {}
    for (src, var), targets in by_source.items():
        names = {target_var for _, target_var in targets}
        named[(src, var)] = names.pop() if len(names) == 1 else f"{src}.{var}"
    taken = list(named.values())
    inputs: dict[str, list[tuple[str, str]]] = {}
    for (src, var), targets in by_source.items():
        # two sources driving inputs of one name: each is called after its source instead
        name = named[(src, var)] if taken.count(named[(src, var)]) == 1 else f"{src}.{var}"
        inputs[name] = targets
    for name, comp in system.components.items():
        if name not in outside:
            for var in comp.inputs:
                if (name, var) not in driven:
                    inputs[f"{name}.{var}"] = [(name, var)]
    return inputs


def _check(system: System, outside: set[str]) -> None:
    for name, comp in system.components.items():
        if name in outside:
            continue
        if comp.decimation != 1:
            raise ScenarioError(f"component '{name}' steps every {comp.decimation} base steps: "
                                "the FMU container steps every FMU at one rate")
        if not is_ours(Path(comp.fmu_path)):
            raise ScenarioError(f"component '{name}': {comp.fmu_path} is not a hapticfmu FMU; "
                                "only ours can carry the scenario's values into the container")


def _units(xml: bytes, system: System, inputs: dict[str, list[tuple[str, str]]],
           inside: list[str]) -> bytes:
    """The container's model description with every exposed variable's unit, from the inner
    FMUs', and no direct dependency of an output on an input (see the module docstring)."""
    root = ET.fromstring(xml)
    fmi3 = root.get("fmiVersion", "").startswith("3")
    used = set()
    listed = root.find("ModelVariables")
    variables = [] if listed is None else list(listed) if fmi3 else listed.findall("ScalarVariable")
    for var in variables:
        name, causality = var.get("name", ""), var.get("causality")
        if causality == "input":
            comp, inner = inputs[name][0]
        elif causality == "output":
            comp, _, inner = name.partition(".")
        else:
            continue
        unit = system.components[comp].variables[inner].unit
        real = (var if var.tag == "Float64" else None) if fmi3 else var.find("Real")
        if real is not None and unit:
            real.set("unit", unit)
            used.add(unit)
    for unknown in root.findall("ModelStructure/Output" if fmi3 else
                                "ModelStructure/Outputs/Unknown"):
        unknown.set("dependencies", "")
    cosimulation = root.find("CoSimulation")
    if fmi3 and cosimulation is not None:  # an FMI 2 attribute the toolbox writes in FMI 3 too
        cosimulation.attrib.pop("canNotUseMemoryManagementFunctions", None)
    if used:
        known = [u for u in used if u in model_xml.UNITS]
        position = [child.tag for child in root].index("CoSimulation") + 1
        root.insert(position, model_xml.unit_definitions(set(known)))
    root.set("description", f"hapticfmu closed loop '{system.scenario.name}': "
             f"{', '.join(inside)} (FMU container, Jacobi)")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_fmu(system: System, out: Path, *, with_operator: bool = False) -> Path:
    """Write ``system`` as one co-simulation FMU at ``out``, of the FMI version of its
    built-in FMUs (``[experiment] fmi``); returns ``out``."""
    from fmu_manipulation_toolbox.assembly import AssemblyNode

    outside = set() if with_operator else set(operators(system))
    inside = {name: comp for name, comp in system.components.items() if name not in outside}
    _check(system, outside)
    if not inside:
        raise ScenarioError("the FMU container would hold no component")
    inputs = _open_inputs(system, outside)
    identifier = re.sub(r"\W", "_", out.stem) or "loop"
    if identifier[0].isdigit():
        identifier = f"loop_{identifier}"
    node = AssemblyNode(f"{identifier}.fmu", step_size=system.experiment.step, auto_link=False,
                        auto_input=False, auto_output=False, auto_parameter=False)
    with tempfile.TemporaryDirectory(prefix="hapticfmu-container-") as tmp:
        where = Path(tmp)
        for name, comp in inside.items():
            copy = with_start_values(Path(comp.fmu_path), starts_of(comp),
                                     where / _inner_file(name))
            node.add_fmu(_inner_file(name), str(copy))
        for c in system.connections:
            if c.src in inside and c.dst in inside:
                node.add_link(_inner_file(c.src), c.src_var, _inner_file(c.dst), c.dst_var)
        for exposed, targets in inputs.items():
            for target, var in targets:
                node.add_input(exposed, _inner_file(target), var)
        for name, comp in inside.items():
            for output in _real_outputs(comp):
                node.add_output(_inner_file(name), output, f"{name}.{output}")
        built = where / "container"
        built.mkdir()
        quiet = logging.getLogger("fmu_manipulation_toolbox")  # it logs every step it takes
        level = quiet.level
        quiet.setLevel(logging.ERROR)
        try:
            node.make_fmu(built, fmi_version=system.experiment.fmi)
        except Exception as exc:  # noqa: BLE001 - the toolbox raises plain exceptions
            raise ScenarioError(f"{out}: the FMU container could not be built: {exc}") from None
        finally:
            quiet.setLevel(level)
        _finish(built / f"{identifier}.fmu", out, _units_for(system, inputs, list(inside)))
    return out


def _real_outputs(comp: Component) -> list[str]:
    return [name for name in comp.outputs if kind(comp.variables[name]) == "Real"]


def _units_for(system: System, inputs, inside: list[str]):
    return lambda xml: _units(xml, system, inputs, inside)


def _finish(built: Path, out: Path, complete_description) -> None:
    partial = out.with_name(out.name + ".partial")
    try:
        with zipfile.ZipFile(built) as src, zipfile.ZipFile(partial, "w",
                                                            zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item)
                if item.filename == "modelDescription.xml":
                    data = complete_description(data)
                dst.writestr(item, data)
        partial.replace(out)
    except OSError as exc:
        raise ScenarioError(f"{out}: cannot write: {exc.strerror}") from None
    finally:
        partial.unlink(missing_ok=True)  # (gone once renamed)
        shutil.rmtree(built.parent, ignore_errors=True)
