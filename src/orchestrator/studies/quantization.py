"""Hunting at a quantized wall: Abbott & Okamura's bound K <= min(2b/T, 2 f_c/Delta) shown
through the FMUs.

A wall spring on an encoder's counts can only push with K n Delta. A constant push between
two counts, K (n + 1/2) Delta, leaves a force error of K Delta / 2 at either count: Coulomb
friction holds the handle there only if f_c >= K Delta / 2. Past the bound the handle never
rests; it hunts across the count boundary for as long as the push lasts (a limit cycle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hapticfmu.analysis.quantization import abbott_okamura_bound, hunting_push

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role, role_parameters
from ..runner import prepare


@dataclass(frozen=True)
class Hunting:
    K: float
    bound: float  # Abbott & Okamura's [N/m]
    push: float  # the operator's force [N], between two counts
    moving_fraction: float  # of the last second's samples with v != 0
    peak_to_peak: float  # of the true position over the last second [m]

    @property
    def rests(self) -> bool:
        return self.moving_fraction == 0.0


def hunting_test(scenario: str, K: float, base: Base = (), *, counts: int = 10,
                 stop_time: float = 4.0) -> Hunting:
    """Push the handle into the wall between two counts and watch whether it comes to rest.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario; its plant's ``f_coulomb`` and ``resolution`` (set them in ``base``)
        are the friction and the encoder.
    K : float
        Wall stiffness [N/m]; the wall's damping is set to 0 (the bound is for a spring).
    base : sequence of str or Changes
        Changes to the scenario.
    counts : int
        The push sits between ``counts`` and ``counts + 1`` counts of the spring.
    stop_time : float
        Length of the run [s]; the last second is watched.

    Returns
    -------
    Hunting
    """
    base = as_changes(base)
    system = prepare(scenario, changes=base)
    roles = by_role(system, "hunting_test", (Role.OPERATOR, Role.PLANT, Role.WALL))
    operator, plant, wall = roles[Role.OPERATOR], roles[Role.PLANT], roles[Role.WALL]
    values = role_parameters(system, roles)
    resolution = float(values.get("plant.resolution", 0.0))
    bound = abbott_okamura_bound(float(values["plant.b"]), system.experiment.step,
                                 float(values.get("plant.f_coulomb", 0.0)), resolution)
    # The push on the wall's spring: what the operator adds to the plant's constant load.
    push = hunting_push(K, resolution, counts)
    force = push - float(values.get("plant.load", 0.0))
    run = Changes({f"{wall}.K": K, f"{wall}.B": 0.0, f"{operator}.waveform": 0,
                   f"{operator}.amplitude": force, f"{operator}.t0": 0.0},
                  origin="hunting_test")
    y, t = simulate_to_arrays(prepare(scenario, changes=[*base, run], stop_time=stop_time))
    tail = t >= stop_time - 1.0
    v = y[f"{plant}.v"][tail]
    x = y[f"{plant}.x_true"][tail]
    return Hunting(K=K, bound=bound, push=push,
                   moving_fraction=float(np.count_nonzero(v) / v.size),
                   peak_to_peak=float(np.ptp(x)))
