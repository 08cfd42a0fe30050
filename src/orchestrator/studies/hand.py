"""Measurements through the FMUs of a loop held by the human hand (hapticfmu.models.hand):
what the hand feels, v per intended force, by stepped sines on the intent."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hapticfmu.analysis import settling_time
from hapticfmu.models import Waveform

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role
from ..errors import ScenarioError
from ..runner import prepare
from .measure import loop_of, phasor


def measure_hand_admittance(scenario: str, omegas: Sequence[float], base: Base = (), *,
                            periods: int = 3, amplitude: float = 1.0) -> np.ndarray:
    """What the hand feels through the FMUs, by stepped sines of its intent.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario with a hand.
    omegas : sequence of float
        Frequencies [rad/s].
    base : sequence of str or Changes
        Changes to the scenario.
    periods : int
        Whole periods fitted, after the loop has settled.
    amplitude : float
        The intent's amplitude (F* [N] or x_d [m], by the hand's ``drive``).

    Returns
    -------
    ndarray of complex
        v / intent at each frequency.
    """
    base = as_changes(base)
    system = prepare(scenario, changes=base)
    roles = by_role(system, "measure_hand_admittance", (Role.HAND, Role.PLANT))
    hand, plant = roles[Role.HAND], roles[Role.PLANT]
    settle = settling_time(loop_of(system, "measure_hand_admittance"), 1e-8)
    if math.isinf(settle):
        raise ScenarioError(f"measure_hand_admittance: scenario '{scenario}': the loop with "
                            "the hand is not stable")
    result = []
    for omega in omegas:
        period = 2.0 * math.pi / omega
        stop = settle + periods * period
        sine = Changes({f"{hand}.waveform": Waveform.SINE, f"{hand}.amplitude": amplitude,
                        f"{hand}.omega": omega, f"{hand}.t0": 0.0},
                       origin="measure_hand_admittance")
        y, t = simulate_to_arrays(prepare(scenario, changes=[*base, sine], stop_time=stop))
        window = t >= stop - periods * period - 1e-12
        result.append(phasor(t[window], y[f"{plant}.v"][window], omega)
                      / phasor(t[window], y[f"{hand}.intent"][window], omega))
    return np.array(result)


def hand_port_energy_test(scenario: str, steps_per_period: int, base: Base = (), *,
                          cycles: int = 10, amplitude: float = 1.0) -> float:
    """The energy the hand delivers to the handle per cycle, through the FMUs.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario with a hand.
    steps_per_period : int
        The sine intent's period in steps (a whole number, so cycles are exact).
    base : sequence of str or Changes
        Changes to the scenario.
    cycles : int
        Whole periods summed, after the loop has settled.
    amplitude : float
        The intent's amplitude.

    Returns
    -------
    float
        Energy [J] per cycle: sum F_h_k (x_{k+1} - x_k) over the cycles, divided by them.
    """
    base = as_changes(base)
    system = prepare(scenario, changes=base)
    roles = by_role(system, "hand_port_energy_test", (Role.HAND, Role.PLANT))
    hand, plant = roles[Role.HAND], roles[Role.PLANT]
    h = system.experiment.step
    omega = 2.0 * math.pi / (steps_per_period * h)
    settle = settling_time(loop_of(system, "hand_port_energy_test"), 1e-9)
    if math.isinf(settle):
        raise ScenarioError(f"hand_port_energy_test: scenario '{scenario}': the loop with "
                            "the hand is not stable")
    n_steps = (math.ceil(settle / (steps_per_period * h)) + cycles) * steps_per_period
    sine = Changes({f"{hand}.waveform": Waveform.SINE, f"{hand}.amplitude": amplitude,
                    f"{hand}.omega": omega, f"{hand}.t0": 0.0}, origin="hand_port_energy_test")
    y, _ = simulate_to_arrays(prepare(scenario, changes=[*base, sine], stop_time=n_steps * h))
    span = cycles * steps_per_period
    x = y[f"{plant}.x_true"][-span - 1:]
    force = y[f"{hand}.F"][-span - 1:-1]
    return float(np.sum(force * np.diff(x))) / cycles
