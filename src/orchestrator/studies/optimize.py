"""J as a function of one parameter, from theory and through the FMUs, and its minimizers.

With the default low-pass weight the co-simulated index is Eq. 11 on the input
F_h = (1/tau) exp(-t/tau), the impulse response of w1 = 1/(tau s + 1), tau = 1/(2 pi f_c): on
that input Eq. 11 and Eq. 12 measure the same thing (Parseval), so those two columns
("J Eq.11 co-sim", "J Eq.12 on that input") are on one scale and agree. With a band weight the
co-simulated column is Eq. 12 over the band of the error's transfer function measured from a
one-sample pulse through the FMUs, and its twin the same integral of the exact discrete
Yv - Yt. The Eq. 12 columns integrate |w1 (Yv - Yt)|^2 over frequency with the continuous Yv:
another scale (compare a column's values, not columns), and the dB mismatch is in dB^2. The
plant's constant load is removed for these runs: it is a disturbance, not part of F_h -> v.

How deep a minimum is (``Depth``): J_min / J at the range's low end, and the basin, the
interval around the minimum where J stays within 10 % of J_min, from the computed points
linearly interpolated (to within the grid's step).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from hapticfmu.analysis import index_frequency_domain, index_parseval, settling_time
from hapticfmu.analysis.loop import LoopParams
from hapticfmu.analysis.position_ise import position_ise
from hapticfmu.analysis.transparency import (
    band_index_discrete,
    band_index_measured,
    db_mismatch,
    index_time_domain,
    position_error,
)
from hapticfmu.analysis.weight import Weight

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, component
from ..errors import ScenarioError
from ..runner import prepare
from .measure import exponential_response, loop_params
from .progress import each

BASIN_RISE = 0.10  # the basin: where J <= (1 + BASIN_RISE) J_min
DB_POINTS = 2000  # frequencies of the dB mismatch's grid
ISE_TOLERANCE = 1e-5  # of the range: the position ISE's minimizer (Brent's xatol)


@dataclass(frozen=True)
class Depth:
    """How deep a minimum is (see the module's docstring)."""

    ratio: float  # J_min / J(range's low end); 0 where J is infinite there
    basin: tuple[float, float]  # where J <= 1.1 J_min, around the minimum
    open_ends: tuple[bool, bool]  # the basin reaches the range's low / high end


@dataclass
class IndexCurves:
    rows: list[dict[str, float]] = field(default_factory=list)
    minima: dict[str, tuple[float, float]] = field(default_factory=dict)  # label -> (x, J)
    notes: dict[str, str] = field(default_factory=dict)  # label -> what qualifies the minimum
    depths: dict[str, Depth] = field(default_factory=dict)  # label -> how deep


def without_load(scenario: str, base: Base = ()) -> list[Changes]:
    """``base`` with the plant's constant load removed (the plant found by role)."""
    base = as_changes(base)
    plant = component(prepare(scenario, changes=base), Role.PLANT, "the index J")
    return [*base, Changes({f"{plant}.load": 0.0}, origin="the index J")]


def cosim_index(scenario: str, base: Base, reading: str,
                weight: Weight) -> tuple[float, float]:
    """(J through the FMUs, J of the exact loop on the same input) for one parameter set:
    Eq. 11 and Eq. 12 for a low-pass weight, the band's Eq. 12 for a band weight."""
    runs = without_load(scenario, base)
    p = loop_params(scenario, runs)
    if weight.kind == "band":  # a one-sample pulse of unit area (F_h[1] = e^-50 F_h[0])
        stop = min(settling_time(p, 1e-9), 60.0)
        force, v_h = exponential_response(scenario, p.T / 50.0, 1.0 / p.T, stop, runs)
        return (band_index_measured(p, force, v_h, weight, reading),
                band_index_discrete(p, weight, reading))
    tau = 1.0 / (2.0 * math.pi * weight.high_hz)
    stop = min(settling_time(p, 1e-6) + 10 * tau, 60.0)
    force, v_h = exponential_response(scenario, tau, 1.0 / tau, stop, runs)
    return index_time_domain(p, force, v_h, reading), index_parseval(p, 1.0 / tau, tau, reading)


def step_amplitude(scenario: str, base: Base = ()) -> float:
    """The operator's step [N] (its ``amplitude``)."""
    system = prepare(scenario, changes=as_changes(base))
    operator = component(system, Role.OPERATOR, "the position ISE")
    return float(system.parameter_values()[f"{operator}.amplitude"])


def cosim_ise(scenario: str, base: Base, reading: str = "wall") -> float:
    """The position ISE of the operator's step through the FMUs, the load removed, over the
    scenario's run, against the wall's own response to the recorded force."""
    runs = without_load(scenario, base)
    system = prepare(scenario, changes=runs)
    plant = component(system, Role.PLANT, "the position ISE")
    operator = component(system, Role.OPERATOR, "the position ISE")
    y, _ = simulate_to_arrays(system)
    return position_error(loop_params(scenario, runs), y[f"{operator}.F"], y[f"{plant}.x"],
                          reading)


def index_curves(scenario: str, param: str, span: tuple[float, float], *, points: int = 11,
                 reading: str = "wall", weight: Weight | None = None, cosim: bool = True,
                 db_band: tuple[float, float] = (1.0, 100.0), db_spacing: str = "log",
                 base: Base = ()) -> IndexCurves:
    """J as a function of one parameter, from theory and through the FMUs, and its minimizers.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario file or built-in name.
    param : str
        The parameter, ``"component.parameter"`` (e.g. the controller's Bc).
    span : (float, float)
        Its range.
    points : int
        Values across the range, ends included.
    reading : {"wall", "paper"}
        Which Yv (``hapticfmu.analysis.virtual_admittance``).
    weight : Weight, optional
        w1 (``hapticfmu.analysis.weight.Weight``); default the 60 Hz low-pass.
    cosim : bool
        Also measure J through the FMUs (see the module's docstring).
    db_band : (float, float)
        The band of the dB mismatch [rad/s] (``DB_POINTS`` frequencies).
    db_spacing : {"log", "linear"}
        How the dB mismatch's frequencies are spaced.
    base : sequence of str or Changes
        Changes to the scenario.

    Returns
    -------
    IndexCurves
        A row per value (Eq. 12 continuous and sampled-data, the dB mismatch, the position
        ISE of the operator's step, exact sampled and continuous; Eq. 11 co-simulated and
        Eq. 12 on its input, the ISE co-simulated), each curve's minimizer found by scipy
        (value, J), what qualifies it and how deep it is.
    """
    curves = IndexCurves()
    base = as_changes(base)
    w1 = weight or Weight()
    _refuse_what_eq10_does_not_model(scenario, loop_params(scenario, base))

    def at(value: float) -> list[Changes]:
        return [*base, Changes({param: float(value)}, origin=f"optimize {param}")]

    theories = {**_theories(scenario, at, reading, w1, (db_band, db_spacing)),
                **_ise_theories(scenario, base, at, reading)}
    objectives = {**theories, **(_cosim_objectives(scenario, at, reading, w1) if cosim else {})}
    for value in each(f"J({param}): points", np.linspace(span[0], span[1], points)):
        row = {"value": float(value)}
        for column, objective in theories.values():
            row[column] = objective(value)
        if cosim:
            row["J Eq.11 co-sim"], row["J Eq.12 on that input"] = cosim_index(
                scenario, at(value), reading, w1)
            row["ISE co-sim"] = objectives["position ISE (co-simulation)"][1](value)
        curves.rows.append(row)
    for label, (column, objective) in objectives.items():
        curve = [(row["value"], row[column]) for row in curves.rows]
        fine = ISE_TOLERANCE if column.startswith("ISE") else None
        curves.minima[label], curves.notes[label] = _minimum(objective, span, curve, fine)
        curves.depths[label] = depth(curve, curves.minima[label])
    return curves


def _refuse_what_eq10_does_not_model(scenario: str, loop: LoopParams) -> None:
    if loop.hand is not None:
        raise ScenarioError(f"optimize: scenario '{scenario}' has a human hand: these readings "
                            "of J are for a force source on the handle; J as the hand feels it "
                            "is hapticfmu.analysis.hand.hand_index (and a sweep's J column)")
    if loop.coupling is not None:
        raise ScenarioError(f"optimize: scenario '{scenario}' has a virtual coupling, which "
                            "Eq. 10 does not model; a sweep's J column is Eq. 12 on the exact "
                            "loop behind it (hapticfmu sweep --set-grid controller.Bc=0:10:11)")


def _theories(scenario: str, at: Callable[[float], list[Changes]], reading: str, w1: Weight,
              db_grid: tuple[tuple[float, float], str]
              ) -> dict[str, tuple[str, Callable[[float], float]]]:
    """The theory's objectives of one parameter's value: label -> (column, J(value));
    ``db_grid`` is the dB mismatch's band [rad/s] and spacing."""
    db_band, db_spacing = db_grid

    def theory(value: float, model: str) -> float:
        return index_frequency_domain(loop_params(scenario, at(value)), reading=reading,
                                      weight=w1, model=model)

    def mismatch(value: float) -> float:
        return db_mismatch(loop_params(scenario, at(value)), db_band, points=DB_POINTS,
                           reading=reading, spacing=db_spacing)

    return {"Eq. 12 (continuous Yt)": ("J Eq.12 continuous", lambda v: theory(v, "continuous")),
            "Eq. 12 (sampled-data Yt)": ("J Eq.12 sampled", lambda v: theory(v, "sampled")),
            "dB mismatch": ("dB mismatch", mismatch)}


def _cosim_objectives(scenario: str, at: Callable[[float], list[Changes]], reading: str,
                      w1: Weight) -> dict[str, tuple[str, Callable[[float], float]]]:
    """The co-simulated objectives: label -> (column, J(value))."""
    return {"Eq. 11 (co-simulation)": ("J Eq.11 co-sim",
                                       lambda v: cosim_index(scenario, at(v), reading, w1)[0]),
            "position ISE (co-simulation)": ("ISE co-sim",
                                             lambda v: cosim_ise(scenario, at(v), reading))}


def _ise_theories(scenario: str, base: list[Changes], at: Callable[[float], list[Changes]],
                  reading: str) -> dict[str, tuple[str, Callable[[float], float]]]:
    """The position ISE of the operator's step, exact sampled and Eq. 10: label -> (column,
    ISE(value))."""
    push = step_amplitude(scenario, base)

    def ise(value: float, model: str) -> float:
        return position_ise(loop_params(scenario, at(value)), push, model, reading)

    return {"position ISE (sampled, exact)": ("ISE sampled", lambda v: ise(v, "sampled")),
            "position ISE (continuous)": ("ISE continuous", lambda v: ise(v, "continuous"))}


def depth(curve: list[tuple[float, float]], minimum: tuple[float, float],
          rise: float = BASIN_RISE) -> Depth:
    """How deep ``minimum`` (x, J) is on ``curve``, its computed points (x, J) in order of x.

    Parameters
    ----------
    curve : list of (float, float)
        The points, the range's low end first.
    minimum : (float, float)
        The minimizer and its J.
    rise : float
        The basin is where J <= (1 + rise) J_min.

    Returns
    -------
    Depth
        J_min over J at the curve's first point, and the basin around the minimum, its edges
        linearly interpolated between the points either side of the crossing.
    """
    x_min, j_min = minimum
    points = sorted({*curve, (x_min, j_min)})
    xs = np.array([x for x, _ in points])
    js = np.array([j for _, j in points])
    level = (1.0 + rise) * j_min
    i = int(np.flatnonzero(xs == x_min)[0])

    def edge(step: int) -> tuple[float, bool]:
        k = i
        while 0 <= k + step < len(xs):
            nxt = k + step
            if not js[nxt] <= level:  # a rise past the level (or an infinite J)
                if not math.isfinite(js[nxt]):
                    return float(xs[k]), False
                f = (level - js[k]) / (js[nxt] - js[k])
                return float(xs[k] + f * (xs[nxt] - xs[k])), False
            k = nxt
        return float(xs[k]), True

    (low, low_open), (high, high_open) = edge(-1), edge(+1)
    first = js[0]
    ratio = j_min / first if math.isfinite(first) and first != 0.0 else 0.0
    return Depth(float(ratio), (low, high), (low_open, high_open))


def _minimum(objective, span: tuple[float, float], curve: list[tuple[float, float]],
             relative_tolerance: float | None = None) -> tuple[tuple[float, float], str]:
    """(value, J) where ``objective`` is least over ``span``, and what qualifies it: a
    minimum at an end of the range is that end (J still falls there), and a curve that
    hardly varies over its computed points ``curve`` (value, J) has a minimum that means
    little."""
    tolerance = (relative_tolerance or 1e-3) * (span[1] - span[0])
    best = minimize_scalar(objective, bounds=span, method="bounded",
                           options={"xatol": tolerance})
    x, j = float(best.x), float(best.fun)
    ends = dict(curve)
    for end in span:
        if abs(x - end) <= 2 * tolerance:
            x = float(end)
            j = float(ends[end]) if end in ends else float(objective(end))
    notes = []
    if x in span:
        notes.append("the end of the range: no interior minimum")
    finite = [j_ for _, j_ in curve if np.isfinite(j_)]
    if len(finite) >= 2 and max(finite) - min(finite) < 0.01 * abs(min(finite)):
        spread = 100.0 * (max(finite) - min(finite)) / abs(min(finite))
        notes.append(f"a flat curve: J varies by {spread:.2g} % over the range")
    return (x, j), "; ".join(notes)
