"""The shape of the house, checked on the source: no import cycle, no private name taken from
another module, small modules, short engine functions, and the engine never imports a study."""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import pytest

from helpers import ROOT

SRC = ROOT / "src"
MODULES = {".".join(p.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__"): p
           for p in sorted(SRC.rglob("*.py"))}
ENGINE = [p for name, p in MODULES.items() if name.startswith("orchestrator.")
          and not name.startswith(("orchestrator.studies", "orchestrator.cli"))]


def _imported(module: str, path: Path) -> list[tuple[str, list[str]]]:
    """Every import in ``module`` (at any depth), resolved: (module, names taken from it)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [(alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join([*parts, *([node.module] if node.module else [])])
            names = [alias.name for alias in node.names]
            submodules = [f"{base}.{n}" for n in names if f"{base}.{n}" in MODULES]
            found.append((base, [n for n in names if f"{base}.{n}" not in MODULES]))
            found += [(sub, []) for sub in submodules]
    return found


def _graph() -> dict[str, set[str]]:
    return {module: {target for target, _ in _imported(module, path) if target in MODULES
                     and target != module}
            for module, path in MODULES.items()}


def test_the_import_graph_of_src_has_no_cycle():
    graph = {m: {t for t in targets if not m.startswith(t + ".")}  # a package's own face
             for m, targets in _graph().items()}
    try:
        graphlib.TopologicalSorter(graph).prepare()
    except graphlib.CycleError as exc:
        pytest.fail(f"import cycle: {' -> '.join(exc.args[1])}")


def test_the_cycle_check_finds_a_cycle():
    with pytest.raises(graphlib.CycleError):
        graphlib.TopologicalSorter({"a": {"b"}, "b": {"c"}, "c": {"a"}}).prepare()


def test_no_module_takes_a_private_name_from_another():
    taken = [f"{module}: {name} from {target}" for module, path in MODULES.items()
             for target, names in _imported(module, path) if target in MODULES
             for name in names if name.startswith("_") and not name.startswith("__")]
    assert taken == []


def test_the_engine_never_imports_a_study_or_the_command_line():
    for module, targets in _graph().items():
        if MODULES[module] in ENGINE:
            assert not {t for t in targets if t.startswith(("orchestrator.studies",
                                                            "orchestrator.cli"))}, module


@pytest.mark.parametrize("path", sorted([*SRC.rglob("*.py"), *(ROOT / "fmus").rglob("*.py")]),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_no_python_module_is_over_400_lines(path):
    assert len(path.read_text().splitlines()) <= 400


def test_no_engine_function_is_over_60_lines():
    long = [f"{path.relative_to(SRC)}:{node.lineno} {node.name} "
            f"({node.end_lineno - node.lineno + 1} lines)"
            for path in ENGINE for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > 60]
    assert long == []


# The engine's rooms, from the ground up: a module imports only from its own room or one below
# (docs/architecture.md draws them). The package's face (orchestrator/__init__) stands on top.
ENGINE_ROOMS = ("orchestrator.errors", "orchestrator.supply", "orchestrator.core",
                "orchestrator.exchange", "orchestrator.runner", "orchestrator.run_io",
                "orchestrator.studies", "orchestrator.cli")


def _room(module: str) -> int | None:
    for floor, room in enumerate(ENGINE_ROOMS):
        if module == room or module.startswith(room + "."):
            return floor
    return None


def test_every_engine_module_lives_in_a_room():
    homeless = [m for m in MODULES if m.startswith("orchestrator.") and _room(m) is None]
    assert homeless == []


def test_no_engine_import_runs_back_up_a_room():
    upward = [f"{module} -> {target}" for module, targets in _graph().items()
              if (own := _room(module)) is not None
              for target in targets if (floor := _room(target)) is not None and floor > own]
    assert upward == []


def test_the_room_check_sees_an_arrow_back_up():
    assert _room("orchestrator.core.master") < _room("orchestrator.run_io.recorder")
    assert _room("orchestrator.supply.build") < _room("orchestrator.core.system")
