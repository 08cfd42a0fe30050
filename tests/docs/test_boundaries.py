"""Import boundaries of the layers (docs/architecture.md): checked on the source, so a
violation fails."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from helpers import ROOT

SRC = ROOT / "src"


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("path", sorted((SRC / "hapticfmu" / "models").glob("*.py")),
                         ids=lambda p: p.name)
def test_models_are_pure_numerics(path):
    # Models run inside the FMUs: only the standard library (and numpy) may be imported.
    allowed = {"__future__", "math", "dataclasses", "collections", "typing", "numpy",
               "importlib", "itertools", "functools", "ctypes", "pathlib", "enum", "array",
               "struct", "zlib"}
    assert _imports(path) <= allowed


@pytest.mark.parametrize("path", sorted((SRC / "hapticfmu").rglob("*.py")), ids=str)
def test_hapticfmu_never_imports_fmi_code_or_the_orchestrator(path):
    assert not _imports(path) & {"fmpy", "pythonfmu", "orchestrator"}


def test_docs_fmu_tables_are_the_generated_ones():
    from orchestrator.supply.variable_tables import fmu_tables_markdown

    page = (SRC.parent / "docs" / "fmus.md").read_text()
    start = page.index("<!-- fmu-tables -->\n") + len("<!-- fmu-tables -->\n")
    end = page.index("\n<!-- /fmu-tables -->")
    assert page[start:end] == fmu_tables_markdown().rstrip("\n")
