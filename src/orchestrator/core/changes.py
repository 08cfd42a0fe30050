"""What a run changes in a scenario: the typed way studies and the command line configure runs.

The command line's ``--set COMPONENT.PARAMETER=VALUE`` strings are parsed into a
:class:`Changes` once (:meth:`Changes.from_assignments`); studies build one directly, with
values (``Waveform.SINE``, floats) rather than strings, and can replace a component's FMU (the
passivity study puts a prescribed motion in place of the plant). Errors about a changed value
name who asked for it (``origin``): ``--set`` for the user, the study's name otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from ..errors import ScenarioError

Value = bool | int | float


def parse_value(text: str) -> Value:
    """A --set value: true/false, an integer or a float."""
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    raise ValueError(f"'{text}' is not a number or true/false")


def split_target(target: str) -> tuple[str, str]:
    """("component", "parameter") of "component.parameter", or ValueError."""
    comp, dot, param = target.strip().partition(".")
    if not dot or not comp or not param:
        raise ValueError("expected COMPONENT.PARAMETER")
    return comp, param


@dataclass(frozen=True)
class Changes:
    """Changes to a scenario for one run.

    Parameters
    ----------
    parameters : mapping of str to bool, int or float
        ``"component.parameter"`` -> value. An ``IntEnum`` member (``Waveform.SINE``) is an int.
    replace : mapping of str to str
        ``component`` -> FMU (a built-in key such as ``"motion"``, or a path): the component's
        FMU replaced whole, its old parameters dropped (as a scenario file that names another
        ``fmu``); ``parameters`` then apply to the new one.
    stop_time : float, optional
        Stop time [s], in place of the scenario's.
    master : {"gauss-seidel", "jacobi"}, optional
        Master algorithm, in place of the scenario's.
    fmi : {2, 3}, optional
        FMI version of the built-in FMUs, in place of the scenario's.
    origin : str
        Who asks for the changes, named in errors (``"--set"``, or a study's name).
    """

    parameters: Mapping[str, Value] = field(default_factory=dict)
    replace: Mapping[str, str] = field(default_factory=dict)
    stop_time: float | None = None
    master: str | None = None
    fmi: int | None = None
    origin: str = "--set"

    @classmethod
    def from_assignments(cls, assignments: Sequence[str], *, origin: str = "--set",
                         **experiment) -> Changes:
        """The changes the command line's ``--set`` strings ask for (ScenarioError, naming the
        assignment, for one that is malformed). ``origin`` names the option they came from
        (``"--set-grid"`` for a sweep point's)."""
        values: dict[str, Value] = {}
        for assignment in assignments:
            target, sep, raw = assignment.partition("=")
            try:
                if not sep:
                    raise ValueError("expected COMPONENT.PARAMETER=VALUE")
                comp, param = split_target(target)
                values[f"{comp}.{param}"] = parse_value(raw)
            except ValueError as exc:
                message = "expected COMPONENT.PARAMETER=VALUE" if "COMPONENT" in str(exc) \
                    else str(exc)
                raise ScenarioError(f"{origin} {assignment}: {message}") from None
        return cls(parameters=values, origin=origin, **experiment)


# What a study is given: --set strings, typed changes, or a sequence of them (applied in order)
Base = Sequence[str] | Changes | Sequence[Changes]


def as_changes(base: Base) -> list[Changes]:
    """A study's base changes as typed changes, in order (``--set`` strings are parsed)."""
    if isinstance(base, Changes):
        return [base]
    items = list(base)
    typed = [item for item in items if isinstance(item, Changes)]
    texts = [item for item in items if isinstance(item, str)]
    if len(typed) == len(items):
        return typed
    if len(texts) == len(items):
        return [Changes.from_assignments(texts)]
    raise TypeError("expected --set strings or Changes, not a mixture")
