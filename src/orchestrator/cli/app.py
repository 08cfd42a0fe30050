"""The ``hapticfmu`` command line: the Typer app, its consoles and error reporting.

Errors the user can fix are reported as one line on stderr, naming the culprit, with the exit
codes of :data:`orchestrator.errors.EXIT_CODES`; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import contextlib
import copy
import errno
import os
import sys
from collections.abc import Iterator
from enum import Enum
from typing import Annotated, Any, Optional

import typer
from rich.console import Console

from hapticfmu.results.errors import ResultsFileError

from ..errors import EXIT_CODES, HapticFmuError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: "[s]" is a unit, not markup
    help="FMI 2.0 and 3.0 co-simulation of transparency-optimized haptic control (Kim et "
    "al.).\n\n"
    "Exit codes: " + "; ".join(f"{code} {text}" for code, text in EXIT_CODES.items()),
)
# emoji=False: ":b:" in a user's text (wall.K=a:b:c) must not print as an emoji
out = Console(highlight=False, soft_wrap=True, emoji=False)
err = Console(stderr=True, highlight=False, soft_wrap=True, emoji=False)
_state = {"debug": False}


class Master(str, Enum):
    gauss_seidel = "gauss-seidel"
    jacobi = "jacobi"


class Fmi(str, Enum):
    """An FMI version of the built-in FMUs."""

    two = "2"
    three = "3"


def fmi_version(fmi: Fmi | None) -> int | None:
    return int(fmi.value) if fmi is not None else None


FMI_HELP = "FMI version of the built-in FMUs, 2 or 3 (default: the scenario's, else 2)."

# The one --set option of every command that takes a scenario
Assignments = Annotated[Optional[list[str]], typer.Option(
    "--set", help="Override a parameter: COMPONENT.PARAMETER=VALUE (repeatable; in a sweep or "
    "a map, for every point).")]


@contextlib.contextmanager
def reported() -> Iterator[None]:
    """Turn our errors into one line on stderr and their exit code."""
    try:
        yield
    except (HapticFmuError, ResultsFileError) as exc:
        if _state["debug"]:
            raise
        err.print(f"hapticfmu: error: {exc}", markup=False)
        raise typer.Exit(getattr(exc, "exit_code", 2)) from None
    except KeyboardInterrupt:
        err.print("hapticfmu: interrupted", markup=False)
        raise typer.Exit(130) from None
    except OSError as exc:
        if _state["debug"] or not exc.filename:
            raise
        # A path given on the command line that cannot be written (or read)
        err.print(f"hapticfmu: error: {exc.filename}: {exc.strerror}", markup=False)
        raise typer.Exit(2) from None


def _version(shown: bool) -> None:
    if shown:
        import hapticfmu  # its own version, as the recorder's: no installed metadata needed

        out.print(f"hapticfmu {hapticfmu.__version__}")
        raise typer.Exit()


@app.callback()
def _options(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks.")] = False,
    version: Annotated[bool, typer.Option(
        "--version", callback=_version, is_eager=True, help="Show the version and exit.")] =
        False,
) -> None:
    _state["debug"] = debug


# What each option's value is, in the help (typer would show its Python type, "<list[str]>").
METAVARS = {
    "assignments": "COMPONENT.PARAMETER=VALUE", "grid": "COMPONENT.PARAMETER=AXIS",
    "stop_time": "SECONDS", "jobs": "N", "points": "N", "record_every": "N",
    "record": "PATTERNS", "signals": "PATTERN", "scenario": "SCENARIO",
    "file": "FILE.mcap", "output": "PATH", "mcap_dir": "DIR", "csv_dir": "DIR",
    "executor": "processes|dask", "scheduler": "tcp://HOST:PORT", "master":
    "gauss-seidel|jacobi", "param": "COMPONENT.PARAMETER", "span": "LOW HIGH",
    "reading": "wall|paper", "weight_hz": "HZ", "stiffness": "GRID", "damping": "VALUES",
    "axis": "x|y|z|rx|ry|rz", "omega_min": "RAD/S", "omega_max": "RAD/S",
    "duration": "SECONDS", "time_window": "START END", "show": "NAME", "realtime": "[FACTOR]",
    "live": "[HOST:PORT]", "save_state": "FILE", "from_state": "FILE", "at": "SECONDS",
    "scene_rate": "HZ", "translation": "M", "rotation": "RAD", "levels": "N", "stroke": "M",
    "table": "FILE",
    "most": "SAMPLES", "delay": "SAMPLES", "law": "uniform|two-point", "late": "P",
    "runs": "N", "seed": "S",
}


# Typer's usage error (its vendored click's): found from a public class, not imported
UsageError: type[Exception] = next(
    c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")


def command(only: str | None = None) -> Any:
    """The app's command, every value's placeholder named (``METAVARS``) and every command's
    first sentence, whole, in the list of ``hapticfmu --help``. ``only``: a command line's
    first word; if it names a command, the group holds that one alone (it parses and helps
    the same, and making all fifteen is ~15 ms of every command's start-up)."""
    source = app
    named = [c for c in app.registered_commands if only == (
        c.name or typer.main.get_command_name(getattr(c.callback, "__name__", "")))]
    if only is not None and named:
        source = copy.copy(app)
        source.registered_commands = named
    root = typer.main.get_command(source)
    for sub in getattr(root, "commands", {}).values():
        if not sub.short_help and sub.help:
            sub.short_help = first_sentence(sub.help)
        for param in sub.params:
            takes_value = param.param_type_name == "argument" or not getattr(
                param, "is_flag", False)
            if takes_value and param.name and param.name != "help":
                param.metavar = METAVARS.get(param.name, param.name.upper())
            if param.param_type_name == "argument":  # its name says it; no "<str>" after it
                # (typer's plain help, rich_markup_mode=None, shows this type too)
                param.display_type_rich = lambda ctx: None
    return root


ABBREVIATIONS = ("Fig.", "Figs.", "Sec.", "Eq.", "Eqs.", "e.g.", "i.e.", "al.", "cf.", "vs.")


def first_sentence(help_text: str) -> str:
    """The first sentence of the first paragraph: up to a word ending in "." that is no
    abbreviation and is followed by a capital or nothing (click's own short help stops at the
    first such word, "The paper's Figs.")."""
    words = help_text.split("\n\n")[0].split()
    for i, word in enumerate(words):
        last = i == len(words) - 1
        if word.endswith(".") and not word.endswith(ABBREVIATIONS) and (
                last or words[i + 1][:1].isupper()):
            return " ".join(words[:i + 1])
    return " ".join(words)



def Table(*columns: Any, **options: Any) -> Any:
    """rich's Table, imported when a command prints one, not in every command's start-up."""
    from rich.table import Table as RichTable

    return RichTable(*columns, **options)


def print_json(data: Any) -> None:
    """``data`` as one JSON object on stdout, for scripts: JSON has no inf or nan, so those
    are written as the strings "inf", "-inf" and "nan"."""
    import json
    import math

    def clean(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return str(value)
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    sys.stdout.write(json.dumps(clean(data), indent=2) + "\n")
    sys.stdout.flush()


def warn(system) -> None:
    for warning in system.warnings:
        err.print(f"hapticfmu: warning: {warning}", markup=False)


@contextlib.contextmanager
def stop_on_signals():
    """SIGINT/SIGTERM ask the run to stop at the end of the current step."""
    import signal
    import threading

    from ..errors import Interrupted

    stop = threading.Event()
    received: dict[str, Any] = {"name": "SIGINT", "code": 130}
    codes = {signal.SIGINT: ("SIGINT", 130), signal.SIGTERM: ("SIGTERM", 143)}

    def handler(signum, frame):
        if not stop.is_set():
            received["name"], received["code"] = codes[signum]
            stop.set()

    previous = {sig: signal.signal(sig, handler) for sig in codes}
    try:
        yield stop, lambda: Interrupted(received["name"], received["code"])
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)




def stdout_closed() -> int:
    """The reader of stdout has gone (``hapticfmu scenarios | head -1``): the rest of the
    output is discarded and the exit status is 0. The reader stopped reading by choice, which
    is no failure of ours: 1 would say "a bug" (EXIT_CODES), and 141 (what a C tool killed by
    SIGPIPE gives) would fail a ``set -o pipefail`` script over a ``| head``."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # what is still buffered goes nowhere
        os.close(devnull)
    return 0


def one_blas_thread() -> None:
    """One BLAS thread in this process and its children, unless the user chose a number:
    the loop's matrices are 2x2 to 40x40, where OpenBLAS's threads cost more than they
    save (a 6x6 expm took 7.9 ms with two threads on a busy 2-core machine, 39 us with one;
    `reproduce` 82 -> 55 s of CPU), and sweeps run in parallel over processes instead.
    The variable reaches the BLAS libraries loaded later (scipy brings its own) and the
    workers; threadpoolctl limits the one numpy has loaded already."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        return
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api="blas")


def release_instances() -> None:
    """Stop the sweeps' workers and free the FMU instances this process kept, with their
    extracted files (os._exit skips the interpreter's cleanup)."""
    sweep = sys.modules.get("orchestrator.studies.sweep")
    if sweep is not None:
        sweep.release_instances()
    pool = sys.modules.get("orchestrator.core.pool")
    if pool is not None:
        pool.close_pool()


def main() -> None:
    one_blas_thread()
    code = run_command(sys.argv[1:])
    release_instances()
    # pythonfmu 0.7.0's libraries sometimes corrupt the heap in their teardown at process exit:
    # an abort after all work is done ("corrupted double-linked list" in OpenBLAS's thread
    # teardown, 2-5 of 12 processes of 6-DOF runs; pythonfmu issue #228 reports the same).
    # Everything of ours is closed by now (results finalized, FMUs freed, recorder waited
    # for), so skip the teardown.
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        code = stdout_closed() if code == 0 else code
    with contextlib.suppress(OSError):
        sys.stderr.flush()
    os._exit(code)


# Options whose value may be left out, with the value they then take; the value that follows
# is theirs only if it looks like one (a scenario name after them stays the scenario).
def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _is_address(text: str) -> bool:
    from ..run_io.live_requests import looks_like_address

    return looks_like_address(text)


OPTIONAL_VALUES = {"--realtime": ("1", _is_number), "--live": ("127.0.0.1:8765", _is_address)}


def with_optional_values(args: list[str]) -> list[str]:
    """``args`` with each value-less optional-value option given its default value."""
    out = []
    for i, arg in enumerate(args):
        out.append(arg)
        if arg in OPTIONAL_VALUES:
            default, looks_like_value = OPTIONAL_VALUES[arg]
            following = args[i + 1] if i + 1 < len(args) else None
            if following is None or not looks_like_value(following):
                out.append(default)
    return out


def run_command(args: list[str]) -> int:
    """Run the command line; a usage error is one line on stderr (exit 2), as ours are."""
    root = command(args[0] if args else None)
    args = with_optional_values(args)
    try:
        result = root.main(args, prog_name="hapticfmu", standalone_mode=False)
        return result if isinstance(result, int) else 0
    except UsageError as exc:
        ctx = getattr(exc, "ctx", None)
        if type(exc).__name__ == "NoArgsIsHelpError":  # "hapticfmu" alone: its help
            out.print(ctx.get_help() if ctx else "", markup=False)
            return 0
        sub = next((a for a in args if a in getattr(root, "commands", {})), None)
        where = f"hapticfmu {sub}" if sub else "hapticfmu"
        message = exc.format_message()  # type: ignore[attr-defined]  # (click's UsageError)
        err.print(f"hapticfmu: error: {message} (see: {where} --help)",
                  markup=False)
        return int(getattr(exc, "exit_code", 2))
    except typer.Exit as exc:
        return int(exc.exit_code)
    except typer.Abort:
        err.print("hapticfmu: interrupted", markup=False)
        return 130
    except BrokenPipeError:
        return stdout_closed()
    except SystemExit as exc:
        # typer's own handling of a closed stdout: sys.exit(1) while handling the EPIPE
        context = exc.__context__
        if isinstance(context, OSError) and context.errno == errno.EPIPE:
            return stdout_closed()
        raise
