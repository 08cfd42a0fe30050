"""Live tuning: parameter changes applied between two steps, each recorded as an event.

The FMUs declare which parameters they take while running (FMI 2 ``variability="tunable"``:
the wall's K and B, the controller's Bc, the DOB's cut-off, and their per-axis versions). A
change asked for while point t_k is being resolved is applied after t_k is recorded and
before the step from t_k: the outputs at t_{k+1} are the first computed with the new value.
Each change goes to the run's log (and so to the file's ``/log`` channel) and to the
``hapticfmu.tuning`` metadata record.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from hapticfmu.results.tunables import Tunables, physical_range

from ..core.fmu import FmuInstance
from ..core.observers import LogMessage
from ..core.system import System, kind


def tunable_parameters(system: System) -> dict[str, float]:
    """Every tunable Real parameter, ``"component.parameter"`` -> its value at the start."""
    values = {}
    for name, comp in system.components.items():
        for var in comp.model_description.modelVariables:
            if var.causality == "parameter" and var.variability == "tunable" \
                    and kind(var) == "Real":
                values[f"{name}.{var.name}"] = float(comp.parameters.get(var.name, var.start))
    return values


def tunables(system: System, allow_active: bool = False) -> Tunables:
    """What live clients may change: the tunable parameters, their physical ranges (a
    stiffness or damping stays >= 0 unless ``allow_active``; the FMU's declared range always),
    and the parameters that are fixed while running."""
    values = tunable_parameters(system)
    ranges, fixed = {}, set()
    for name, comp in system.components.items():
        for var in comp.model_description.modelVariables:
            key = f"{name}.{var.name}"
            if key in values:
                ranges[key] = physical_range(
                    var.unit or "", float(var.min) if var.min is not None else None,
                    float(var.max) if var.max is not None else None, allow_active)
            elif var.causality == "parameter":
                fixed.add(key)
    return Tunables(values, ranges, frozenset(fixed))


class Source(Protocol):
    """Where requested changes come from (``orchestrator.run_io.live_requests.Requests``)."""

    def __bool__(self) -> bool: ...

    def take(self) -> dict[str, float]: ...


class Tuner:
    """Applies requested changes between steps. Lifecycle: ``pending``/``apply`` from the
    master's loop; ``events`` and ``metadata`` after the run.

    ``source`` gives the requests (None: none yet, e.g. before the live server runs);
    ``applied`` is told the values applied (the live server publishes them).
    """

    def __init__(self, system: System, source: Callable[[], Source | None],
                 applied: Callable[[dict[str, float]], None] | None = None,
                 allow_active: bool = False) -> None:
        """``allow_active``: a stiffness or damping may go below 0 (see ``tunables``)."""
        self.system = system
        self.tunables = tunables(system, allow_active)
        self.values = dict(self.tunables.values)
        self._source = source
        self._applied = applied
        self.events: list[tuple[int, str, float, float]] = []  # (time_ns, name, old, new)

    def pending(self) -> bool:
        source = self._source()
        return source is not None and bool(source)

    def apply(self, instances: dict[str, FmuInstance], time_ns: int,
              log: list[LogMessage]) -> None:
        """Apply what was asked; ``time_ns``: the first point computed with the new values."""
        source = self._source()
        if source is None:
            return
        applied = {}
        for name, value in source.take().items():
            problem = self._problem(name, value)
            component = name.partition(".")[0]
            if problem:
                log.append(LogMessage(component, 1, "tuning", f"refused {problem}", time_ns))
                continue
            instances[component].tune({name.partition(".")[2]: value})
            old, self.values[name] = self.values[name], value
            self.events.append((time_ns, name, old, value))
            applied[name] = value
            log.append(LogMessage(component, 0, "tuning",
                                  f"{name} = {value!r} (was {old!r}) from t = "
                                  f"{time_ns * 1e-9:.9g} s", time_ns))
        if applied and self._applied is not None:
            self._applied(applied)

    def _problem(self, name: str, value: float) -> str:
        return self.tunables.refusal(name, value)

    def metadata(self) -> dict[str, str]:
        """One entry per change: ``"1"`` -> ``"t=0.5 s wall.K 200 -> 2000"``."""
        return {str(i + 1): f"t={t * 1e-9:.9g} s {name} {old!r} -> {new!r}"
                for i, (t, name, old, new) in enumerate(self.events)}
