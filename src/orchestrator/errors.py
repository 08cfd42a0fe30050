"""The orchestrator's errors, under the one root ``hapticfmu.errors.HapticFmuError`` (defined
in hapticfmu, whose models ship inside FMUs); each leaf also subclasses a builtin and names
its culprit.

The CLI maps each leaf to a documented exit code (see ``EXIT_CODES``).
"""

from __future__ import annotations

from hapticfmu.errors import HapticFmuError

__all__ = ["EXIT_CODES", "BuildError", "DivergenceError", "FmuError", "HapticFmuError",
           "Interrupted", "ScenarioError", "did_you_mean", "outcome_of"]

class ScenarioError(HapticFmuError, ValueError):
    """The scenario (file, built-in name or --set override) is invalid."""

    exit_code = 2


class BuildError(HapticFmuError, RuntimeError):
    """An FMU could not be built."""

    exit_code = 3


class FmuError(HapticFmuError, RuntimeError):
    """An FMU failed to load, or a call into it returned an error status."""

    exit_code = 3


class DivergenceError(HapticFmuError, ArithmeticError):
    """A signal became non-finite or left its configured bound."""

    exit_code = 4


class Interrupted(HapticFmuError):
    """The run was stopped by a signal (SIGINT, SIGTERM) at the end of a step."""

    def __init__(self, signal_name: str, exit_code: int) -> None:
        super().__init__(f"interrupted by {signal_name}")
        self.signal_name = signal_name
        self.exit_code = exit_code


def outcome_of(exc: BaseException | None) -> str:
    """How a run ended, as recorded in the results: 'completed' or 'KIND: message'."""
    if exc is None:
        return "completed"
    if isinstance(exc, Interrupted):
        return f"interrupted: {exc.signal_name}"
    kind = {FmuError: "fmu-error", DivergenceError: "diverged", Interrupted: "interrupted",
            KeyboardInterrupt: "interrupted"}.get(type(exc), "error")
    return f"{kind}: {exc}" if str(exc) else kind


EXIT_CODES = {
    0: "success",
    1: "internal error (a bug: please report it with the traceback from --debug)",
    2: "invalid input: scenario, command-line value or results file",
    3: "an FMU failed to build, load or step",
    4: "the simulation diverged",
    5: "the results could not be written (disk full, I/O error): finalized up to there",
    130: "interrupted by SIGINT (Ctrl-C)",
    143: "interrupted by SIGTERM",
}


def did_you_mean(name: str, choices) -> str:
    """" (did you mean 'wall'?)" for the closest of ``choices`` to a misspelled ``name``."""
    import difflib

    by_lower = {str(c).lower(): str(c) for c in choices}
    close = difflib.get_close_matches(name.lower(), list(by_lower), n=1, cutoff=0.6)
    return f" (did you mean '{by_lower[close[0]]}'?)" if close else ""
