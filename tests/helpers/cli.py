"""The ``hapticfmu`` command line run in this process: the same parsing, work, printing and exit
code as the ``run_cli`` fixture's subprocess (``orchestrator.cli.app.run_command``, which the
entry point hands to ``os._exit``), without a second interpreter's start and imports (~2 CPU s
each). For tests about what a command computes and prints; a test about the process (the exit
status a shell sees, a signal, a file left by a dying process) keeps ``run_cli``."""

from __future__ import annotations

import io
import os
import subprocess
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path


def run_in_process(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``hapticfmu ARGS`` run in ``cwd`` (where a command's default output lands), its stdout,
    stderr and exit code as ``run_cli`` returns them."""
    from orchestrator.cli.app import run_command

    stdout, stderr = io.StringIO(), io.StringIO()
    previous = Path.cwd()
    os.chdir(cwd)
    try:
        with redirect_stdout(stdout), redirect_stderr(stderr):
            code = run_command(list(args))
    finally:
        os.chdir(previous)
    return subprocess.CompletedProcess(["hapticfmu", *args], code, stdout.getvalue(),
                                       stderr.getvalue())
