"""The validated system: a scenario checked against the model descriptions of its FMUs.

Everything a run needs is resolved here, once, by name: each variable's value reference and
type, each connection from an output to an input, the start values, and the Gauss-Seidel
evaluation order derived from the outputs' declared direct dependencies. Errors name
``component.variable`` and the scenario they come from. FMI 2.0 and FMI 3.0 FMUs mix freely:
a variable's type is told by its kind (:func:`kind`: FMI 3's Float64 is a Real).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ScalarVariable

from ..errors import FmuError, ScenarioError, did_you_mean
from ..supply import build, description_cache
from ..supply.archive import check_archive, file_version
from .scenario import Scenario, line_of

# FMI 3 types -> the kind of value they carry, as FMI 2 (and SSP 1.0) name it
_KINDS = {"Float64": "Real", "Int32": "Integer"}


def kind(var: ScalarVariable) -> str:
    """"Real", "Integer" or "Boolean" for the types our master handles (FMI 2: Real,
    Integer, Boolean; FMI 3: Float64, Int32, Boolean); any other type as it is named."""
    return _KINDS.get(var.type, var.type)


@dataclass(frozen=True)
class Component:
    name: str
    fmu_path: Path
    model_description: ModelDescription
    variables: dict[str, ScalarVariable]
    parameters: dict[str, bool | int | float]  # values the scenario sets
    input_starts: dict[str, float]  # start values of the unconnected inputs
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    feedthrough: frozenset[str]  # inputs some output depends on directly
    decimation: int = 1  # steps every `decimation` base steps (multi-rate)


@dataclass(frozen=True)
class Connection:
    src: str  # component name
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass(frozen=True)
class System:
    scenario: Scenario
    components: dict[str, Component]
    connections: tuple[Connection, ...]
    evaluation_order: tuple[str, ...]  # outputs are resolved in this order (Gauss-Seidel)
    bounds: tuple[tuple[str, str, float], ...] = ()  # (component, output, limit)
    warnings: tuple[str, ...] = ()

    @property
    def experiment(self):
        return self.scenario.spec.experiment

    def parameter_values(self) -> dict[str, str]:
        """Every parameter of every component as text ("component.parameter" -> "0.6576",
        "true", "2"): the FMU's start value unless the scenario sets it."""
        values = {}
        for name, comp in self.components.items():
            for var in comp.model_description.modelVariables:
                if var.causality == "parameter":
                    value = comp.parameters.get(var.name, var.start)
                    values[f"{name}.{var.name}"] = _value_text(kind(var), value)
        return values


def _value_text(var_type: str, value: bool | int | float | str) -> str:
    if var_type == "Boolean":
        return "true" if str(value).lower() in ("true", "1") else "false"
    if var_type == "Integer":
        return str(int(value))
    return repr(float(value))


def _line(scenario: Scenario, key: str, after: str = "", literal: bool = False) -> str:
    return line_of(scenario.text, key, after, literal)


def _resolve_fmu(scenario: Scenario, comp: str, ref: str) -> Path:
    if ref in build.BUILTIN_FMUS:
        return build.ensure_fmu(ref, fmi=scenario.spec.experiment.fmi)
    path = Path(ref)
    if not path.is_absolute():
        path = scenario.base_dir / path
    if not path.is_file():
        raise ScenarioError(
            f"{scenario.source}{_line(scenario, 'fmu', f'[components.{comp}]')}: "
            f"component '{comp}': fmu '{ref}' is neither a built-in FMU "
            f"({', '.join(build.BUILTIN_FMUS)}) nor an existing file"
        )
    return path


def _read_description(comp: str, path: Path) -> ModelDescription:
    try:
        return _parsed_description(*file_version(path))
    except OSError as exc:
        raise FmuError(f"component '{comp}': {path}: cannot read: {exc.strerror}") from None
    except FmuError as exc:
        raise FmuError(f"component '{comp}': {exc}") from None


@functools.lru_cache(maxsize=128)
def _parsed_description(path: str, mtime_ns: int, size: int, inode: int) -> ModelDescription:
    """Checked and parsed once per file version (a sweep builds a system per point, and the
    FMU cache keeps it for later processes); the result is shared, read only."""
    return description_cache.description(Path(path), lambda: _parse_description(path))


def _parse_description(path: str) -> ModelDescription:
    check_archive(Path(path))
    try:
        md = read_model_description(path)
    except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds for a bad archive
        raise FmuError(f"cannot read {path}: {exc}") from None
    if md.coSimulation is None:
        raise FmuError(f"{path} is not a co-simulation FMU")
    return md


def _cast_parameter(scenario: Scenario, comp: str, var: ScalarVariable, value):
    target = f"{comp}.{var.name}"
    if target in scenario.overridden:
        where = f"{scenario.overridden[target]} {target}={value!r}: parameter '{target}'"
    else:
        line = _line(scenario, var.name, f"[components.{comp}]")
        where = f"{scenario.source}{line}: parameter '{comp}.{var.name}'"
    if kind(var) == "Boolean":
        if not isinstance(value, bool):
            raise ScenarioError(f"{where} is Boolean, got {value!r}")
        return value
    if isinstance(value, bool):
        raise ScenarioError(f"{where} is {var.type}, got {value!r}")
    if kind(var) == "Integer":
        if not float(value).is_integer():
            raise ScenarioError(f"{where} is {var.type}, got {value!r}")
        value = int(value)
        if var.type == "Int32" and not -2**31 <= value < 2**31:
            raise ScenarioError(f"{where} is Int32, got {value!r}")
    elif kind(var) == "Real":
        value = float(value)
    else:
        raise ScenarioError(f"{where} has unsupported type {var.type}")
    if not math.isfinite(value):
        raise ScenarioError(f"{where} must be finite, got {value!r}")
    low = float(var.min) if var.min is not None else -math.inf
    high = float(var.max) if var.max is not None else math.inf
    if not low <= value <= high:
        limits = (f"within [{var.min}, {var.max}]" if var.min is not None and var.max is not None
                  else f"at least {var.min}" if var.min is not None else f"at most {var.max}")
        raise ScenarioError(f"{where} = {value!r} must be {limits}")
    return value


def _component(scenario: Scenario, name: str) -> Component:
    spec = scenario.spec.components[name]
    path = _resolve_fmu(scenario, name, spec.fmu)
    md = _read_description(name, path)
    variables = {v.name: v for v in md.modelVariables}
    parameters = {}
    for pname, value in spec.parameters.items():
        var = variables.get(pname)
        if var is None or var.causality != "parameter":
            names = [v.name for v in md.modelVariables if v.causality == "parameter"]
            known = ", ".join(names)
            if f"{name}.{pname}" in scenario.overridden:
                origin = scenario.overridden[f"{name}.{pname}"]
                where = f"{origin} {name}.{pname}=...: {scenario.source}"
            else:
                where = f"{scenario.source}{_line(scenario, pname, f'[components.{name}]')}"
            raise ScenarioError(
                f"{where}: component '{name}' has no parameter '{pname}'"
                f"{did_you_mean(pname, names)} (parameters: {known})"
            )
        parameters[pname] = _cast_parameter(scenario, name, var, value)
    inputs = tuple(v.name for v in md.modelVariables if v.causality == "input")
    outputs = tuple(v.name for v in md.modelVariables if v.causality == "output")
    _scalars_only(name, path, [*outputs, *spec.inputs, *spec.parameters], variables)
    for iname in spec.inputs:
        if iname not in inputs:
            raise ScenarioError(
                f"{scenario.source}{_line(scenario, iname, f'[components.{name}]')}: "
                f"component '{name}' has no input '{iname}'{did_you_mean(iname, inputs)} "
                f"(inputs: {', '.join(inputs)})"
            )
    feedthrough: set[str] = set()
    for unknown in md.outputs:
        deps = unknown.dependencies
        if deps is None:  # undeclared: FMI says it may depend on every input
            feedthrough.update(inputs)
        else:
            feedthrough.update(d.name for d in deps if d.causality == "input")
    return Component(name, path, md, variables, parameters, dict(spec.inputs), outputs, inputs,
                     frozenset(feedthrough), _decimation(scenario, name))


def _scalars_only(name: str, path: Path, used, variables: dict[str, ScalarVariable]) -> None:
    """Refuse FMI 3 arrays among the variables a run reads or sets: every exchange is of
    scalars (an array read as one value would overrun the buffer of a careless FMU)."""
    for var in (variables[v] for v in used if v in variables):
        if var.dimensions:
            raise ScenarioError(f"component '{name}': {path}: {var.causality} '{var.name}' is "
                                "an array (FMI 3 dimensions): runs exchange scalars only")


def _endpoint(scenario: Scenario, components: dict[str, Component], ref: str, role: str,
              written: str):
    """(component, variable) of a connection end; ``written`` is the key as in the file."""
    comp, dot, var = ref.partition(".")
    where = f"{scenario.source}{_line(scenario, f'{chr(34)}{written}{chr(34)}', literal=True)}"
    if not dot or comp not in components:
        raise ScenarioError(
            f"{where}: connection {role} '{ref}': unknown component '{comp}'"
            f"{did_you_mean(comp, components)} (components: {', '.join(components)})"
        )
    c = components[comp]
    wanted = "output" if role == "source" else "input"
    names = c.outputs if wanted == "output" else c.inputs
    if var not in c.variables:
        raise ScenarioError(
            f"{where}: connection {role} '{ref}': component '{comp}' has no variable "
            f"'{var}'{did_you_mean(var, names)} ({wanted}s: {', '.join(names)})"
        )
    if var not in names:
        raise ScenarioError(
            f"{where}: connection {role} '{ref}' has causality "
            f"'{c.variables[var].causality}', not '{wanted}'"
        )
    _scalars_only(comp, c.fmu_path, [var], c.variables)
    return comp, var


def _expanded(scenario: Scenario, components: dict[str, Component]):
    """The connections with every ``*`` pattern expanded (``"plant.x_*" = ["wall.x_*"]``).

    A ``*`` in the source matches one part of an output name that holds no underscore (an axis
    suffix: ``controller.F_*`` is F_x .. F_rz, not F_c_x); each match drives the destinations
    with the same part put in place of their ``*``.
    """
    for src_ref, dst_refs in scenario.spec.connections.items():
        if "*" not in src_ref:
            yield src_ref, src_ref, dst_refs
            continue
        comp, _, pattern = src_ref.partition(".")
        where = f"{scenario.source}{_line(scenario, src_ref, literal=True)}"
        if comp not in components or pattern.count("*") != 1:
            raise ScenarioError(f"{where}: connection pattern '{src_ref}' needs a component "
                                f"of the scenario and exactly one '*'")
        head, tail = pattern.split("*")
        outputs = [v for v in components[comp].outputs if v.startswith(head) and v.endswith(tail)
                   and len(v) > len(head) + len(tail)
                   and "_" not in v[len(head):len(v) - len(tail)]]
        if not outputs:
            raise ScenarioError(f"{where}: connection pattern '{src_ref}' matches no output "
                                f"of '{comp}'")
        for var in outputs:
            part = var[len(head):len(var) - len(tail)]
            yield src_ref, f"{comp}.{var}", [d.replace("*", part) for d in dst_refs]


def _connections(scenario: Scenario, components: dict[str, Component]) -> tuple[Connection, ...]:
    driven: dict[tuple[str, str], str] = {}
    result = []
    for written, src_ref, dst_refs in _expanded(scenario, components):
        src, src_var = _endpoint(scenario, components, src_ref, "source", written)
        for dst_ref in dst_refs:
            dst, dst_var = _endpoint(scenario, components, dst_ref, "destination", written)
            if (dst, dst_var) in driven:
                raise ScenarioError(
                    f"{scenario.source}{_line(scenario, written, literal=True)}: "
                    f"input '{dst_ref}' is driven twice "
                    f"(by '{driven[(dst, dst_var)]}' and '{src_ref}')"
                )
            src_type = components[src].variables[src_var].type
            dst_type = components[dst].variables[dst_var].type
            if kind(components[src].variables[src_var]) != "Real" or \
                    kind(components[dst].variables[dst_var]) != "Real":
                raise ScenarioError(
                    f"{scenario.source}{_line(scenario, written, literal=True)}: connection "
                    f"'{src_ref}' -> '{dst_ref}' joins {src_type} to {dst_type} "
                    f"(connections carry Real values)"
                )
            driven[(dst, dst_var)] = src_ref
            result.append(Connection(src, src_var, dst, dst_var))
    return tuple(result)


def _evaluation_order(scenario, components, connections) -> tuple[str, ...]:
    graph: dict[str, set[str]] = {name: set() for name in components}
    feeding: dict[tuple[str, str], Connection] = {}
    for c in connections:
        if c.dst_var in components[c.dst].feedthrough:
            graph[c.dst].add(c.src)
            feeding[(c.src, c.dst)] = c
    try:
        return tuple(TopologicalSorter(graph).static_order())
    except CycleError as exc:
        nodes = exc.args[1]  # each node feeds the next
        cycle = ", ".join(str(feeding[(a, b)]) for a, b in zip(nodes, nodes[1:]))
        raise ScenarioError(
            f"{scenario.source}: algebraic loop (a cycle of direct feedthrough): {cycle}"
        ) from None


def _decimation(scenario: Scenario, name: str) -> int:
    own = scenario.spec.components[name].step
    base = scenario.spec.experiment.step
    if own is None:
        return 1
    ratio = own / base
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ScenarioError(
            f"{scenario.source}{_line(scenario, 'step')}: component '{name}': step {own} s is "
            f"not an integer multiple of the base step {base} s"
        )
    return round(ratio)


def _bounds(scenario: Scenario, components: dict[str, Component]):
    result = []
    for ref, limit in scenario.spec.experiment.bounds.items():
        comp, _, var = ref.partition(".")
        if comp not in components or var not in components[comp].outputs:
            raise ScenarioError(
                f"{scenario.source}{_line(scenario, ref)}: experiment.bounds: '{ref}' is not "
                f"an output of any component"
            )
        if not limit > 0.0:
            raise ScenarioError(f"{scenario.source}: experiment.bounds: '{ref}' must be > 0")
        result.append((comp, var, float(limit)))
    return tuple(result)


def _unconnected_inputs(components, connections) -> tuple[str, ...]:
    driven = {(c.dst, c.dst_var) for c in connections}
    warnings = []
    for name, comp in components.items():
        for var in comp.inputs:
            if (name, var) not in driven and var not in comp.input_starts:
                start = comp.variables[var].start
                warnings.append(f"input '{name}.{var}' is not connected; it keeps its start "
                                f"value {start}")
    return tuple(warnings)


def build_system(scenario: Scenario) -> System:
    """Check ``scenario`` against its FMUs and resolve everything a run needs."""
    exp = scenario.spec.experiment
    if not exp.stop_time > exp.start_time:
        raise ScenarioError(
            f"{scenario.source}{_line(scenario, 'stop_time')}: experiment.stop_time "
            f"({exp.stop_time}) must be greater than "
            f"start_time ({exp.start_time})"
        )
    step_ns = exp.step * 1e9
    if abs(step_ns - round(step_ns)) > 1e-6 * max(1.0, step_ns):
        raise ScenarioError(f"{scenario.source}{_line(scenario, 'step')}: experiment.step "
                            f"({exp.step} s) must be a whole number of nanoseconds")
    if not scenario.spec.components:
        raise ScenarioError(f"{scenario.source}: no components")
    components = {name: _component(scenario, name) for name in scenario.spec.components}
    connections = _connections(scenario, components)
    for c in connections:
        if c.dst_var in components[c.dst].input_starts:
            raise ScenarioError(
                f"{scenario.source}: input '{c.dst}.{c.dst_var}' has a start value in "
                f"[components.{c.dst}.inputs] but is also driven by '{c.src}.{c.src_var}'"
            )
    order = _evaluation_order(scenario, components, connections)
    return System(scenario, components, connections, order, _bounds(scenario, components),
                  _unconnected_inputs(components, connections))
