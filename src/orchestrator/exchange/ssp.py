"""SSP 1.0 archives: export a scenario as a standard System Structure, and run one.

``export_ssp`` writes ``SystemStructure.ssd`` (every component with its connectors, every
parameter value as an inline SSV parameter set, the connections, the default experiment with
its step size as the Open Simulation Platform annotation that libcosim reads, and our master
algorithm as an annotation of our own) plus the FMUs under ``resources/``. ``load_ssp`` reads
such an archive back into a :class:`Scenario`, validated against the SSP schema fmpy ships.

The archive runs as exported in engines that apply the SSD's parameters differently or not at
all: each of our FMUs in it is a copy that starts from the scenario's values (see
:mod:`.variants`), so fmpy's ``simulate_ssp`` (which applies no binding) and ecos (which applies
a parameter set only when named) run the scenario, not the FMUs' defaults. Every component's
parameter set is named ``default`` (the name ecos would be given), a component's own step is
also written as the OSP ``StepSizeHint`` libcosim reads, and an input is a connector only where
it is connected (fmpy's runner sets every input connector, 0 until a connection drives it).
FMI 3.0 FMUs go in as they are, their Float64 and Int32 connectors typed as SSP 1.0 names them
(Real, Integer); our annotation keeps the FMI version of the built-ins they came from.
"""

from __future__ import annotations

import hashlib
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from ..core.scenario import Scenario, ScenarioSpec
from ..core.system import System, kind
from ..errors import ScenarioError
from ..supply.archive import check_archive
from ..supply.build import cache_dir
from .variants import is_ours, starts_of, with_start_values

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "hf": "https://hapticfmu.invalid/SSP/annotations",
}
OSP_ANNOTATION = "com.opensimulationplatform"
OUR_ANNOTATION = "org.hapticfmu"
PARAMETER_SET = "default"
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _annotation(parent: ET.Element, kind: str) -> ET.Element:
    annotations = parent.find(_q("ssd", "Annotations"))
    if annotations is None:
        annotations = ET.SubElement(parent, _q("ssd", "Annotations"))
    return ET.SubElement(annotations, _q("ssc", "Annotation"), type=kind)


def _ssd(system: System) -> bytes:
    spec = system.scenario.spec
    exp = spec.experiment
    values = system.parameter_values()
    root = ET.Element(_q("ssd", "SystemStructureDescription"), version="1.0", name=spec.name)
    sysel = ET.SubElement(root, _q("ssd", "System"), name=spec.name)
    if spec.description:
        sysel.set("description", spec.description)
    elements = ET.SubElement(sysel, _q("ssd", "Elements"))
    for name, comp in system.components.items():
        el = ET.SubElement(elements, _q("ssd", "Component"), name=name,
                           source=f"resources/{name}.fmu",
                           type="application/x-fmu-sharedlibrary")
        connectors = ET.SubElement(el, _q("ssd", "Connectors"))
        driven = {c.dst_var for c in system.connections if c.dst == name}
        for var in comp.model_description.modelVariables:
            if var.causality in ("output", "parameter") or var.name in driven:
                c = ET.SubElement(connectors, _q("ssd", "Connector"), name=var.name,
                                  kind=var.causality)
                ET.SubElement(c, _q("ssc", kind(var)))
        bindings = ET.SubElement(el, _q("ssd", "ParameterBindings"))
        binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
        holder = ET.SubElement(binding, _q("ssd", "ParameterValues"))
        pset = ET.SubElement(holder, _q("ssv", "ParameterSet"), version="1.0",
                             name=PARAMETER_SET)
        params = ET.SubElement(pset, _q("ssv", "Parameters"))
        for var in comp.model_description.modelVariables:
            if var.causality == "parameter":
                p = ET.SubElement(params, _q("ssv", "Parameter"), name=var.name)
                ET.SubElement(p, _q("ssv", kind(var)), value=values[f"{name}.{var.name}"])
        if comp.decimation != 1:
            step = repr(comp.decimation * exp.step)
            ET.SubElement(_annotation(el, OSP_ANNOTATION), _q("osp", "StepSizeHint"), value=step)
            ET.SubElement(_annotation(el, OUR_ANNOTATION), _q("hf", "Component"), step=step)
    wiring = ET.SubElement(sysel, _q("ssd", "Connections"))
    for link in system.connections:
        ET.SubElement(wiring, _q("ssd", "Connection"), startElement=link.src,
                      startConnector=link.src_var, endElement=link.dst,
                      endConnector=link.dst_var)
    default = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                            startTime=repr(exp.start_time), stopTime=repr(exp.stop_time))
    algorithm = ET.SubElement(_annotation(default, OSP_ANNOTATION), _q("osp", "Algorithm"))
    ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(exp.step))
    ET.SubElement(_annotation(root, OUR_ANNOTATION), _q("hf", "Experiment"), master=exp.master,
                  step=repr(exp.step), divergenceBound=repr(exp.divergence_bound),
                  fmi=str(exp.fmi))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def export_ssp(system: System, out: Path) -> Path:
    """Write ``system`` as an SSP archive at ``out``; returns ``out``."""
    partial = out.with_name(out.name + ".partial")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive, \
                tempfile.TemporaryDirectory(prefix="hapticfmu-ssp-") as tmp:
            archive.writestr("SystemStructure.ssd", _ssd(system))
            for name, comp in system.components.items():
                fmu = Path(comp.fmu_path)
                if is_ours(fmu):
                    fmu = with_start_values(fmu, starts_of(comp), Path(tmp) / f"{name}.fmu")
                archive.write(fmu, f"resources/{name}.fmu")
        partial.replace(out)
    except OSError as exc:
        raise ScenarioError(f"{out}: cannot write: {exc.strerror}") from None
    finally:
        partial.unlink(missing_ok=True)  # (gone once renamed)
    return out


def _number(text: str, kind: str):
    if kind == "Boolean":
        return text.strip().lower() in ("true", "1")
    if kind == "Integer":
        return int(text)
    return float(text)


def load_ssp(path: Path) -> Scenario:
    """A scenario from an SSP archive (its FMUs extracted once into the build cache)."""
    from fmpy.ssp.ssd import read_ssd

    names = check_archive_names(path)
    try:
        ssd = read_ssd(str(path), validate=True)
        with zipfile.ZipFile(path) as archive:
            text = archive.read("SystemStructure.ssd").decode()
    except Exception as exc:  # noqa: BLE001 - lxml and fmpy raise plain exceptions
        raise ScenarioError(f"{path}: not a valid SSP archive: {' '.join(str(exc).split())}") \
            from None
    root = ET.fromstring(text)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    where = cache_dir() / "ssp" / digest
    components: dict[str, dict[str, Any]] = {}
    connections: dict[str, list[str]] = {}
    with zipfile.ZipFile(path) as archive:
        for element in ssd.system.elements:
            source = element.source
            if source not in names:
                raise ScenarioError(f"{path}: component '{element.name}': no {source} in the "
                                    "archive")
            target = where / source
            if not target.is_file():
                target.parent.mkdir(parents=True, exist_ok=True)
                partial = target.with_name(target.name + ".partial")
                partial.write_bytes(archive.read(source))
                check_archive(partial)
                partial.replace(target)
            parameters = {}
            for binding in element.parameterBindings:
                for pset in binding.parameterValues:
                    for p in pset.parameters:
                        parameters[p.name] = _number(p.value, p.type)
            components[element.name] = {"fmu": str(target), "parameters": parameters}
    for c in ssd.system.connections:
        connections.setdefault(f"{c.startElement}.{c.startConnector}", []).append(
            f"{c.endElement}.{c.endConnector}")
    for comp in root.iter(_q("ssd", "Component")):
        step = comp.find(f".//{_q('hf', 'Component')}")
        if step is not None:
            components[comp.get("name", "")]["step"] = float(step.get("step", "nan"))
    experiment = _experiment(root, path)
    data = {"name": ssd.name or path.stem, "description": ssd.system.description or "",
            "experiment": experiment, "components": components, "connections": connections}
    try:
        spec = ScenarioSpec.model_validate(data)
    except Exception as exc:  # noqa: BLE001 - pydantic's error, made one line
        raise ScenarioError(f"{path}: {' '.join(str(exc).split())}") from None
    return Scenario(spec=spec, source=str(path), base_dir=path.parent, text=text)


def check_archive_names(path: Path) -> list[str]:
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
    except (zipfile.BadZipFile, OSError):
        raise ScenarioError(f"{path}: not an SSP archive (not a zip file)") from None
    if "SystemStructure.ssd" not in names:
        raise ScenarioError(f"{path}: not an SSP archive (no SystemStructure.ssd)")
    return names


def _experiment(root: ET.Element, path: Path) -> dict:
    default = root.find(_q("ssd", "DefaultExperiment"))
    ours = root.find(f".//{_q('hf', 'Experiment')}")
    osp = root.find(f".//{_q('osp', 'FixedStepAlgorithm')}")
    step = ours.get("step") if ours is not None else (
        osp.get("baseStepSize") if osp is not None else None)
    if default is None or default.get("stopTime") is None or step is None:
        raise ScenarioError(f"{path}: the SSD needs a DefaultExperiment with a stopTime and a "
                            "step size (OSP FixedStepAlgorithm baseStepSize)")
    experiment: dict[str, Any] = {"start_time": float(default.get("startTime", "0")),
                                  "stop_time": float(default.get("stopTime", "nan")),
                                  "step": float(step)}
    if ours is not None:
        experiment["master"] = ours.get("master", "gauss-seidel")
        experiment["divergence_bound"] = float(ours.get("divergenceBound", "1e6"))
        fmi = ours.get("fmi", "2")
        experiment["fmi"] = int(fmi) if fmi.isdigit() else fmi  # else refused, by its schema
    return experiment
