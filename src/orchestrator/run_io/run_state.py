"""A saved run as a file, and a run continued from one (``hapticfmu run --save-state``,
``--from-state``; ``hapticfmu sweep --from-state``).

The file (layout ``FORMAT`` version ``VERSION``) is a zip archive, read without extracting it
and never unpickled; its members:

- ``manifest.json``: what the state is of and what it holds: the format and version; the
  scenario (its reference, name, source and text), the changes the run was made with (the
  parameters set, each component's FMU), the experiment (start time, step, stop time, master,
  the FMI version of the built-in FMUs)
  and the components (FMU GUID, model identifier, file, decimation); every parameter value;
  the point (step k and time t0 + k h); the tunable values in effect then and the live
  tunings applied before it; the names of the saved outputs; and for each binary member its
  size and SHA-256.
- ``master/signals.f64``: every Real output at the point, float64 little-endian, in the
  manifest's ``signals`` order (the values a slower component holds, Jacobi's latched ones).
- ``fmus/COMPONENT.state``: each FMU's serialized state (its own layout: docs/fmus.md).

A continued run is rebuilt from the file: the same scenario (its text must be the saved one),
the same changes, and tunable parameters only on top.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import os
import struct
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import hapticfmu

from ..core.changes import Changes, Value
from ..core.checkpoint import MasterState, Resume, SavePoint
from ..core.scenario import Scenario, with_changes
from ..core.system import System, build_system
from ..errors import ScenarioError
from ..runner import load
from .tuning import Tuner, tunable_parameters

FORMAT = "hapticfmu-run-state"
VERSION = 1
MANIFEST = "manifest.json"
SIGNALS = "master/signals.f64"
_LARGEST = 256 << 20  # no member of a state is near this: a larger one is not ours


class StateFileError(ScenarioError):
    """A state file that cannot be read, or does not fit the run asked for (exit 2)."""


@dataclass(frozen=True)
class SavedRun:
    """A state file read and checked: its manifest and the master's state."""

    path: Path
    manifest: Mapping[str, Any]
    state: MasterState

    @property
    def time_s(self) -> float:
        return float(self.manifest["point"]["time_s"])


def _reference(scenario: Scenario) -> str:
    """What loads the scenario again: a built-in's name, else its file."""
    prefix = "built-in scenario '"
    if scenario.source.startswith(prefix):
        return scenario.source[len(prefix):-1]
    return str(Path(scenario.source).absolute())


def point_of(system: System, time_s: float, option: str = "--at") -> int:
    """The step k of time ``time_s`` [s], which must lie on the slowest component's grid
    (t0 + k h with k a multiple of the largest decimation) within the run."""
    exp = system.experiment
    slowest = max(c.decimation for c in system.components.values())
    period = slowest * exp.step
    n = (time_s - exp.start_time) / period if math.isfinite(time_s) else math.nan
    n_steps = math.floor((exp.stop_time - exp.start_time) / exp.step + 1e-9)
    if not (math.isfinite(n) and abs(n - round(n)) <= 1e-6):
        below = exp.start_time + math.floor(n) * period if math.isfinite(n) else exp.start_time
        raise StateFileError(
            f"{option} {time_s:g}: not on the slowest component's grid (every {period:g} s "
            f"from {exp.start_time:g} s; the nearest are {below:.9g} and "
            f"{below + period:.9g} s)")
    k = round(n) * slowest
    if not 0 <= k <= n_steps:
        raise StateFileError(f"{option} {time_s:g}: outside the run ({exp.start_time:g} to "
                             f"{exp.stop_time:g} s)")
    return k


def save_at(system: System, time_s: float, path: str | Path, tuner: Tuner | None = None,
            option: str = "--at") -> SavePoint:
    """A save point for ``simulate``: at ``time_s`` [s] the run's state goes to ``path``.

    Parameters
    ----------
    system : System
        The system about to run.
    time_s : float
        When to save [s]: on the slowest component's grid, start and stop times included.
    path : str or Path
        The state file to write (atomically: a failed run leaves no half file).
    tuner : Tuner, optional
        The run's live tuner: the values it has applied, and its tunings, are saved.
    option : str
        What gave ``time_s``, named in errors.

    Returns
    -------
    SavePoint
        For ``simulate(..., save=...)``.

    Raises
    ------
    StateFileError
        ``time_s`` is not on the grid, or outside the run.
    """
    k = point_of(system, time_s, option)
    return SavePoint(k, lambda state: write(Path(path), system, state, tuner))


def _changed(scenario: Scenario) -> dict[str, Value]:
    """The parameters the run's changes set, with their values."""
    values = {}
    for target in scenario.overridden:
        component, _, parameter = target.partition(".")
        spec = scenario.spec.components.get(component)
        if spec is not None and parameter in spec.parameters:
            values[target] = spec.parameters[parameter]
    return values


def _manifest(system: System, state: MasterState, tuner: Tuner | None) -> dict[str, Any]:
    exp, scenario = system.experiment, system.scenario
    specs = scenario.spec.components
    return {
        "format": FORMAT, "version": VERSION, "hapticfmu": hapticfmu.__version__,
        "saved_at": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "scenario": {"reference": _reference(scenario), "name": scenario.name,
                     "source": scenario.source, "text": scenario.text},
        "changes": {"parameters": _changed(scenario),
                    "fmus": {name: spec.fmu for name, spec in specs.items()}},
        "experiment": {"start_time": exp.start_time, "step": exp.step,
                       "stop_time": exp.stop_time, "master": exp.master, "fmi": exp.fmi},
        "components": {name: {"guid": c.model_description.guid,
                              "model_identifier": c.model_description.coSimulation
                              .modelIdentifier, "fmu": str(c.fmu_path),
                              "decimation": c.decimation}
                       for name, c in system.components.items()},
        "parameters": system.parameter_values(),
        "point": {"k": state.k, "time_s": exp.start_time + state.k * exp.step},
        "tunables": dict(tuner.values) if tuner is not None else tunable_parameters(system),
        "tunings": [{"time_ns": t, "name": n, "old": a, "new": b}
                    for t, n, a, b in (tuner.events if tuner is not None else [])],
        "signals": list(state.signal_names),
    }


def write(path: Path, system: System, state: MasterState, tuner: Tuner | None = None) -> None:
    """Write the state file of ``system``'s run at ``state`` (see the module's docstring)."""
    members = {SIGNALS: struct.pack(f"<{len(state.signals)}d", *state.signals)}
    members.update({f"fmus/{name}.state": data for name, data in state.fmus.items()})
    manifest = _manifest(system, state, tuner)
    manifest["members"] = {name: {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
                           for name, data in members.items()}
    path = Path(path)
    handle, partial = tempfile.mkstemp(prefix=f".{path.name}-", dir=path.parent)
    os.close(handle)
    umask = os.umask(0o022)
    os.umask(umask)
    os.chmod(partial, 0o666 & ~umask)  # as a file the user writes, not mkstemp's 0600
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(MANIFEST, json.dumps(manifest, indent=1, allow_nan=False))
            for name, data in members.items():
                archive.writestr(name, data)
        os.replace(partial, path)
    finally:
        Path(partial).unlink(missing_ok=True)


def read(path: str | Path) -> SavedRun:
    """A state file read and checked whole: format, version, members and their checksums.

    Parameters
    ----------
    path : str or Path
        The file ``hapticfmu run --save-state`` (or ``save_at``) wrote.

    Returns
    -------
    SavedRun
        Its manifest and the master's state, for :func:`continued`.

    Raises
    ------
    StateFileError
        Not such a file, another layout version, a member missing or corrupted.
    """
    path = Path(path)
    where = str(path)
    try:
        with zipfile.ZipFile(path) as archive:
            manifest = json.loads(_member(archive, MANIFEST, where))
            if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
                raise StateFileError(f"{where}: not a hapticfmu run state (its manifest is "
                                     f"not {FORMAT})")
            if manifest.get("version") != VERSION:
                raise StateFileError(f"{where}: a run state of layout version "
                                     f"{manifest.get('version')!r}; this hapticfmu reads "
                                     f"version {VERSION}")
            state = _master_state(manifest, {
                name: _checked(archive, name, info, where)
                for name, info in manifest["members"].items()}, where)
    except FileNotFoundError:
        raise StateFileError(f"{where}: no such state file") from None
    except (zipfile.BadZipFile, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise StateFileError(f"{where}: not a hapticfmu run state ({exc})") from None
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, StateFileError):
            raise
        raise StateFileError(f"{where}: a malformed run state manifest ({exc!r})") from None
    return SavedRun(path, manifest, state)


def _master_state(manifest: Mapping[str, Any], members: dict[str, bytes],
                  where: str) -> MasterState:
    names = tuple(manifest["signals"])
    signals = members.pop(SIGNALS)
    if len(signals) != 8 * len(names):
        raise StateFileError(f"{where}: {SIGNALS} holds {len(signals) // 8} values for "
                             f"{len(names)} outputs")
    fmus = {name[len("fmus/"):-len(".state")]: data for name, data in members.items()}
    if set(fmus) != set(manifest["components"]):
        raise StateFileError(f"{where}: FMU states of {', '.join(sorted(fmus))}, for "
                             f"components {', '.join(manifest['components'])}")
    return MasterState(int(manifest["point"]["k"]), struct.unpack(f"<{len(names)}d", signals),
                       names, fmus)


def _member(archive: zipfile.ZipFile, name: str, where: str) -> bytes:
    try:
        info = archive.getinfo(name)
    except KeyError:
        raise StateFileError(f"{where}: not a hapticfmu run state (no {name})") from None
    if info.file_size > _LARGEST:
        raise StateFileError(f"{where}: {name} is {info.file_size} bytes, too large")
    return archive.read(info)


def _checked(archive: zipfile.ZipFile, name: str, info: Mapping[str, Any],
             where: str) -> bytes:
    if name != SIGNALS and not (name.startswith("fmus/") and name.endswith(".state")):
        raise StateFileError(f"{where}: an unexpected member {name}")
    data = _member(archive, name, where)
    if len(data) != info["size"] or hashlib.sha256(data).hexdigest() != info["sha256"]:
        raise StateFileError(f"{where}: {name} is corrupted (its size or SHA-256 is not the "
                             "manifest's)")
    return data


def continued(saved: SavedRun, scenario: str | Path | None = None,
              tunings: Sequence[str] | Mapping[str, Value] = (),
              stop_time: float | None = None, master: str | None = None,
              origin: str = "--set", fmi: int | None = None) -> tuple[System, Resume]:
    """The system of a saved run, and how to continue it (pass both to ``simulate``).

    Parameters
    ----------
    saved : SavedRun
        The state file, :func:`read`.
    scenario : str or Path, optional
        The scenario the run is of (default: the saved reference); it must be the saved one.
    tunings : sequence of str, or mapping
        ``--set`` strings or values of *tunable* parameters, applied from the saved point on.
    stop_time : float, optional
        Where the continued run stops [s] (default: the saved run's stop time).
    master : str, optional
        Must be the saved run's master, if given.
    origin : str
        Who asks for ``tunings``, named in errors.
    fmi : {2, 3}, optional
        Must be the FMI version of the saved run's built-in FMUs, if given.

    Returns
    -------
    tuple of System and Resume
        The system to run, and ``simulate(..., resume=...)``'s argument.

    Raises
    ------
    StateFileError
        The scenario, an FMU or a parameter is not the saved one, or a change is not tunable.
    """
    m, where = saved.manifest, str(saved.path)
    loaded = load(scenario if scenario is not None else m["scenario"]["reference"])
    if loaded.text != m["scenario"]["text"]:
        what = f"scenario {scenario}" if scenario is not None else \
            f"the scenario {loaded.source}, which changed since"
        raise StateFileError(f"--from-state {where}: {what} is not the one the state was "
                             f"saved from ({m['scenario']['source']})")
    if master is not None and master != m["experiment"]["master"]:
        raise StateFileError(f"--master {master}: the state was saved from a "
                             f"{m['experiment']['master']} run")
    saved_fmi = m["experiment"].get("fmi", 2)  # (files saved before FMI 3: FMI 2)
    if fmi is not None and fmi != saved_fmi:
        raise StateFileError(f"--fmi {fmi}: the state was saved from a run of the FMI "
                             f"{saved_fmi} FMUs")
    replaced = {name: fmu for name, fmu in m["changes"]["fmus"].items()
                if name in loaded.spec.components and loaded.spec.components[name].fmu != fmu}
    scen = with_changes(loaded, Changes(m["changes"]["parameters"], replaced, origin=where,
                                        master=m["experiment"]["master"], fmi=saved_fmi))
    asked = Changes(dict(tunings), origin=origin) if isinstance(tunings, Mapping) \
        else Changes.from_assignments(list(tunings), origin=origin)
    scen = with_changes(scen, Changes(asked.parameters, origin=asked.origin,
                                      stop_time=stop_time or m["experiment"]["stop_time"]))
    system = build_system(scen)
    _check_identity(saved, system, asked)
    return system, Resume(saved.state, {t: float(v) for t, v in asked.parameters.items()})


def _check_identity(saved: SavedRun, system: System, asked: Changes) -> None:
    m, where = saved.manifest, str(saved.path)
    if set(system.components) != set(m["components"]):
        raise StateFileError(f"--from-state {where}: saved with components "
                             f"{', '.join(m['components'])}, this run has "
                             f"{', '.join(system.components)}")
    for name, comp in system.components.items():
        guid = m["components"][name]["guid"]
        if comp.model_description.guid != guid:
            raise StateFileError(
                f"--from-state {where}: component '{name}': its FMU {comp.fmu_path} is not the "
                f"one the state was saved with (GUID {comp.model_description.guid}; saved "
                f"with {guid}, {m['components'][name]['fmu']})")
    tunable = tunable_parameters(system)
    for target in asked.parameters:
        if target not in tunable:
            raise StateFileError(
                f"{asked.origin} {target}: not a tunable parameter; a run continued from a "
                f"state changes tunable ones only ({', '.join(tunable) or 'none'})")
    values = system.parameter_values()
    for target, value in m["parameters"].items():
        if target not in asked.parameters and values.get(target) != value:
            raise StateFileError(f"--from-state {where}: {target} is {values.get(target)} "
                                 f"here, {value} in the saved run")
