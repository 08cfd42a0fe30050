"""From a scenario reference to a finished run: the library entry points the CLI uses."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .master import Observer, RunResult, simulate
from .scenario import load_scenario, with_experiment, with_overrides
from .system import System, build_system


def prepare(
    scenario: str | Path | None,
    assignments: Sequence[str] = (),
    *,
    stop_time: float | None = None,
    master: str | None = None,
) -> System:
    """Load, override and validate a scenario against its (built on demand) FMUs."""
    loaded = with_overrides(load_scenario(scenario), list(assignments))
    loaded = with_experiment(loaded, stop_time=stop_time, master=master)
    return build_system(loaded)


def run_system(system: System, observers: Sequence[Observer] = (), **stop) -> RunResult:
    return simulate(system, observers, **stop)
