"""One point of a sweep: its co-simulation through the FMUs and its metrics.

The metrics read the loop's components by role (orchestrator.core.roles): the plant's position and
velocity, the wall's force and the operator's, on the x axis of a 6-DOF loop. Where the loop
is the paper's linear 1-DOF loop, the point's parameters are also analysed
(``analyse_point``: its peak admittance and J).
"""

from __future__ import annotations

import functools
import math
import re
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.changes import Changes, parse_value
from ..core.master import StopRequest
from ..core.pool import process_pool
from ..core.roles import Role, by_role, force_source, is_six_dof, role_parameters
from ..errors import DivergenceError, FmuError, ScenarioError
from ..run_io.verdict import StabilityWatch
from .analysable import LOOP, LOOP_OPTIONAL, analysis_refusal

METRICS = ("stable", "force_error_N", "overshoot", "peak_admittance", "J")
# The module of the points' analysis (what a worker that analyses its points must import): not
# the package, which imports lazily and which every run's verdict loads.
ANALYSIS_MODULE = "hapticfmu.analysis.transparency"
_NEEDED = (Role.PLANT, Role.WALL)  # and the force source (operator or hand): what metrics read


@dataclass(frozen=True)
class Point:
    assignments: tuple[str, ...]  # "comp.param=value", the grid's coordinates

    def values(self) -> dict[str, float]:
        return {a.partition("=")[0]: float(parse_value(a.partition("=")[2]))
                for a in self.assignments}


@dataclass
class PointResult:
    point: Point
    metrics: dict[str, float] = field(default_factory=dict)
    error: str = ""
    # What the point's linear analysis reads: (parameters by role, step, master algorithm)
    loop: tuple[dict[str, str], float, str] | None = None
    error_code: int = 0  # the CLI's exit code for ``error`` (2 invalid point, 3 FMU failure)
    unsettled: bool = False  # x still moving at the end: its overshoot is read from no rest


@dataclass(frozen=True)
class SweepControl:
    """How a sweep reports and stops: ``on_done`` sees each finished point; when ``stop`` is
    set the sweep ends, raising ``stopped()``."""

    on_done: Callable[[PointResult], None] | None = None
    stop: StopRequest = field(default_factory=threading.Event)
    stopped: Callable[[], BaseException] = KeyboardInterrupt

    def done(self, result: PointResult) -> None:
        if self.on_done:
            self.on_done(result)


@dataclass(frozen=True)
class SweepJob:
    """What every point of a sweep runs: one scenario and its changes, the point's values on
    top. Called with a point, it runs it (in whichever process holds it: picklable).

    Parameters
    ----------
    scenario : str
        A scenario file or built-in name.
    base : tuple of str
        ``--set`` assignments under the grid's.
    stop_time : float, optional
        Stop time [s] of every point.
    mcap_dir : str, optional
        Record each point there too, as ``point_file_name(point)``.
    from_state : str, optional
        A state file (``hapticfmu run --save-state``): every point continues that saved run
        to the stop time instead of running its transient again; ``base`` and the grid may
        then set tunable parameters only, and the metrics are of the points after the save.
    """

    scenario: str
    base: tuple[str, ...] = ()
    stop_time: float | None = None
    mcap_dir: str | None = None
    from_state: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "base", tuple(self.base))
        for name in ("mcap_dir", "from_state"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, str(getattr(self, name)))

    def system(self, point: Point):
        """The point's system, and how it continues the saved run (None: from the start)."""
        from ..runner import prepare

        if self.from_state is None:
            grid = Changes.from_assignments(point.assignments, origin="--set-grid")
            return prepare(self.scenario, self.base, stop_time=self.stop_time,
                           changes=grid), None
        from ..run_io.run_state import continued

        return continued(_saved(self.from_state), self.scenario,
                         [*self.base, *point.assignments], stop_time=self.stop_time,
                         origin="--set-grid")

    def __call__(self, point: Point, analyse: bool | None = True,
                 stop: StopRequest | None = None,
                 stop_reason: Callable[[], BaseException] | None = None) -> PointResult:
        """One co-simulation and its metrics. ``analyse=False`` leaves the linear analysis's
        metrics to ``analyse_point`` (python-control is not imported); None computes them if
        this process has imported the analysis already. ``stop``: as in
        ``orchestrator.simulate`` (the point's run raises ``stop_reason()``)."""
        from ..core.master import ArrayRecorder, simulate

        result = PointResult(point)
        try:
            system, resume = self.system(point)
            x_name, v_name, wall_name, operator_name = metric_signals(system)
            analysable = analysis_refusal(system) is None
        except ScenarioError as exc:
            result.error, result.error_code = str(exc), exc.exit_code
            return result
        rec, watch = ArrayRecorder(), StabilityWatch()
        observers: list = [rec, watch]
        if self.mcap_dir is not None:
            from ..run_io.recorder import McapRecorder

            observers.append(McapRecorder(Path(self.mcap_dir) / point_file_name(point)))
        try:
            simulate(system, observers, pool=process_pool(), stop=stop,
                     stop_reason=stop_reason, resume=resume)
            diverged = False
        except DivergenceError:
            diverged = True
        except FmuError as exc:  # this point's: the sweep goes on
            result.error, result.error_code = str(exc), exc.exit_code
            return result
        y = rec.arrays()
        x = y[x_name]
        metrics = result.metrics
        verdict = watch.verdict("diverged" if diverged else "completed")
        metrics["stable"] = (1.0 if verdict == "stable" else 0.0 if verdict.startswith(
            "unstable") else math.nan)
        metrics["force_error_N"] = metrics["overshoot"] = math.nan
        if not diverged:
            metrics["force_error_N"] = float(y[wall_name][-1] + y[operator_name][-1])
            if x[-1]:
                metrics["overshoot"] = float((x.max() - x[-1]) / x[-1])
                result.unsettled = not settled(x)
        if not analysable:  # a loop the linear analysis does not model: a 6-DOF one, ...
            metrics["peak_admittance"] = metrics["J"] = math.nan
            return result
        exp = system.experiment
        components = by_role(system, "sweep", LOOP, LOOP_OPTIONAL)
        result.loop = (role_parameters(system, components), exp.step, exp.master)
        if analyse or (analyse is None and ANALYSIS_MODULE in sys.modules):
            analyse_point(result)
        return result


def settled(x) -> bool:
    """Whether x stayed within 2 % of its final value over the run's last fifth (else an
    overshoot read against that value means little: the run was too short to settle)."""
    tail = x[len(x) - max(len(x) // 5, 1):]
    return bool(abs(tail - x[-1]).max() <= 0.02 * abs(x[-1]))


def _saved(path: str):
    """The state file, read once per version of it in this process."""
    from ..run_io.run_state import read
    from ..supply.archive import file_version

    try:
        version = file_version(Path(path))
    except OSError:
        return read(path)  # which names the problem
    return _read_saved(*version)


@functools.lru_cache(maxsize=4)
def _read_saved(path: str, *version: int):
    from ..run_io.run_state import read

    return read(path)


def metric_signals(system) -> tuple[str, str, str, str]:
    """The plant's x and v, the wall's and the operator's F (their x axis in a 6-DOF loop),
    whatever the components are called; a ScenarioError naming a role the system lacks."""
    components = by_role(system, "sweep", _NEEDED)
    axis = "_x" if is_six_dof(system, components[Role.PLANT]) else ""
    plant, wall = (components[r] for r in _NEEDED)
    operator = force_source(system, "sweep")
    return f"{plant}.x{axis}", f"{plant}.v{axis}", f"{wall}.F{axis}", f"{operator}.F{axis}"


def analyse_point(result: PointResult) -> None:
    """peak_admittance and J of the point's sampled-data loop (NaN where the linear analysis
    does not model the point)."""
    if result.loop is None or "J" in result.metrics:
        return  # a scenario error, or analysed already (a Dask worker's): nothing to import
    from hapticfmu.analysis import LoopParams, index_frequency_domain, sampled_data_admittance

    parameters, step, master = result.loop
    metrics = result.metrics
    try:
        loop = LoopParams.from_parameters(parameters, step, master)
        w = np.geomspace(0.1, math.pi / loop.T, 4000)
        metrics["peak_admittance"] = float(np.abs(sampled_data_admittance(loop, w)).max())
        if loop.hand is not None:  # what the hand feels: Eq. 12 through its own dynamics
            from hapticfmu.analysis.hand import hand_index

            metrics["J"] = hand_index(loop)
        else:  # Eq. 10 has no coupling: behind one, the exact loop's
            metrics["J"] = index_frequency_domain(
                loop, model="sampled" if loop.coupling is not None else "continuous")
    except (NotImplementedError, ValueError):
        metrics["peak_admittance"] = metrics["J"] = math.nan


def point_file_name(point: Point) -> str:
    """``wall.K=200.0, controller.Bc=3.0`` -> ``wall.K_200.0-controller.Bc_3.0.mcap``."""
    name = "-".join(a.replace("=", "_") for a in point.assignments)
    return re.sub(r"[^A-Za-z0-9._+-]", "_", name) + ".mcap"


