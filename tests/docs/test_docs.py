"""The docs are true: the public API is documented as python-control documents its functions
(numpydoc sections naming every parameter, and what comes back), and every example of README.md
and docs/*.md runs.

Examples: each ```sh block runs under ``bash -e -o pipefail -c``, each ```python block with
``sys.executable`` in a subprocess (so it cannot disturb this process). The blocks of one page
run in order, each once, in one fresh directory of their own: a block may use a file an earlier
block of its page wrote (the guide says so), and a test of one block first runs the page's
blocks before it, so ``-k 'docs/fmus.md:190'`` works alone. The directory holds symlinks to the
repository's ``src/``, ``tests/`` and ``foxglove/``, so an example may name a file of the source
checkout (``tests/interop/c_host.c``) by a relative path. ``HAPTICFMU_CACHE`` is this session's
FMU cache (conftest's ``fmu_cache``). ```text (output), ```toml and ```c blocks are shown, not
run; a ```toml scenario is checked with ``hapticfmu check``. Blocks that ``pip install`` are not
run: they would install into the interpreter running the tests, and CI (``.ci/run``) runs the
Quickstart's test command itself, verbatim."""

from __future__ import annotations

import importlib
import inspect
import re
import tomllib
from pathlib import Path

import pytest

from helpers import ROOT
from helpers.pages import BLOCKS, NOT_RUN, PAGES, RUN, SHOWN

PUBLIC = {
    "hapticfmu.analysis": None,  # its __all__
    "hapticfmu.analysis.passivity": None,
    "hapticfmu.analysis.transparency": None,
    "hapticfmu.analysis.stability": None,
    "hapticfmu.analysis.identification": None,
    "hapticfmu.analysis.hand": None,
    "hapticfmu.analysis.coupling": None,
    "hapticfmu.analysis.quantization": None,
    "hapticfmu.analysis.energy": None,
    "hapticfmu.results": ["read", "summarize"],
    "hapticfmu.results.export": ["to_csv", "select", "plot"],
    "orchestrator": ["prepare", "simulate"],
    "orchestrator.studies.sweep": ["run_sweep"],
    "orchestrator.run_io.run_state": ["save_at", "read", "continued"],
    "orchestrator.studies.measure": ["loop_of", "loop_params", "measure_admittance",
                                     "exponential_response"],
    "orchestrator.studies.passivity": ["energy_test"],
    "orchestrator.studies.hand": None,
    "orchestrator.studies.quantization": ["hunting_test"],
    "orchestrator.studies.identify": ["identify"],
    "orchestrator.studies.stability": ["stability_map"],
    "orchestrator.studies.optimize": ["index_curves"],
}


def _functions():
    for module_name, names in PUBLIC.items():
        module = importlib.import_module(module_name)
        if names is None:
            names = getattr(module, "__all__", None) or [
                n for n, v in vars(module).items() if inspect.isfunction(v)
                and v.__module__ == module_name and not n.startswith("_")]
        for name in names:
            value = getattr(module, name)
            if inspect.isfunction(value):
                yield f"{module_name}.{name}", value


def _documented(section: str) -> set[str]:
    names = set()
    for line in section.splitlines():  # "name : type" or "a, b : type", not indented
        match = re.match(r"^(\w[\w, ]*?)\s*(?::.*)?$", line)
        if match:
            names.update(n.strip() for n in match[1].split(","))
    return names


def _section(doc: str, title: str) -> str | None:
    match = re.search(rf"\n\s*{title}\n\s*-+\n(.*?)(?=\n\s*\w[\w ]*\n\s*-+\n|\Z)", doc, re.S)
    return match[1] if match else None


@pytest.mark.parametrize("name, function", list(_functions()), ids=lambda v: v
                         if isinstance(v, str) else "")
def test_every_public_function_documents_its_parameters_and_result(name, function):
    doc = inspect.getdoc(function)
    assert doc, f"{name} has no docstring"
    signature = inspect.signature(function)
    parameters = [p for p in signature.parameters if p not in ("self", "cls")]
    if parameters:
        section = _section("\n" + doc, "Parameters")
        assert section is not None, f"{name}: no Parameters section"
        missing = set(parameters) - _documented(section)
        assert not missing, f"{name}: {sorted(missing)} not documented"
    if signature.return_annotation not in (None, "None", inspect.Signature.empty):
        assert _section("\n" + doc, "Returns") is not None, f"{name}: no Returns section"


# ---- the examples of README.md and docs/ ------------------------------------------------------

@pytest.mark.parametrize("block", [
    pytest.param(b, marks=pytest.mark.skip(reason="installs packages: CI runs it (.ci/run)"))
    if NOT_RUN in b.code else b
    for b in BLOCKS if b.lang in RUN], ids=lambda b: b.id)
def test_the_example_runs(block, page_runner):
    failure = page_runner.result(block)
    assert failure is None, failure


def test_every_code_block_says_what_it_is():
    """A block without a known language would be neither run nor knowingly shown."""
    unknown = [f"{b.id}: '{b.lang}'" for b in BLOCKS if b.lang not in RUN | SHOWN]
    assert not unknown, f"code blocks must be one of {sorted(RUN | SHOWN)}: {unknown}"


def test_the_quickstart_keeps_its_commands_verbatim():
    """CI greps the README for the test command, and runs it (.ci/run)."""
    readme = [b.code.strip() for b in BLOCKS if b.page == ROOT / "README.md" and b.lang == "sh"]
    assert "python3 -m pip install . && hapticfmu run" in readme
    assert 'python3 -m pip install -e ".[test]" && python3 -m pytest -q' in readme
    assert 'python3 -m pip install -e ".[test]" && python3 -m pytest -q' in \
        (ROOT / ".ci" / "run").read_text()


@pytest.mark.parametrize("block", [b for b in BLOCKS if b.lang == "toml"], ids=lambda b: b.id)
def test_the_scenario_file_examples_are_valid(block, run_cli, tmp_path):
    scenario = tomllib.loads(block.code)
    if not {"extends", "components"} & scenario.keys():
        pytest.skip("not a whole scenario file")
    path = tmp_path / "example.toml"
    path.write_text(block.code)
    done = run_cli("check", str(path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _prose(page: Path) -> str:
    """A page without its code blocks (whose '#' lines are comments, not headings)."""
    return re.sub(r"^```.*?^```[^\n]*$", "", page.read_text(), flags=re.M | re.S)


def _links(page: Path) -> list[str]:
    return re.findall(r"\]\(([^)\s]+)\)", _prose(page))


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_links_between_pages_resolve(page):
    broken = []
    for link in _links(page):
        if re.match(r"^[a-z]+:", link):
            continue  # http(s):, mailto:
        target, _, anchor = link.partition("#")
        path = (page.parent / target).resolve() if target else page
        if not path.exists():
            broken.append(f"{link}: no such file")
        elif anchor:
            headings = re.findall(r"^#{1,6} (.+)$", _prose(path), re.M)
            if anchor not in {_slug(h) for h in headings}:
                broken.append(f"{link}: no such heading in {path.relative_to(ROOT)}")
    assert not broken, broken


def test_every_docs_page_is_linked_from_the_readme_and_the_guide():
    guide = ROOT / "docs" / "README.md"
    for index in (ROOT / "README.md", guide):
        linked = {(index.parent / link.partition("#")[0]).resolve() for link in _links(index)}
        missing = [p.name for p in PAGES[1:] if p != guide and p.resolve() not in linked]
        assert not missing, f"{index.relative_to(ROOT)} does not link {missing}"
