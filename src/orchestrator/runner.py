"""From a scenario reference to a finished run: the library entry points the CLI uses."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .core.changes import Changes
from .core.master import Observer, RunResult, simulate
from .core.scenario import Scenario, load_scenario, with_changes
from .core.system import System, build_system
from .exchange.ssp import load_ssp


def load(scenario: str | Path | None) -> Scenario:
    """A scenario from a TOML file, an SSP archive (``.ssp``) or a built-in name (``None``:
    the default scenario)."""
    if scenario is not None and str(scenario).endswith(".ssp") and Path(scenario).is_file():
        return load_ssp(Path(scenario))
    return load_scenario(scenario)


def prepare(
    scenario: str | Path | None,
    assignments: Sequence[str] = (),
    *,
    stop_time: float | None = None,
    master: str | None = None,
    fmi: int | None = None,
    changes: Changes | Sequence[Changes] = (),
) -> System:
    """A scenario loaded, changed and validated against its FMUs (built on demand).

    Parameters
    ----------
    scenario : str or Path or None
        A TOML file, an SSP archive, or a built-in name (see ``hapticfmu scenarios``); None
        is the default scenario, ``paper-proposed``.
    assignments : sequence of str
        The command line's ``--set`` strings, ``"COMPONENT.PARAMETER=VALUE"``.
    stop_time : float, optional
        Stop time [s], in place of the scenario's.
    master : {"gauss-seidel", "jacobi"}, optional
        Master algorithm, in place of the scenario's.
    fmi : {2, 3}, optional
        FMI version of the built-in FMUs, in place of the scenario's (``[experiment] fmi``).
    changes : Changes or sequence of Changes
        Typed changes (a study's), applied in order after ``assignments``: later values win,
        and an error names the origin of the value it is about.

    Returns
    -------
    System
        Ready for :func:`orchestrator.simulate`.
    """
    loaded = with_changes(load(scenario), Changes.from_assignments(
        list(assignments), stop_time=stop_time, master=master, fmi=fmi))
    for step in [changes] if isinstance(changes, Changes) else changes:
        loaded = with_changes(loaded, step)
    return build_system(loaded)


def run_system(system: System, observers: Sequence[Observer] = (), **stop) -> RunResult:
    return simulate(system, observers, **stop)
