"""The command line in this process: ``run_command``, the function ``hapticfmu`` runs, with its
stdout and stderr captured. For tests of what a command says and returns; the ``run_cli``
fixture starts the real entry point in a subprocess (~0.5 s of imports each), for what only a
process shows (signals, the exit through os._exit, a closed pipe, the environment)."""

from __future__ import annotations

import contextlib
import io
import subprocess
from pathlib import Path


def in_process(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``hapticfmu ARGS`` run in this process, in ``cwd`` if given, as a finished process."""
    from orchestrator.cli.app import run_command

    out, err = io.StringIO(), io.StringIO()
    with contextlib.chdir(cwd or Path.cwd()), contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err):
        code = run_command(list(args))
    return subprocess.CompletedProcess(["hapticfmu", *args], code, out.getvalue(),
                                       err.getvalue())
