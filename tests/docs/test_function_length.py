"""Every function body in src/ and fmus/, Python and C, is at most 60 lines.

Python is measured by ``ast`` (first statement of the body to its last line, nested functions
counted in their parent too); C by a brace-matching scanner that skips strings, character
literals, comments and preprocessor lines (the lines strictly between a function's braces)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIMIT = 60
PYTHON = sorted([*(ROOT / "src").rglob("*.py"), *(ROOT / "fmus").rglob("*.py")])
C = sorted([*(ROOT / "src").rglob("*.c"), *(ROOT / "fmus").rglob("*.c")])

# Functions other helpers are shortening on their own branches; the lead empties this set when
# merging them. Nothing else may stand here.
PENDING: set[str] = set()  # none left (the CLI's sweep: cli/sweep.py, 21 lines)


def python_function_lengths(source: str) -> list[tuple[str, int]]:
    """(name, body lines) of every function and method in a Python module, nested ones too."""
    return [(node.name, node.end_lineno - node.body[0].lineno + 1)
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]


_LEXEME = re.compile(r'"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'|/\*.*?\*/|//[^\n]*',
                     re.DOTALL)
_DIRECTIVE = re.compile(r"^[ \t]*#(?:[^\n]*\\\n)*[^\n]*", re.MULTILINE)


def _blank(match: re.Match[str]) -> str:
    """A lexeme or directive replaced by spaces, its newlines kept (line numbers stay)."""
    return re.sub(r"[^\n]", " ", match.group())


def c_function_lengths(source: str) -> list[tuple[str, int]]:
    """(name, body lines) of every function defined at file scope in a C source."""
    code = _DIRECTIVE.sub(_blank, _LEXEME.sub(_blank, source))
    found, depth, opened, name = [], 0, 0, None
    for at, char in enumerate(code):
        if char == "{":
            if depth == 0:
                name, opened = _function_name(code[:at]), code.count("\n", 0, at)
            depth += 1
        elif char == "}":
            depth -= 1
            if depth == 0 and name is not None:
                found.append((name, max(0, code.count("\n", 0, at) - opened - 1)))
    return found


def _function_name(head: str) -> str | None:
    """The name a top-level ``{`` opens, when it opens a function body (``name(...) {``)."""
    head = head.rstrip()
    if not head.endswith(")"):
        return None  # struct, enum, union or an initializer
    depth = 0
    for at in range(len(head) - 1, -1, -1):
        depth += {")": 1, "(": -1}.get(head[at], 0)
        if depth == 0:
            match = re.search(r"(\w+)\s*$", head[:at])
            return match.group(1) if match else None
    return None


def _long(paths: list[Path], measure) -> list[str]:
    return [f"{path.relative_to(ROOT)}:{name}:{lines}" for path in paths
            for name, lines in measure(path.read_text()) if lines > LIMIT
            and f"{path.relative_to(ROOT)}:{name}" not in PENDING]


def test_no_python_function_body_is_over_60_lines():
    assert _long(PYTHON, python_function_lengths) == []


def test_no_c_function_body_is_over_60_lines():
    assert C, "no C source found"
    assert _long(C, c_function_lengths) == []


def test_every_pending_function_still_exists_and_is_long():
    """An entry that has become short (or gone) leaves the set, so it cannot hide a new one."""
    measured = {f"{path.relative_to(ROOT)}:{name}": lines
                for paths, measure in ((PYTHON, python_function_lengths),
                                       (C, c_function_lengths))
                for path in paths for name, lines in measure(path.read_text())}
    assert {entry for entry in PENDING if measured.get(entry, 0) <= LIMIT} == set()


PY_SAMPLE = '''
def short():
    """Doc."""
    return 1


def outer():
    x = 1

    def inner():
        return x
    return inner
'''

C_SAMPLE = r'''
#define STUB(name) static int name(void) { return 0; }
struct point { int x; };
static const char *text = "} not a brace {";
static const char brace = '{';
/* a comment with { braces } */
static int add(int a,
               int b)
{
    // a } in a line comment
    int table[2] = {a, b};
    return table[0] + table[1];
}
static int one(void) { return 1; }
'''


def test_the_python_measure_counts_body_lines():
    assert python_function_lengths(PY_SAMPLE) == [("short", 2), ("outer", 5), ("inner", 1)]


def test_the_c_scanner_skips_strings_chars_comments_and_directives():
    assert c_function_lengths(C_SAMPLE) == [("add", 3), ("one", 0)]


@pytest.mark.parametrize("lines", [LIMIT, LIMIT + 1])
def test_the_c_scanner_sees_a_long_function(lines):
    source = "int f(void)\n{\n" + "    x();\n" * lines + "}\n"
    assert c_function_lengths(source) == [("f", lines)]
