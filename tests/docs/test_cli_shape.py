"""The command line's own shape: one ``--set`` option, short functions."""

from __future__ import annotations

import ast
from pathlib import Path

CLI = Path(__file__).resolve().parents[2] / "src" / "orchestrator" / "cli"


def test_the_set_option_is_declared_once():
    declared = [f"{path.name}:{node.lineno}" for path in sorted(CLI.glob("*.py"))
                for node in ast.walk(ast.parse(path.read_text()))
                if isinstance(node, ast.Constant) and node.value == "--set"]
    assert len(declared) == 1, declared


def test_no_command_line_function_body_is_over_60_lines():
    long = [f"{path.name}:{node.lineno} {node.name}"
            for path in sorted(CLI.glob("*.py"))
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.body[0].lineno + 1 > 60]
    assert long == []
