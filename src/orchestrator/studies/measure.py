"""Measurements through the real FMUs that the analysis package predicts.

Stepped sines give the empirical admittance F_h -> v of the co-simulated loop, one frequency a
run: the operator FMU applies F_h = A sin(omega t); after the loop's slowest mode has decayed
(hapticfmu.analysis.settling_time) the last whole periods of F_h and v are fitted by least
squares with sin, cos and a constant (which absorbs the constant load's offset). Stepped sines
rather than a chirp: each frequency is then measured in steady state, with no leakage, so the
comparison with the exact sampled-data Yt is limited by nothing but float round-off.

Every function finds the loop's components by role (:mod:`orchestrator.core.roles`), so a scenario
may name them as it likes; one that lacks a role the measurement needs is refused in one line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hapticfmu.analysis import LoopParams, settling_time
from hapticfmu.models import Waveform

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role, force_source, is_six_dof, role_parameters
from ..core.system import System
from ..errors import ScenarioError
from ..runner import prepare
from .analysable import LOOP, LOOP_OPTIONAL, analysis_refusal
from .progress import each


def loop_of(system: System, needed_by: str = "the loop analysis") -> LoopParams:
    """The linear 1-DOF loop of ``system``, its components found by role.

    Parameters
    ----------
    system : System
        A prepared scenario (``orchestrator.prepare``).
    needed_by : str
        Who asks, named in errors.

    Returns
    -------
    LoopParams
        The plant's, wall's and (where the loop has them) controller's, DOB's and DAC's
        parameters, the step and the master.

    Raises
    ------
    ScenarioError
        The system lacks a plant or a wall, has a 6-DOF plant, or has what the linear
        analysis does not model (a component stepping slower than the base step, a
        unilateral wall, a quantizing or slower DAC).
    """
    refusal = analysis_refusal(system, needed_by)
    if refusal is not None:
        raise ScenarioError(refusal)
    components = by_role(system, needed_by, LOOP, LOOP_OPTIONAL)
    try:
        return LoopParams.from_parameters(role_parameters(system, components),
                                          system.experiment.step, system.experiment.master)
    except (KeyError, NotImplementedError) as exc:
        raise ScenarioError(f"{needed_by}: scenario '{system.scenario.name}': "
                            f"{exc.args[0]}") from None


def loop_params(scenario: str, base: Base = (), master: str | None = None) -> LoopParams:
    """The linear loop of a scenario (see ``loop_of``).

    Parameters
    ----------
    scenario : str
        A scenario file or built-in name.
    base : sequence of str or Changes
        Changes to the scenario (``--set`` strings or typed).
    master : {"gauss-seidel", "jacobi"}, optional
        The master algorithm (default: the scenario's).

    Returns
    -------
    LoopParams
    """
    return loop_of(prepare(scenario, changes=as_changes(base), master=master))


def phasor(t: np.ndarray, y: np.ndarray, omega: float) -> complex:
    basis = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (a_sin, a_cos, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(a_cos, -a_sin)  # y = Re{Y e^{j omega t}}


def force_input(system: System, waveform: Waveform, amplitude: float, needed_by: str,
                **shape: float) -> tuple[Changes, str, str]:
    """The changes that make the system's operator (or the hand's intent) follow ``waveform``
    from t = 0, and the names of the force on the handle and the plant's velocity."""
    plant = by_role(system, needed_by, (Role.PLANT,))[Role.PLANT]
    operator = force_source(system, needed_by)
    if is_six_dof(system, plant):
        raise ScenarioError(f"{needed_by}: scenario '{system.scenario.name}' is a 6-DOF loop; "
                            "this measurement drives the 1-DOF operator")
    values = {"waveform": waveform, "amplitude": amplitude, "t0": 0.0, **shape}
    changes = Changes({f"{operator}.{k}": v for k, v in values.items()}, origin=needed_by)
    return changes, f"{operator}.F", f"{plant}.v"


def measure_admittance(scenario: str, omegas: Sequence[float], base: Base = (), *,
                       periods: int = 3, amplitude: float = 1.0,
                       master: str | None = None) -> np.ndarray:
    """The co-simulated loop's admittance v/F_h at each frequency, by stepped sines.

    Parameters
    ----------
    scenario : str
        A scenario file or built-in name.
    omegas : sequence of float
        Frequencies [rad/s].
    base : sequence of str or Changes
        Changes to the scenario (``--set`` strings or typed).
    periods : int
        Whole periods fitted, after the loop has settled.
    amplitude : float
        Force amplitude [N].
    master : {"gauss-seidel", "jacobi"}, optional
        The master algorithm (default: the scenario's).

    Returns
    -------
    ndarray of complex
        V/F_h [m/(N s)] at each frequency.
    """
    base = as_changes(base)
    system = prepare(scenario, changes=base, master=master)
    settle = settling_time(loop_of(system, "measure_admittance"), tolerance=1e-8)
    result = []
    for omega in each(f"{scenario}: admittance, stepped sines", omegas):
        period = 2.0 * math.pi / omega
        stop = settle + periods * period
        sine, force_name, velocity_name = force_input(system, Waveform.SINE, amplitude,
                                                      "measure_admittance", omega=omega)
        run = prepare(scenario, changes=[*base, sine], stop_time=stop, master=master)
        y, t = simulate_to_arrays(run)
        window = t >= stop - periods * period - 1e-12
        force = phasor(t[window], y[force_name][window], omega)
        velocity = phasor(t[window], y[velocity_name][window], omega)
        result.append(velocity / force)
    return np.array(result)


def exponential_response(scenario: str, tau: float, amplitude: float, stop_time: float,
                         base: Base = ()) -> tuple[np.ndarray, np.ndarray]:
    """F_h[k] = A exp(-kT/tau) through the co-simulated loop, from t = 0.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario file or built-in name.
    tau : float
        Time constant [s].
    amplitude : float
        A [N].
    stop_time : float
        Length of the run [s].
    base : sequence of str or Changes
        Changes to the scenario.

    Returns
    -------
    (ndarray, ndarray)
        The samples of F_h [N] and of the handle's velocity [m/s].
    """
    base = as_changes(base)
    pulse, force_name, velocity_name = force_input(
        prepare(scenario, changes=base), Waveform.EXPONENTIAL, amplitude,
        "exponential_response", tau=tau)
    y, _ = simulate_to_arrays(prepare(scenario, changes=[*base, pulse], stop_time=stop_time))
    return y[force_name], y[velocity_name]
