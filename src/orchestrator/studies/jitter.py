"""The Z-width under jitter through the FMUs, beside the jump-linear analysis.

The loop is a multi-rate one (``paper-jitter``): the device and the ZOH/DAC on the base step
h, the wall, controller, DOB and operator on T = P h, the DAC taking a command every P fine
steps and applying it ``delay`` + j fine steps later, j drawn per command from the DAC's own
seeded law. For each of N seeds the largest stable K is found by bisection on the
co-simulated growth: the ratio of the handle velocity's peak-to-peak over the last half
second to that over the half second before (< 1: rings down), as the fractional-delay test
reads it. The N results are a distribution; the analysis
(:mod:`hapticfmu.analysis.jitter`) gives the mean-square and almost-sure boundaries and the
constant delay's at the law's mean and worst latency.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.bisection import narrow
from hapticfmu.analysis.jitter import JitterBoundaries, Latency, boundaries, two_point, uniform
from hapticfmu.models.latency import TWO_POINT

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role
from ..core.system import System
from ..errors import DivergenceError, ScenarioError
from ..runner import prepare
from .progress import each

SCENARIO = "paper-jitter"
ORIGIN = "the jitter study"
STOP_TIME = 3.0  # [s]: growth read over [2, 2.5) and [2.5, 3]
K_HIGH = 1e7  # [N/m]: stable beyond it, K_max is reported as inf


@dataclass(frozen=True)
class JitterLoop:
    """What the study reads from a scenario: the linear loop (T the wall's step), the DAC's
    latency law, and the components' names."""

    loop: LoopParams
    latency: Latency
    wall: str
    zoh: str
    plant: str


def jitter_loop(system: System) -> JitterLoop:
    """The loop and latency law of a prepared multi-rate scenario (see the module)."""
    names = by_role(system, ORIGIN, (Role.PLANT, Role.WALL, Role.ZOH),
                    (Role.CONTROLLER, Role.DOB))
    plant, wall, zoh = names[Role.PLANT], names[Role.WALL], names[Role.ZOH]
    values = {k: float(v) if v not in ("true", "false") else float(v == "true")
              for k, v in system.parameter_values().items()}
    _refuse_unmodelled(system, names, values)
    P = int(values[f"{zoh}.command_period"])
    wall_steps = system.components[wall].decimation
    if wall_steps != P or system.components[zoh].decimation != 1:
        raise ScenarioError(
            f"{ORIGIN}: {system.scenario.source}: the DAC must step on the base step and the "
            f"wall on {zoh}.command_period = {P} of them (the wall steps every {wall_steps})")
    controller = names.get(Role.CONTROLLER)
    Bc = values.get(f"{controller}.Bc", 0.0) if controller else 0.0
    loop = LoopParams(m=values[f"{plant}.m"], b=values[f"{plant}.b"], K=values[f"{wall}.K"],
                      B=values[f"{wall}.B"], Bc=Bc, T=P * system.experiment.step,
                      wall_bd=bool(values.get(f"{wall}.velocity_from_position", 0.0)))
    most, delay = int(values[f"{zoh}.jitter"]), int(values[f"{zoh}.delay"])
    try:
        if int(values[f"{zoh}.jitter_distribution"]) == TWO_POINT:
            latency = two_point(most, values[f"{zoh}.jitter_late"], P, delay)
        else:
            latency = uniform(most, P, delay)
    except ValueError as exc:
        raise ScenarioError(f"{ORIGIN}: {zoh}: {exc}") from None
    return JitterLoop(loop, latency, wall, zoh, plant)


def _refuse_unmodelled(system: System, names: dict[Role, str],
                       values: dict[str, float]) -> None:
    """A ScenarioError for what the jump-linear loop leaves out: an active DOB, a velocity
    filter, a controller reading velocity otherwise than the wall or with a spring Kc, a
    quantizing, saturating or slower DAC, a unilateral wall, friction, an encoder."""
    wall, controller, dob = names[Role.WALL], names.get(Role.CONTROLLER), names.get(Role.DOB)
    zoh = names[Role.ZOH]
    unmodelled = [f"{dob}.enabled"] if dob and values.get(f"{dob}.enabled", 0.0) else []
    unmodelled += [f"{c}.velocity_cutoff" for c in (wall, controller)
                   if c and values.get(f"{c}.velocity_cutoff", 0.0) > 0.0]
    if controller and values.get(f"{controller}.velocity_from_position", 0.0) != values.get(
            f"{wall}.velocity_from_position", 0.0):
        unmodelled.append(f"{controller}.velocity_from_position")
    unmodelled += [name for name in (f"{zoh}.bits", f"{zoh}.limit", f"{zoh}.Ts",
                                     f"{controller}.Kc", f"{wall}.unilateral",
                                     f"{names[Role.PLANT]}.f_coulomb",
                                     f"{names[Role.PLANT]}.resolution") if values.get(name)]
    if unmodelled:
        raise ScenarioError(f"{ORIGIN}: {system.scenario.source}: the jump-linear analysis "
                            f"does not model {', '.join(unmodelled)}")


def fine_steps(system: System, option: str, samples: float) -> int:
    """``samples`` of T [a fraction of a sample] in the DAC's fine steps; a ScenarioError
    naming ``option`` unless that is a whole number of them, at least 0."""
    zoh = by_role(system, ORIGIN, (Role.ZOH,))[Role.ZOH]
    P = int(system.parameter_values()[f"{zoh}.command_period"])
    steps = round(samples * P)
    if samples < 0.0 or abs(steps - samples * P) > 1e-9 * max(1.0, samples * P):
        raise ScenarioError(f"{option} {samples:g}: not a whole number of the DAC's fine "
                            f"steps ({P} a sample in {system.scenario.source})")
    return steps


def law_changes(scenario: str, base: Base, *, most: float | None = None,
                delay: float | None = None, law: int | None = None,
                late: float | None = None) -> Changes:
    """The DAC's jitter parameters for a law given in samples of T (``most``, ``delay``;
    None: the scenario's), as changes to ``scenario``."""
    system = prepare(scenario, changes=as_changes(base))
    zoh = by_role(system, ORIGIN, (Role.ZOH,))[Role.ZOH]
    values: dict[str, float | int] = {}
    if most is not None:
        values[f"{zoh}.jitter"] = fine_steps(system, "--max", most)
    if delay is not None:
        values[f"{zoh}.delay"] = fine_steps(system, "--delay", delay)
    if law is not None:
        values[f"{zoh}.jitter_distribution"] = law
    if late is not None:
        values[f"{zoh}.jitter_late"] = late
    return Changes(values, origin=ORIGIN)


def growth(system: System, plant: str) -> float:
    """The co-simulated growth of ``system`` (run to 3 s): inf if it diverged."""
    try:
        y, t = simulate_to_arrays(system)
    except DivergenceError:
        return math.inf
    v = y[f"{plant}.v"]
    return float(np.ptp(v[t >= 2.5]) / np.ptp(v[(t >= 2.0) & (t < 2.5)]))


def cosimulated_boundary(grows: Callable[[float], float], bracket: tuple[float, float],
                         rtol: float) -> float:
    """The largest K [N/m] whose growth is below 1, by bisection within ``bracket`` (widened
    by 10 % at a time until it holds the change; inf if still stable past ``K_HIGH``)."""
    low, high = bracket
    while grows(low) >= 1.0:
        low *= 0.9
    while grows(high) < 1.0:
        high *= 1.1
        if high > K_HIGH:
            return math.inf
    low, high = narrow(lambda K: grows(K) < 1.0, low, high, rtol=rtol)
    return 0.5 * (low + high)


@dataclass(frozen=True)
class JitterZwidth:
    """The co-simulated K_max [N/m] of each seed, and the analysis' boundaries."""

    loop: JitterLoop
    seeds: tuple[int, ...]
    K_max: tuple[float, ...]
    analysis: JitterBoundaries
    rtol: float
    runs: int  # the Lyapunov products (and the seeds, when co-simulated)


def jitter_zwidth(scenario: str = SCENARIO, base: Base = (), *, runs: int = 8, seed: int = 1,
                  rtol: float = 1e-4, cosimulate: bool = True) -> JitterZwidth:
    """K_max at the scenario's latency law for seeds ``seed``, ..., ``seed + runs - 1``
    (the DAC's ``jitter_seed``), each to ``rtol``; the analysis over as many products of
    20000 samples. ``cosimulate`` False: the analysis alone."""
    changes = as_changes(base)
    system = prepare(scenario, changes=changes, stop_time=STOP_TIME)
    found = jitter_loop(system)
    analysis = boundaries(found.loop, found.latency, runs=runs, seed=seed)
    seeds = tuple(range(seed, seed + runs)) if cosimulate else ()
    centre = analysis.almost_sure if math.isfinite(analysis.almost_sure) else analysis.at_mean
    bracket = (0.97 * centre, 1.03 * centre)
    K_max = []
    for s in each("the Z-width under jitter: seeds co-simulated", seeds):
        def grows(K: float, s: int = s) -> float:
            run = Changes({f"{found.wall}.K": K, f"{found.zoh}.jitter_seed": s},
                          origin=ORIGIN)
            return growth(prepare(scenario, changes=[*changes, run], stop_time=STOP_TIME),
                          found.plant)

        K_max.append(cosimulated_boundary(grows, bracket, rtol))
    return JitterZwidth(found, seeds, tuple(K_max), analysis, rtol, runs)
