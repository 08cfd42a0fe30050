"""Time-domain passivity through the FMUs: a wall past the Z-width behind the passivity
observer/controller (or energy bounding), and what it costs against the plain loop.

Each run is the scenario's 2 N step. What is read from it (``PassivityReading``):

- held: every sample finite and the handle within 10 mm (the plain loop past the Z-width
  leaves by kilometres);
- the observed energy's least value (``tdpa.E``, which the controller keeps >= 0);
- the true energy of the ports from the plant's own states: the work of the force held on the
  plant, W_n = -sum_k F_k (x_k+1 - x_k) with x the true position, for the actuator's force
  (``zoh.F``: everything the display does, the DOB's compensation included) and for the
  controller's output alone (``tdpa.F``);
- the transparency terms: J (Eq. 11 on the run: the velocity error against the wall's own
  Yv = s/(Bs + K) driven by the same force), the force error of the 2 N step (the mean of
  F + F_h over the last second, F the force the wall and controller command), and chatter,
  the RMS of that force's part above 50 Hz over the last half of the run (FFT, bins above
  50 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.transparency import index_time_domain

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role
from ..errors import DivergenceError
from ..runner import prepare

CHATTER_HZ = 50.0
HELD_M = 0.01  # the handle within this of the wall: held


@dataclass(frozen=True)
class PassivityReading:
    """One run's figures (see the module's docstring); energies [J], forces [N]."""

    K: float
    mode: int
    held: bool
    observed_min: float
    display_energy_min: float
    controller_energy_min: float
    display_energy_end: float
    J: float  # [m^2/s]
    force_error: float
    chatter: float


def port_work(force: np.ndarray, x: np.ndarray) -> np.ndarray:
    """W_n, n = 0..N-1: the work done on the port through t_n by a force held over each step,
    -sum_{k<n} F_k (x_k+1 - x_k)."""
    return np.concatenate(([0.0], -np.cumsum(force[:-1] * np.diff(x))))


def chatter(force: np.ndarray, step: float, cutoff_hz: float = CHATTER_HZ) -> float:
    """RMS of ``force``'s part above ``cutoff_hz`` (its DFT bins above it), over the samples."""
    spectrum = np.fft.rfft(force)
    hz = np.fft.rfftfreq(len(force), step)
    spectrum[hz <= cutoff_hz] = 0.0
    return float(np.sqrt(np.mean(np.fft.irfft(spectrum, len(force)) ** 2)))


def read(scenario: str, base: Base = (), *, stop_time: float = 5.0) -> PassivityReading:
    """Run the scenario (a loop with a passivity controller) and read it."""
    changes = as_changes(base)
    system = prepare(scenario, changes=changes, stop_time=stop_time)
    names = by_role(system, "the passivity study", (Role.PLANT, Role.WALL, Role.OPERATOR,
                                                  Role.ZOH, Role.PASSIVITY_CONTROL))
    values = system.parameter_values()
    wall, tdpa = names[Role.WALL], names[Role.PASSIVITY_CONTROL]
    try:
        y, t = simulate_to_arrays(system)
    except DivergenceError:  # the plain loop past the Z-width
        return PassivityReading(float(values[f"{wall}.K"]), int(values[f"{tdpa}.mode"]), False,
                                *(math.nan,) * 4, *(math.inf,) * 3)
    x = y[f"{names[Role.PLANT]}.x_true"]
    force, push = y[f"{tdpa}.F"], y[f"{names[Role.OPERATOR]}.F"]
    step = system.experiment.step
    held = bool(np.all(np.isfinite(x)) and np.max(np.abs(x)) < HELD_M)
    display = port_work(y[f"{names[Role.ZOH]}.F"], x)
    own = port_work(force, x)
    last = t >= t[-1] - 1.0
    wall_law = LoopParams(K=float(values[f"{wall}.K"]), B=float(values[f"{wall}.B"]), T=step)
    return PassivityReading(
        K=wall_law.K, mode=int(values[f"{tdpa}.mode"]), held=held,
        observed_min=float(np.min(y[f"{tdpa}.E"])),
        display_energy_min=float(np.min(display)), controller_energy_min=float(np.min(own)),
        display_energy_end=float(display[-1]),
        J=index_time_domain(wall_law, push, y[f"{names[Role.PLANT]}.v"]) if held else math.inf,
        force_error=float(np.mean(force[last] + push[last])),
        chatter=chatter(force[len(force) // 2:], step) if held else math.inf)


def price(scenario: str, walls: list[float], modes: tuple[int, ...] = (0, 1, 2),
          base: Base = (), stop_time: float = 5.0) -> list[PassivityReading]:
    """``read`` for each wall stiffness [N/m] and controller mode (0: off, the plain loop)."""
    system = prepare(scenario, changes=as_changes(base))
    tdpa = by_role(system, "the passivity study", (Role.PASSIVITY_CONTROL,))
    name = tdpa[Role.PASSIVITY_CONTROL]
    wall = by_role(system, "the passivity study", (Role.WALL,))[Role.WALL]
    return [read(scenario, [*as_changes(base), Changes({f"{wall}.K": K, f"{name}.mode": mode},
                                                       origin="the passivity study")],
                 stop_time=stop_time)
            for K in walls for mode in modes]
