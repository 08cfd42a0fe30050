"""The MCAP recorder: an observer of the master that streams every point to disk."""

from __future__ import annotations

import datetime
import sys
import zipfile
from collections.abc import Sequence
from importlib.metadata import version
from pathlib import Path

import hapticfmu
from hapticfmu.results import RecordingWriter
from hapticfmu.results.schema import PARAMETERS_METADATA, RUN_METADATA

from .master import Channel, RunResult
from .system import System


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def _format(var_type: str, value: object) -> str:
    if var_type == "Boolean":
        return "true" if str(value).lower() in ("true", "1") else "false"
    if var_type == "Integer":
        return str(int(value))
    return repr(float(value))


def all_parameters(system: System) -> dict[str, str]:
    """Every parameter of every component: the FMU's start value unless the scenario sets it."""
    values = {}
    for name, comp in system.components.items():
        for var in comp.model_description.modelVariables:
            if var.causality == "parameter":
                value = comp.parameters.get(var.name, var.start)
                values[f"{name}.{var.name}"] = _format(var.type, value)
    return values


class McapRecorder:
    """Records each component's outputs on channel ``/<component>`` (see hapticfmu.results)."""

    def __init__(self, path: str | Path, command_line: Sequence[str] | None = None,
                 keep_partial: bool = True) -> None:
        """``keep_partial``: a run that fails still replaces ``path`` with the finalized file of
        the points it completed; else a failed run leaves ``path`` as it was."""
        self.path = Path(path)
        self.keep_partial = keep_partial
        self.command_line = list(command_line if command_line is not None else sys.argv)
        self._writer: RecordingWriter | None = None
        self._rows: list[tuple[int, object]] = []

    def start(self, system: System, channels: Sequence[Channel], step_ns: int) -> None:
        self._system = system
        self._step_ns = step_ns
        self._started = _now()
        w = self._writer = RecordingWriter(self.path, library=f"hapticfmu {hapticfmu.__version__}")
        for ch in channels:
            comp = system.components[ch.component]
            md = comp.model_description
            fields = []
            for name in ch.port.names:
                var = comp.variables[name]
                fields.append((name, var.unit or "", var.description or ""))
            channel_id = w.add_channel(f"/{ch.component}", f"hapticfmu.{md.modelName}", fields)
            self._rows.append((channel_id, ch.port.values))
        w.add_metadata(PARAMETERS_METADATA, all_parameters(system))
        scenario = system.scenario
        w.add_attachment(f"scenario/{scenario.name}.toml", "application/toml",
                         scenario.text.encode())
        for name, comp in system.components.items():
            with zipfile.ZipFile(comp.fmu_path) as fmu:
                w.add_attachment(f"fmu/{name}/modelDescription.xml", "application/xml",
                                 fmu.read("modelDescription.xml"))

    def record(self, k: int, time_ns: int) -> None:
        write = self._writer.write
        for channel_id, values in self._rows:
            write(channel_id, k, time_ns, tuple(values))

    def finish(self, result: RunResult) -> None:
        if self._writer is None:
            return
        system = self._system
        exp = system.experiment
        self._writer.add_metadata(RUN_METADATA, {
            "scenario": system.scenario.name,
            "scenario_source": system.scenario.source,
            "master": exp.master,
            "start_time_s": repr(exp.start_time),
            "stop_time_s": repr(exp.stop_time),
            "step_ns": str(self._step_ns),
            "steps_completed": str(result.steps),
            "end_time_ns": str(result.end_time_ns),
            "outcome": result.outcome,
            "wall_clock_start": self._started,
            "wall_clock_end": _now(),
            "command_line": " ".join(self.command_line),
            "hapticfmu": hapticfmu.__version__,
            "fmpy": version("fmpy"),
            "pythonfmu": version("pythonfmu"),
            "python": sys.version.split()[0],
            "fmu_guids": " ".join(f"{n}={c.model_description.guid}"
                                  for n, c in system.components.items()),
        })
        self._writer.close(keep=self.keep_partial or result.outcome == "completed")
