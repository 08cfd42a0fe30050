"""The examples of README.md and docs/*.md as blocks, and the runner that runs each page's
blocks in order, once, in the page's own directory (tests/docs/test_docs.py says how)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from helpers import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUN = {"sh", "python"}
SHOWN = {"text", "toml", "c"}
CHECKOUT = ("src", "tests", "foxglove")  # linked into each page's directory
NOT_RUN = "pip install"  # installs into the test interpreter; CI runs the Quickstart's itself
TIMEOUT = 3000.0  # a hang guard: seconds a block may take (reproduce: 50 s quiet, 263 s loaded)
# Python blocks: compiled under the page's name, padded so tracebacks give the page's lines.
PYTHON_BOOT = ("import sys; exec(compile(sys.stdin.read(), sys.argv[1], 'exec'), "
               "{'__name__': '__main__'})")


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # of the opening fence, 1-based
    lang: str
    code: str

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def _blocks(page: Path) -> list[Block]:
    """The fenced code blocks of a page (fences at the start of a line)."""
    lines = page.read_text().splitlines()
    blocks, i = [], 0
    while i < len(lines):
        opening = re.match(r"^```(\S*)\s*$", lines[i])
        if opening:
            end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), None)
            assert end is not None, f"{page.relative_to(ROOT)}:{i + 1}: unclosed code block"
            blocks.append(Block(page, i + 1, opening[1], "\n".join(lines[i + 1:end]) + "\n"))
            i = end
        i += 1
    return blocks


BLOCKS = [block for page in PAGES for block in _blocks(page)]
RUNNABLE = [block for block in BLOCKS if block.lang in RUN and NOT_RUN not in block.code]


class PageRunner:
    """Runs the blocks of each page in order, each once, in the page's own directory."""

    def __init__(self, root: Path, cache: Path):
        self.root = root
        self.env = os.environ.copy()
        self.env["HAPTICFMU_CACHE"] = str(cache)
        self.env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{self.env.get('PATH', '')}"
        self.env["MPLBACKEND"] = "Agg"
        self.failures: dict[Block, str | None] = {}

    def directory(self, page: Path) -> Path:
        where = self.root / str(page.relative_to(ROOT)).replace("/", "_").removesuffix(".md")
        if not where.exists():
            where.mkdir(parents=True)
            for name in CHECKOUT:
                (where / name).symlink_to(ROOT / name, target_is_directory=True)
        return where

    def result(self, block: Block) -> str | None:
        """None when the block (and so every earlier block of its page) ran; else why not."""
        earlier = [b for b in RUNNABLE if b.page == block.page and b.line < block.line]
        for before in earlier:
            if before not in self.failures:
                self.failures[before] = self._run(before)
        if block not in self.failures:
            self.failures[block] = self._run(block)
        failure = self.failures[block]
        failed_before = [b.id for b in earlier if self.failures[b] is not None]
        if failure is not None and failed_before:
            failure += f"\n(earlier blocks of this page failed too: {', '.join(failed_before)})"
        return failure

    def _run(self, block: Block) -> str | None:
        if block.lang == "sh":
            command, stdin = ["bash", "-e", "-o", "pipefail", "-c", block.code], None
        else:
            command = [sys.executable, "-c", PYTHON_BOOT, str(block.page.relative_to(ROOT))]
            stdin = "\n" * block.line + block.code
        try:
            done = subprocess.run(command, input=stdin, cwd=self.directory(block.page),
                                  env=self.env, capture_output=True, text=True, timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            return f"{block.id}: still running after {TIMEOUT:g} s"
        if done.returncode == 0 and "[ERROR]" not in done.stdout + done.stderr:
            return None  # a successful example prints no FMU error (as fmpy shows them)
        said = "" if done.returncode else " but printed [ERROR]"
        return (f"{block.id} ({block.lang}) exited with {done.returncode}{said}\n"
                f"--- stdout (end)\n{done.stdout[-3000:]}\n--- stderr (end)\n{done.stderr[-3000:]}")


def reproduce_block() -> tuple[Block, str]:
    """The README tour's block that runs ``hapticfmu reproduce -o DIR``, and its DIR."""
    readme = ROOT / "README.md"
    for block in RUNNABLE:
        found = re.search(r"^hapticfmu reproduce -o (\S+)", block.code, re.M)
        if block.page == readme and found:
            return block, found[1]
    raise LookupError("README.md has no block running 'hapticfmu reproduce -o DIR'")
