"""The paper's Sec. 2 identification: lock all axes but one, excite it, fit F = M ẍ + B ẋ.

Through the FMUs of a 6-DOF scenario: the DOB only observes and the controller adds nothing, the
wall becomes a stiff PD lock on every other axis and a weak centring spring on the free one (so
gravity does not carry it away), and the operator applies a chirp on the free axis followed by
a quiet tail (the record starts and ends at rest, so its DFT needs no window).

The force is the total the plant's axis receives (actuator after the DAC plus the operator), and
the velocity its output, both at the samples. The force is held over each step, so the exact
model is the ZOH discretization of 1/(M s + B): v[k+1] = a v[k] + c F[k], a = exp(-B T / M),
c = (1 - a) / B. Gravity adds a small pose-dependent stiffness that the actuators do not
supply, so the fitted model is the exact ZOH response of M x'' + B x' + K x = F (K reported
too), by linear least squares over the chirp's band
(:func:`hapticfmu.analysis.identification.fit_mass_damper`).

Gravity would push every axis off the home pose against its spring, and the fit would then
describe that pose. A short run without excitation first measures the offsets, and each wall
position is moved by minus its axis's offset, so the experiment happens at the home pose (or
at the pose asked for: the plant starts there, the locks hold it there, moved by the sag).
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hapticfmu.analysis.identification import fit_mass_damper, zoh_response
from hapticfmu.models import Waveform
from hapticfmu.models.axis_names import AXES

from ..core.changes import Base, Changes, as_changes
from ..core.master import simulate_to_arrays
from ..core.roles import Role, by_role, is_six_dof
from ..core.system import System
from ..errors import ScenarioError
from ..runner import prepare
from .progress import task

LOOP = (Role.PLANT, Role.WALL, Role.DOB, Role.CONTROLLER, Role.OPERATOR, Role.ZOH)

LOCK = {"translational": (20000.0, 100.0), "rotational": (200.0, 1.0)}  # K, B of the lock
CENTRING = {"translational": (200.0, 2.0), "rotational": (2.0, 0.02)}
AMPLITUDE = {"translational": 1.0, "rotational": 0.01}  # N, N.m
STATIC_TIME = 2.0  # s: every axis settles to its static offset well within this


@dataclass(frozen=True)
class Identification:
    axis: str
    M: float
    B: float
    K: float  # static stiffness not supplied by the actuators (gravity's), fitted alongside
    fit_error: float  # force-weighted relative RMS residual of the frequency-response fit
    band: tuple[float, float]  # rad/s
    points: int
    frequency: np.ndarray  # rad/s, the bins used
    response: np.ndarray  # measured V/F at those bins
    model: np.ndarray  # the fitted discrete model at those bins
    base: tuple[Changes, ...] = ()  # the changes to the scenario it was identified under


def _kind(axis: str) -> str:
    return "rotational" if axis.startswith("r") else "translational"


def experiment(roles: dict[Role, str], axis: str, omega: tuple[float, float],
               duration: float, wall_positions: dict[str, float] | None = None,
               pose: Sequence[float] | None = None) -> Changes:
    """The changes of the identification run on ``axis`` (every other axis locked); with
    ``pose``, the plant starts there (its ``x0_*``)."""
    wall, dob, controller, operator = (roles[r] for r in (Role.WALL, Role.DOB, Role.CONTROLLER,
                                                         Role.OPERATOR))
    values: dict[str, bool | int | float] = {}
    if pose is not None:
        values.update({f"{roles[Role.PLANT]}.x0_{a}": float(v) for a, v in zip(AXES, pose)})
    for a in AXES:
        K, B = (CENTRING if a == axis else LOCK)[_kind(a)]
        values.update({f"{wall}.K_{a}": K, f"{wall}.B_{a}": B,
                       f"{wall}.x_w_{a}": (wall_positions or {}).get(a, 0.0),
                       f"{wall}.unilateral_{a}": False, f"{dob}.enabled_{a}": False,
                       f"{controller}.Bc_{a}": 0.0, f"{controller}.Kc_{a}": 0.0,
                       f"{operator}.amplitude_{a}": 0.0})
    values.update({f"{operator}.amplitude_{axis}": AMPLITUDE[_kind(axis)],
                   f"{operator}.waveform_{axis}": Waveform.CHIRP,
                   f"{operator}.t0_{axis}": 0.0, f"{operator}.omega_{axis}": omega[0],
                   f"{operator}.omega_end_{axis}": omega[1],
                   f"{operator}.duration_{axis}": duration})
    return Changes(values, origin="identify")


def _six_dof_loop(system: System) -> dict[Role, str]:
    roles = by_role(system, "identify", LOOP)
    if not is_six_dof(system, roles[Role.PLANT]):
        raise ScenarioError(f"identify: scenario '{system.scenario.name}' is not a 6-DOF loop "
                            "(it needs the six-axis plant, wall, DOB, controller, operator and "
                            "ZOH, as paper6-typical has)")
    return roles


def identify(scenario: str = "paper6-typical", axis: str = "x", *,
             omega: tuple[float, float] = (1.0, 60.0), duration: float = 6.0,
             tail: float = 2.0, base: Base = (),
             pose: Sequence[float] | None = None) -> Identification:
    """The nominal mass and damping of one axis of a 6-DOF loop, as the paper's Sec. 2.

    Parameters
    ----------
    scenario : str
        A 6-DOF scenario file or built-in name.
    axis : {"x", "y", "z", "rx", "ry", "rz"}
        The free axis; the others are locked.
    omega : (float, float)
        The chirp's band [rad/s], also the band fitted.
    duration, tail : float
        The chirp's length and the quiet record after it [s].
    base : sequence of str or Changes
        Changes to the scenario, under the experiment's.
    pose : sequence of 6 float, optional
        The pose to identify at [m, m, m, rad, rad, rad] from home: the plant starts there
        and the locks hold it there (default: home, as the paper).

    Returns
    -------
    Identification
        M [kg or kg m2], B [N s/m or N m s/rad], the stiffness fitted alongside and the fit.
    """
    if axis not in AXES:
        raise ScenarioError(f"identify: unknown axis '{axis}' (axes: {', '.join(AXES)})")
    base = as_changes(base)
    roles = _six_dof_loop(prepare(scenario, changes=base))
    plant, zoh, operator = roles[Role.PLANT], roles[Role.ZOH], roles[Role.OPERATOR]
    quiet = Changes({f"{operator}.amplitude_{axis}": 0.0}, origin="identify")
    held = None if pose is None else dict(zip(AXES, map(float, pose)))
    static = prepare(scenario, changes=[experiment(roles, axis, omega, duration, held, pose),
                                        *base, quiet], stop_time=STATIC_TIME)
    advance = task(f"{scenario}: identify {axis}, the rest then the chirp", 2)
    rest, _ = simulate_to_arrays(static)
    advance()
    offsets = {a: -float(rest[f"{plant}.x_{a}"][-1]) for a in AXES}
    if held is not None:  # the locks moved by the sag gravity gave them at the pose
        offsets = {a: held[a] + (held[a] + offsets[a]) for a in AXES}
    system = prepare(scenario, changes=[experiment(roles, axis, omega, duration, offsets,
                                                   pose), *base], stop_time=duration + tail)
    arrays, t = simulate_to_arrays(system)
    advance()
    T = float(system.scenario.spec.experiment.step)
    force = arrays[f"{zoh}.F_{axis}"] + arrays[f"{operator}.F_{axis}"]
    velocity = arrays[f"{plant}.v_{axis}"]
    w = 2.0 * math.pi * np.fft.rfftfreq(len(force) - 1, T)
    band = (w >= omega[0]) & (w <= omega[1])
    try:
        M, B, K = fit_mass_damper(velocity, arrays[f"{plant}.x_{axis}"], force, band, T)
    except ValueError as exc:
        raise ScenarioError(f"identify: {exc}") from None
    # The measured response v[k+1] / F[k] (F held over [t_k, t_k+1)) against the model's.
    z = np.exp(1j * w[band] * T)
    measured = (np.fft.rfft(velocity[1:]) / np.fft.rfft(force[:-1]))[band]
    model = zoh_response(M, B, K, T, z)
    weight = np.abs(np.fft.rfft(force[:-1])[band])
    fit_error = float(np.linalg.norm(weight * (model - measured))
                      / np.linalg.norm(weight * measured))
    return Identification(axis, M, B, K, fit_error, omega, int(band.sum()), w[band], measured,
                          model, tuple(base))


def write_nominal(result: Identification, scenario: str, path: Path,
                  base: Base | None = None) -> None:
    """A scenario file that extends ``scenario`` with ``base`` (default: the changes the
    result was identified under, ``result.base``) and the identified values as its DOB's
    nominal model (the DOB found by role)."""
    changes = as_changes(result.base if base is None else base)
    dob = by_role(prepare(scenario, changes=changes), "identify", (Role.DOB,))[Role.DOB]
    if Path(scenario).is_file():
        scenario = str(Path(scenario).resolve())
    tables, experiment = _changed_tables(changes)
    tables.setdefault(dob, {}).setdefault("parameters", {}).update(
        {f"M_n_{result.axis}": result.M, f"B_n_{result.axis}": result.B})
    described = f"{scenario} with the identified nominal model of axis {result.axis}"
    lines = [f"# Identified by `hapticfmu identify` on {_toml_string(scenario)}, axis "
             f"{result.axis}: fit error {result.fit_error:.2e} over {result.band[0]:g}.."
             f"{result.band[1]:g} rad/s",
             f"extends = {_toml_string(scenario)}",
             f"name = {_toml_string(Path(path).stem)}",
             f"description = {_toml_string(described)}"]
    if experiment:
        lines += ["", "[experiment]", *(f"{k} = {_toml_value(v)}" for k, v in experiment.items())]
    for name, table in tables.items():
        lines += ["", f"[components.{_toml_key(name)}]"]
        if "fmu" in table:
            lines.append(f"fmu = {_toml_string(table['fmu'])}")
        values = ", ".join(f"{_toml_key(k)} = {_toml_value(v)}"
                           for k, v in table.get("parameters", {}).items())
        if values:
            lines.append(f"parameters = {{ {values} }}")
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def _changed_tables(changes: list[Changes]) -> tuple[dict[str, dict], dict[str, object]]:
    """The components' tables and the experiment's settings ``changes`` amount to, in the
    scenario file's terms (a replaced component's table names its new ``fmu``, so the old
    one's parameters go, as in ``orchestrator.core.scenario.with_changes``)."""
    from ..supply.build import BUILTIN_FMUS

    tables: dict[str, dict] = {}
    experiment: dict[str, object] = {}
    for step in changes:
        for name, fmu in step.replace.items():
            fmu = fmu if fmu in BUILTIN_FMUS else str(Path(fmu).absolute())
            tables[name] = {"fmu": fmu, "parameters": {}}
        for target, value in step.parameters.items():
            comp, _, param = target.partition(".")
            tables.setdefault(comp, {}).setdefault("parameters", {})[param] = value
        experiment.update({k: v for k, v in (("stop_time", step.stop_time),
                                             ("master", step.master)) if v is not None})
    return tables, experiment


def _toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    escapes = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n",
               "\f": "\\f", "\r": "\\r"}
    return '"' + "".join(escapes.get(c) or (f"\\u{ord(c):04X}" if ord(c) < 0x20 or c == "\x7f"
                                            else c) for c in text) + '"'


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_string(key)


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))  # an IntEnum member (Waveform.SINE) as its number
    if isinstance(value, numbers.Real):
        return repr(float(value))
    return _toml_string(str(value))
