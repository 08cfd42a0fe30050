"""The energy test of passivity through the FMUs: move the handle, measure the energy.

The plant FMU is swapped for the prescribed-motion FMU (x = A sin(omega t)); over whole cycles
in steady state the hand puts in E = b int v^2 dt - sum F_a[k] (x[k+1] - x[k]): the device's
damping minus the actuator's work, both exact for a force held over each step. E < 0 at some
frequency means the display gives the hand energy: not passive. The DOB is switched off for
this test: its loop needs the hand's force, which a prescribed motion does not define, and the
passivity condition it is compared with has no DOB either. With the DOB on, ``hand_energy_test``
drives the whole loop with a sine force instead and measures the hand's own work, against the
hand-port condition of ``hapticfmu.analysis.passivity``. The components are found by role.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role, is_six_dof, role_parameters
from ..errors import ScenarioError
from ..runner import prepare
from .progress import each

NEEDED = (Role.PLANT, Role.ZOH)
QUIET = (Role.DOB, Role.OPERATOR)  # switched off where the scenario has them


@dataclass(frozen=True)
class EnergyResult:
    omega: float  # [rad/s]
    energy_per_cycle: float  # [J], energy the hand puts in; < 0: the display is active
    # [J] the same for the motion through the same samples that dissipates least (straight
    # between them): what a controller seeing only position samples cannot tell from the
    # sine, and Colgate & Schenkel's worst case
    least_dissipating: float = math.nan


SETTLE_TIME_CONSTANTS = 40  # start-up of a velocity filter: its transient decays to e^-40


def energy_test(scenario: str, omegas: Sequence[float], base: Base = (),
                amplitude: float = 1e-3, cycles: int = 20) -> list[EnergyResult]:
    """The energy the hand puts in per cycle of a prescribed sine motion of the handle.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario file or built-in name; its plant is replaced by the motion.
    omegas : sequence of float
        Frequencies of the motion [rad/s].
    base : sequence of str or Changes
        Changes to the scenario.
    amplitude : float
        Amplitude of the motion [m].
    cycles : int
        Whole periods measured, after one period of start-up.

    Returns
    -------
    list of EnergyResult
        The balance is exact when ``cycles`` periods are a whole number of steps (e.g.
        omega = 2 pi / (N T)); otherwise the partial cycle at the window's end leaves an error
        of about 1/(steps in the window).
    """
    base = as_changes(base)
    system = prepare(scenario, changes=base)
    roles = by_role(system, "energy_test", NEEDED, QUIET)
    plant, zoh = roles[Role.PLANT], roles[Role.ZOH]
    if is_six_dof(system, plant):
        raise ScenarioError(f"energy_test: scenario '{system.scenario.name}' is a 6-DOF loop; "
                            "the energy test moves the handle of a 1-DOF loop")
    b = float(role_parameters(system, {Role.PLANT: plant})["plant.b"])
    settle = _start_up(system)
    quiet: dict[str, bool | float] = {}
    if Role.DOB in roles:
        quiet[f"{roles[Role.DOB]}.enabled"] = False
    if Role.OPERATOR in roles:
        quiet[f"{roles[Role.OPERATOR]}.amplitude"] = 0.0
    results = []
    for omega in each(f"{scenario}: energy test, sine motions", omegas):
        motion = Changes({**quiet, f"{plant}.amplitude": amplitude, f"{plant}.omega": omega},
                         replace={plant: "motion"}, origin="energy_test")
        h = prepare(scenario, changes=[*base, motion]).experiment.step
        period = 2 * math.pi / omega
        n_steps = round((cycles + max(1, math.ceil(settle / period))) * period / h)
        y, _ = simulate_to_arrays(prepare(scenario, changes=[*base, motion],
                                          stop_time=n_steps * h))
        # the last `cycles` whole periods, as a whole number of steps
        span = round(cycles * period / h)
        x, force = y[f"{plant}.x"][-span - 1:], y[f"{zoh}.F"][-span - 1:-1]
        work = float(np.sum(force * np.diff(x)))
        t0, t1 = (n_steps - span) * h, n_steps * h
        a2w2 = (amplitude * omega) ** 2
        damping = b * a2w2 * ((t1 - t0) / 2 + (math.sin(2 * omega * t1)
                                               - math.sin(2 * omega * t0)) / (4 * omega))
        least = b * float(np.sum(np.diff(x) ** 2)) / h
        per_cycle = period / (t1 - t0)
        results.append(EnergyResult(omega, (damping - work) * per_cycle,
                                    (least - work) * per_cycle))
    return results


def _start_up(system) -> float:
    """How long the loop takes to forget its start [s]: its velocity filters and a virtual
    tool's; a ScenarioError when that is too long to wait."""
    settle = _filter_settling(system)
    if by_role(system, "energy_test", (), (Role.COUPLING,)):  # the virtual tool starts up too
        from hapticfmu.analysis.coupling import tool_settling

        from .measure import loop_of

        settle = max(settle, tool_settling(loop_of(system, "energy_test")))
        if settle > MAX_SETTLE:
            raise ScenarioError(f"energy_test: scenario '{system.scenario.name}': the virtual "
                                "tool and wall behind the coupling " + (
                                    "are unstable" if math.isinf(settle) else
                                    f"take {settle:.0f} s to settle") + ": no steady state "
                                "to measure in reasonable time")
    return settle


def _filter_settling(system) -> float:
    """How long the slowest velocity filter of the system takes to forget its start [s]."""
    values = system.parameter_values()
    cutoffs = [float(v) for k, v in values.items() if k.endswith(".velocity_cutoff")]
    slowest = min((c for c in cutoffs if c > 0.0), default=math.inf)
    return SETTLE_TIME_CONSTANTS / (2.0 * math.pi * slowest)


def hand_energy_test(scenario: str, omegas: Sequence[float], base: Base = (),
                     amplitude: float = 1.0, cycles: int = 20) -> list[EnergyResult]:
    """The energy the hand puts in per cycle of a sine force, the DOB as the scenario has it.

    The operator applies F_h = A sin(omega t), which the master samples and holds over each
    step, to the whole loop (plant and DOB included, the constant load removed); once the loop
    has settled (``settling_time`` to 1e-9) the energy over the last ``cycles`` periods is
    sum F_h[k] (x[k+1] - x[k]): exactly the hand's work, its force being held.

    Parameters
    ----------
    scenario : str
        A 1-DOF scenario file or built-in name.
    omegas : sequence of float
        Frequencies [rad/s]; a whole number of steps in ``cycles`` periods makes the balance
        exact (e.g. omega = 2 pi / (N T)).
    base : sequence of str or Changes
        Changes to the scenario.
    amplitude : float
        A [N].
    cycles : int
        Whole periods measured.

    Returns
    -------
    list of EnergyResult
        The energy per cycle at each frequency (``least_dissipating`` unused: nan).
    """
    from hapticfmu.analysis import settling_time
    from hapticfmu.models import Waveform

    from .measure import force_input, loop_of

    base = as_changes(base)
    system = prepare(scenario, changes=base)
    plant = by_role(system, "hand_energy_test", (Role.PLANT,))[Role.PLANT]
    quiet = Changes({f"{plant}.load": 0.0}, origin="hand_energy_test")
    p = loop_of(prepare(scenario, changes=[*base, quiet]), "hand_energy_test")
    settle = settling_time(p, 1e-9)
    if not math.isfinite(settle):
        raise ScenarioError(f"hand_energy_test: scenario '{system.scenario.name}': the loop is "
                            "not stable, so it has no steady state to measure")
    h = system.experiment.step
    results = []
    for omega in each(f"{scenario}: the hand's energy test, sine forces", omegas):
        sine, force_name, _ = force_input(system, Waveform.SINE, amplitude,
                                          "hand_energy_test", omega=omega)
        period = 2 * math.pi / omega
        span = round(cycles * period / h)
        n_steps = round(settle / h) + span
        y, _ = simulate_to_arrays(prepare(scenario, changes=[*base, quiet, sine],
                                          stop_time=n_steps * h))
        force, x = y[force_name][-span - 1:-1], y[f"{plant}.x"][-span - 1:]
        work = float(np.sum(force * np.diff(x)))
        results.append(EnergyResult(omega, work * period / (span * h)))
    return results


MAX_SETTLE = 60.0  # [s] longer, and the hand's energy test is not run (a run a frequency)
ENERGY_PERIODS = (600.0, 20.0, 6.0, 3.0, 2.5, 2.05)  # steps a period: 20 of each are whole


@dataclass
class PassivityReport:
    """Colgate & Schenkel's condition for a scenario's loop and the energy test through its
    FMUs (the DOB off), and passivity to the hand's held force with the DOB as it is."""

    scenario: str
    velocity: str  # the velocity the wall and controller use, in words
    margin: float  # Colgate & Schenkel's margin [N s/m]; >= 0: passive
    sinusoidal_margin: float  # the weaker sinusoidal energy balance [N s/m]
    largest_passive_bc: float  # [N s/m], nan: not passive at Bc = 0, inf: at any
    energy: list[EnergyResult]
    # the largest passive Bc for an encoder velocity low-passed at f_c in wall and
    # controller, by sample period T [s] and f_c [Hz] (0: no filter)
    encoder_bc: dict[float, dict[float, float]]
    hand: HandPort | None = None  # passivity to the hand's held force, the DOB as it is
    # whose condition the margin is: the wall's, or (behind a virtual coupling) the coupling's
    condition: str = "Colgate & Schenkel"
    # the least Bc at which the loop (the DOB as it is) is not stable [N s/m]: beyond it no
    # Bc is passive, whatever largest_passive_bc says of the condition alone
    unstable_bc: float = math.inf


@dataclass(frozen=True)
class HandPort:
    """Passivity to the hand of the whole loop, DOB included (``hapticfmu.analysis.passivity``:
    the hand's force held over each step, Re Z_h >= 0 up to Nyquist)."""

    dob: bool  # the scenario's DOB is on
    margin: float  # min Re Z_h [N s/m]; -inf: the loop is not stable
    omega: float  # [rad/s] where it is least
    largest_passive_bc: float  # [N s/m], nan: not passive at Bc = 0, inf: over the scan
    energy: list[EnergyResult]  # through the FMUs, a sine force of 1 N (empty: not run)
    not_run: str = ""  # why the energy test did not run


def passivity_report(scenario: str, base: Base = (), *,
                     periods: Sequence[float] = (5e-4, 1e-3, 2e-3),
                     cutoffs: Sequence[float] = (0.0, 200.0, 100.0, 60.0)) -> PassivityReport:
    """The passivity of ``scenario``'s 1-DOF loop (see ``PassivityReport``).

    Raises
    ------
    ScenarioError
        A loop the analysis does not model, or a wall and controller that use different
        velocities (the condition is written for one).
    """
    from dataclasses import replace

    from hapticfmu.analysis.passivity import (
        colgate_schenkel_margin,
        largest_passive_bc,
        passivity_margin,
    )
    from hapticfmu.analysis.stability import bc_stability_edge

    from .measure import loop_of

    system = prepare(scenario, changes=as_changes(base))
    p = loop_of(system, "passivity")
    if p.coupling is not None:
        return _coupled_report(scenario, base, p, system.scenario.name)
    if p.wall_bd != p.controller_bd:
        raise ScenarioError(f"passivity: scenario '{system.scenario.name}': the wall and the "
                            "controller use different velocities; the condition is for one")
    bd = p.wall_bd
    words = "backward difference of position" if bd else "sampled velocity"
    cutoff = {p.wall_fc, p.controller_fc} - {0.0}
    if cutoff:
        words += ", low-passed at " + " and ".join(f"{c:g}" for c in sorted(cutoff)) + " Hz"
    omegas = [2 * math.pi / (n * p.T) for n in ENERGY_PERIODS]
    encoder = {T: {fc: largest_passive_bc(replace(p, T=T, wall_bd=True, controller_bd=True,
                                                  wall_fc=fc, controller_fc=fc), True)
                   for fc in cutoffs} for T in periods}
    hand = _hand_port(scenario, base, p, omegas)
    return PassivityReport(system.scenario.name, words, colgate_schenkel_margin(p, bd),
                           passivity_margin(p, bd), largest_passive_bc(p, bd),
                           energy_test(scenario, omegas, base), encoder, hand,
                           unstable_bc=bc_stability_edge(p))


def _hand_port(scenario: str, base: Base, p, omegas: Sequence[float]) -> HandPort:
    """Passivity to the hand's held force and its energy test, where the loop settles."""
    from hapticfmu.analysis import settling_time
    from hapticfmu.analysis.passivity import hand_port_margin, largest_passive_bc_hand

    margin, where = hand_port_margin(p)
    settle = settling_time(p, 1e-9)
    why = ("the loop is not stable" if not math.isfinite(margin) else
           f"the loop takes {settle:.0f} s to settle" if settle > MAX_SETTLE else "")
    return HandPort(p.dob, margin, where, largest_passive_bc_hand(p),
                    [] if why else hand_energy_test(scenario, omegas, base), why)


def _coupled_report(scenario: str, base: Base, p, name: str) -> PassivityReport:
    """Behind a virtual coupling the display is passive when the coupling is (Adams &
    Hannaford): its margin, with the controller's damping, and the energy test, whose
    motion meets the coupling, tool and wall as the FMUs run them."""
    from hapticfmu.analysis.coupling import (
        coupling_margin,
        largest_passive_bc_coupled,
        tool_settling,
    )
    from hapticfmu.analysis.stability import bc_stability_edge

    bd = p.coupling.velocity_from_position
    words = "backward difference of position" if bd else "sampled velocity"
    omegas = [2 * math.pi / (n * p.T) for n in ENERGY_PERIODS]
    hand = _hand_port(scenario, base, p, omegas)
    condition = "Colgate & Schenkel on the virtual coupling (Adams & Hannaford)"
    try:
        margin, bc = coupling_margin(p, bd), largest_passive_bc_coupled(p, bd)
    except NotImplementedError as exc:
        raise ScenarioError(f"passivity: scenario '{name}': {exc}") from None
    settle = tool_settling(p)
    if settle > MAX_SETTLE:  # the guarantee needs a passive environment; this one is not
        why = "unstable" if math.isinf(settle) else f"settle in {settle:.0f} s"
        return PassivityReport(name, words, -math.inf, math.nan, math.nan, [], {}, hand,
                               condition=f"{condition}; the virtual tool and wall behind it "
                               f"{'are' if math.isinf(settle) else 'only'} {why}")
    return PassivityReport(name, words, margin, math.nan, bc, energy_test(scenario, omegas, base),
                           {}, hand, condition=condition, unstable_bc=bc_stability_edge(p))
