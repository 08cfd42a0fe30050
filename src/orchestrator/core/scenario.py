"""Scenario files (TOML): what to simulate. Loading, ``extends``, changes for a run, schema.

A scenario names its components (an FMU each, built-in key or a path to a .fmu file, with
parameter values), its connections (an output -> the inputs it drives) and the experiment
(start/stop time, step, master algorithm). ``extends = "NAME-OR-PATH"`` starts from another
scenario and overrides it table by table. Everything here is about the file; whether the
variables exist is checked against the FMUs in :mod:`orchestrator.core.system`.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    ValidationError,
)

from ..errors import ScenarioError, did_you_mean
from .changes import Changes, split_target

BUILTIN_DIR = Path(__file__).parents[1] / "scenarios"
DEFAULT_SCENARIO = "paper-proposed"

ParameterValue = StrictBool | StrictInt | StrictFloat


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ComponentSpec(_Strict):
    fmu: str = Field(description="Built-in FMU key (see `hapticfmu build`) or path to a .fmu")
    parameters: dict[str, ParameterValue] = {}
    inputs: dict[str, StrictFloat | StrictInt] = Field(
        default={}, description="Start values of inputs that no connection drives"
    )
    step: float | None = Field(
        default=None, gt=0.0, description="Own step [s]: an integer multiple of the base step"
    )


class ExperimentSpec(_Strict):
    start_time: float = Field(default=0.0, allow_inf_nan=False)
    stop_time: float = Field(allow_inf_nan=False)
    step: float = Field(gt=0.0, allow_inf_nan=False, description="Base communication step [s]")
    master: Literal["gauss-seidel", "jacobi"] = "gauss-seidel"
    fmi: Literal[2, 3] = Field(
        default=2, description="FMI version of the built-in FMUs (a component's FMU file is "
        "whatever version it is)")
    divergence_bound: float = Field(
        default=1e6, gt=0.0, description="Stop when any output's magnitude exceeds this"
    )
    bounds: dict[str, float] = Field(
        default={}, description="Tighter bounds on single outputs, 'component.variable' = limit"
    )


class ScenarioSpec(_Strict):
    name: str
    description: str = ""
    experiment: ExperimentSpec
    components: dict[str, ComponentSpec]
    connections: dict[str, list[str]] = {}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file, with where it came from (for messages and relative paths)."""

    spec: ScenarioSpec
    source: str  # the file path or "built-in NAME", for messages
    base_dir: Path  # relative FMU paths resolve against it
    text: str  # the file as written, recorded with the results
    # "component.parameter" -> who changed it for this run ("--set", or a study's name)
    overridden: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def name(self) -> str:
        return self.spec.name


def builtin_names() -> list[str]:
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def _resolve(ref: str | Path, relative_to: Path | None = None) -> tuple[Path, str]:
    path = Path(ref)
    if relative_to is not None and not path.is_absolute():
        candidate = relative_to / path
        if candidate.is_file():
            return candidate, str(candidate)
    if path.is_file():
        return path, str(path)
    builtin = BUILTIN_DIR / f"{ref}.toml"
    if isinstance(ref, str) and "/" not in ref and builtin.is_file():
        return builtin, f"built-in scenario '{ref}'"
    raise ScenarioError(
        f"unknown scenario '{ref}'{did_you_mean(str(ref), builtin_names())}: no such file, and "
        f"not a built-in (built-in: {', '.join(builtin_names())})"
    )


def _parse_toml(path: Path, source: str) -> tuple[dict[str, Any], str]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        kind = ("an MCAP recording" if path.read_bytes()[:5] == b"\x89MCAP" else
                "not UTF-8 text")
        raise ScenarioError(f"{source}: not a scenario file ({kind}; a scenario is a TOML "
                            "file: hapticfmu scenarios --show NAME prints one)") from None
    except OSError as exc:
        raise ScenarioError(f"{source}: cannot read: {exc.strerror or exc}") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: TOML syntax error: {exc}") from None


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Table by table; a component whose ``fmu`` changes is replaced whole, since the old
    FMU's parameters and start values mean nothing to the new one."""
    merged = dict(base)
    for key, value in over.items():
        swapped = (isinstance(value, dict) and isinstance(merged.get(key), dict)
                   and "fmu" in value and value["fmu"] != merged[key].get("fmu"))
        if swapped:
            merged[key] = value
        elif isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _load_data(path: Path, source: str, chain: tuple[Path, ...]) -> dict[str, Any]:
    if path.resolve() in chain:
        raise ScenarioError(f"{source}: 'extends' forms a cycle")
    data, _ = _parse_toml(path, source)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ScenarioError(f"{source}: 'extends' must be a scenario name or path")
    try:
        parent_path, parent_source = _resolve(parent, relative_to=path.parent)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: extends: {exc}") from None
    base = _load_data(parent_path, parent_source, (*chain, path.resolve()))
    return _merge(base, data)


def line_of(text: str, key: str, after: str = "", literal: bool = False) -> str:
    """' (line N)' for where ``key`` is defined (after the first ``after``), or ''.

    With ``literal`` the first occurrence of the text ``key`` itself is found.
    """
    start = text.find(after) if after else 0
    if start < 0:
        return ""
    if literal:
        pos = text.find(key, start)
    else:
        pattern = re.compile(rf'(^\s*|[{{,]\s*)"?{re.escape(key)}"?\s*=', re.M)
        match = pattern.search(text, start)
        pos = match.start() if match else -1
    return f" (line {text.count(chr(10), 0, pos) + 1})" if pos >= 0 else ""


# What a value of each of pydantic's types is, in a scenario's words (a number first)
_EXPECTED = {"float": "a number", "int": "an integer", "bool": "a boolean",
             "str": "a string", "dict": "a table", "list": "a list"}


def _schema_error(source: str, text: str, exc: ValidationError) -> ScenarioError:
    """The first error as one line: the key, what was expected and what was found; an
    unknown key with the nearest known one."""
    errors = exc.errors()
    err = errors[0]
    # a value of a union type fails once per member ('K.bool', 'K.int', 'K.float')
    parts = [part for part in err["loc"] if not (isinstance(part, str) and part in _EXPECTED)]
    alternatives = {str(e["loc"][-1]) for e in errors if list(e["loc"][:len(parts)]) == parts
                    and len(e["loc"]) == len(parts) + 1}
    if not alternatives and err["type"].endswith(("_type", "_parsing")):
        alternatives = {err["type"].split("_")[0]}
    if "float" in alternatives:
        alternatives.discard("int")  # an integer is a number
    loc = ".".join(str(part) for part in parts)
    line = line_of(text, str(parts[-1])) if parts else ""
    if err["type"] == "extra_forbidden":
        message = f"unknown key '{loc}'{did_you_mean(str(parts[-1]), _known_keys(parts))}"
    elif err["type"] == "missing":
        message = f"missing key '{loc}'"
    elif alternatives and alternatives <= set(_EXPECTED):
        expected = " or ".join(_EXPECTED[a] for a in _EXPECTED if a in alternatives)
        message = f"'{loc}': expected {expected} (got {err.get('input')!r})"
    else:
        message = f"'{loc}': {err['msg']} (got {err.get('input')!r})"
    return ScenarioError(f"{source}{line}: {message}")


def _known_keys(loc: list) -> list[str]:
    """The keys the table at ``loc[:-1]`` may hold (none where its keys are free)."""
    model: Any = ScenarioSpec
    for part in loc[:-1]:
        field = (model.model_fields.get(str(part))
                 if isinstance(model, type) and issubclass(model, BaseModel) else None)
        if field is not None:
            model = field.annotation
        elif getattr(model, "__origin__", None) is dict:
            model = model.__args__[1]  # a component's name, say: its spec
        else:
            return []
    return list(model.model_fields) if isinstance(model, type) and issubclass(
        model, BaseModel) else []


def load_scenario(ref: str | Path | None = None) -> Scenario:
    """Load a scenario by TOML file path or built-in name (``None``: the default scenario);
    ``orchestrator.runner.load`` also takes SSP archives."""
    path, source = _resolve(ref if ref is not None else DEFAULT_SCENARIO)
    data = _load_data(path, source, ())
    text = path.read_text(encoding="utf-8")
    if "name" not in tomllib.loads(text):  # a file that extends another is its own scenario
        data["name"] = path.stem
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as exc:
        raise _schema_error(source, text, exc) from None
    return Scenario(spec=spec, source=source, base_dir=path.parent, text=text)


def with_changes(scenario: Scenario, changes: Changes) -> Scenario:
    """The scenario with ``changes`` applied (FMUs replaced, then parameters, then the
    experiment); a change to a component the scenario lacks, or a value that is not a number
    or true/false, is a ScenarioError naming ``changes.origin``."""
    components = dict(scenario.spec.components)
    overridden = dict(scenario.overridden)
    for name, fmu in changes.replace.items():
        if name not in components:
            raise ScenarioError(f"{changes.origin}: cannot replace '{name}': no such component "
                                f"in {scenario.source} (components: {', '.join(components)})")
        components[name] = ComponentSpec(fmu=_replacement(changes.origin, name, fmu))
        # what earlier changes set on it was for the old FMU, and went with it
        overridden = {t: o for t, o in overridden.items() if t.partition(".")[0] != name}
    parameters = {name: dict(c.parameters) for name, c in components.items()}
    for target, value in changes.parameters.items():
        try:
            comp, param = split_target(target)
        except ValueError as exc:
            raise ScenarioError(f"{changes.origin} {target}={value!r}: {exc}") from None
        if comp not in parameters:
            raise ScenarioError(
                f"{changes.origin} {target}={value!r}: unknown component '{comp}'"
                f"{did_you_mean(comp, components)} in {scenario.source} "
                f"(components: {', '.join(components)})")
        parameters[comp][param] = value
        overridden[target] = changes.origin
    changed_components = {target.partition(".")[0] for target in changes.parameters}
    spec = scenario.spec.model_copy(update={"components": {
        name: _with_parameters(changes.origin, name, c, parameters[name])
        if name in changed_components else c for name, c in components.items()}})
    changed = Scenario(spec, scenario.source, scenario.base_dir, scenario.text,
                       MappingProxyType(overridden))
    # the command line's own options (--stop-time, --master) are named for themselves
    origin = None if changes.origin == "--set" else changes.origin
    return with_experiment(changed, origin, stop_time=changes.stop_time, master=changes.master,
                           fmi=changes.fmi)


def _replacement(origin: str, name: str, fmu: str) -> str:
    """A replacing FMU: a built-in key, or a path (a relative one is relative to the current
    directory, not to the scenario: the changes do not come from its file)."""
    from ..supply.build import BUILTIN_FMUS

    if fmu in BUILTIN_FMUS:
        return fmu
    path = Path(fmu).absolute()
    if not path.is_file():
        raise ScenarioError(
            f"{origin}: cannot replace '{name}': fmu '{fmu}' is neither a built-in FMU "
            f"({', '.join(BUILTIN_FMUS)}) nor an existing file ({path}; a relative path is "
            f"relative to the current directory)")
    return str(path)


def _with_parameters(origin: str, name: str, spec: ComponentSpec,
                     parameters: dict[str, Any]) -> ComponentSpec:
    """``spec`` with these parameters, validated as a scenario file's are."""
    try:
        return ComponentSpec.model_validate({**spec.model_dump(), "parameters": parameters})
    except ValidationError as exc:
        param = str(exc.errors()[0]["loc"][1])
        value = parameters[param]
        raise ScenarioError(f"{origin} {name}.{param}={value!r}: {value!r} is not a number or "
                            f"true/false") from None


def with_experiment(scenario: Scenario, origin: str | None = None, **changes: Any) -> Scenario:
    """The scenario with experiment settings replaced. Errors name ``origin`` (who asked,
    with the value), or else the command line's option (--stop-time, --master, --fmi)."""
    changes = {k: v for k, v in changes.items() if v is not None}
    if not changes:
        return scenario

    def where(key: str) -> str:
        if origin is None:
            return f"--{key.replace('_', '-')}"
        return f"{origin} {key}={changes.get(key)!r}"

    try:
        experiment = ExperimentSpec.model_validate(
            {**scenario.spec.experiment.model_dump(), **changes}
        )
    except ValidationError as exc:
        err = exc.errors()[0]
        raise ScenarioError(f"{where(str(err['loc'][0]))}: {err['msg']}") from None
    if not experiment.stop_time > experiment.start_time:
        raise ScenarioError(
            f"{where('stop_time' if 'stop_time' in changes else 'start_time')}: stop_time "
            f"({experiment.stop_time}) must be greater than start_time "
            f"({experiment.start_time})")
    spec = scenario.spec.model_copy(update={"experiment": experiment})
    return Scenario(spec, scenario.source, scenario.base_dir, scenario.text, scenario.overridden)
