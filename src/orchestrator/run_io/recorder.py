"""The MCAP recorder: an observer of the master that streams every point to disk."""

from __future__ import annotations

import base64
import ctypes
import datetime
import fnmatch
import subprocess
import sys
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import IO

import hapticfmu
from hapticfmu.results import frames
from hapticfmu.results.errors import ResultsFileError, ResultsWriteError
from hapticfmu.results.schema import (
    LEVEL_OF_FMI_STATUS,
    PARAMETERS_METADATA,
    TIMING_METADATA,
    TUNING_METADATA,
)

from ..core.observers import RowTap, RunResult, Signals
from ..core.system import System
from ..errors import ScenarioError
from .live_requests import LiveOptions, Requests, StderrTail
from .pacing import Pacer
from .tuning import Tuner, tunables


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="milliseconds")


def _enlarge_pipe(fd: int) -> None:
    """Let the pipe hold ~1 MB (Linux), so the run never waits for the recorder to start."""
    import fcntl

    try:
        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, 1 << 20)
    except (AttributeError, OSError):
        pass  # not Linux, or above /proc/sys/fs/pipe-max-size: the default size works, slower


@dataclass(frozen=True)
class Selection:
    """What a recording keeps: the outputs matching ``record`` (fnmatch patterns of
    ``component.variable``, comma separated or repeated, e.g. ``plant.*``; default all), at
    every ``every``-th point (the master's row tap keeps them; a completed run's last point
    always)."""

    record: Sequence[str] = ("*",)
    every: int = 1

    def __post_init__(self) -> None:
        if self.every < 1:
            raise ScenarioError(f"--record-every must be at least 1, got {self.every}")

    @property
    def patterns(self) -> list[str]:
        return [p.strip() for item in (self.record or ["*"]) for p in item.split(",")
                if p.strip()]


class McapRecorder:
    """Records each component's outputs on channel ``/<component>`` (see hapticfmu.results).

    A row source and a file sink: the master keeps the rows ``selection`` asks for in this
    recorder's block (its ``row_tap``, from C), and a recording process
    (``hapticfmu.results.sink``) writes them to the MCAP file on the other core, and serves it
    live.
    """

    ROWS_PER_BLOCK = 256
    scene_hz = 0.0  # the 3D scene's rate in simulated time (hapticfmu.results.scene; run: 60)

    def __init__(self, path: str | Path, selection: Selection = Selection(), *,
                 timing: Pacer | None = None, live: LiveOptions | None = None,
                 continues_from: str | Path | None = None, keep_partial: bool = True,
                 command_line: Sequence[str] | None = None) -> None:
        """``timing``: the run's pacer, recorded on ``/timing`` at every recorded point and
        summarized in the metadata record ``hapticfmu.timing``. ``live``: also serve every
        channel to Foxglove over WebSocket while the run goes on (see
        ``orchestrator.run_io.live_requests``). ``continues_from``: the state file a continued
        run started from, named in the metadata. ``keep_partial``: a run that fails still
        replaces ``path`` with the finalized file of the points it completed; else a failed
        run leaves ``path`` as it was. ``command_line``: recorded (default: ``sys.argv``)."""
        self.path = Path(path)
        self.command_line = list(command_line if command_line is not None else sys.argv)
        self.keep_partial = keep_partial
        self.selection = selection
        self.patterns = selection.patterns
        self.every = selection.every
        self.timing = timing
        self.live = live
        self.continues_from = continues_from
        self.requests: Requests | None = None  # what live clients ask to change
        self._tuner: Tuner | None = None
        # Started now, so that its start-up (~0.15 s: Python, numpy, the SDK) overlaps the
        # FMUs' instantiation instead of the closed loop; ``start`` sends it the header.
        self._proc: subprocess.Popen | None = subprocess.Popen(
            [sys.executable, "-m", "hapticfmu.results.sink", str(self.path)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )
        _enlarge_pipe(self._pipe().fileno())
        # Read as it comes: a pipe nobody reads blocks its writer at ~64 KB
        assert self._proc.stderr is not None  # (stderr=PIPE)
        self._stderr = StderrTail(self._proc.stderr)

    def _fields(self, system: System, signals: Signals) -> list[dict]:
        channels, matched = [], set()
        for ch in signals.channels:
            comp = system.components[ch.component]
            fields = []
            for i, name in enumerate(ch.port.names):
                hits = [p for p in self.patterns
                        if fnmatch.fnmatchcase(f"{ch.component}.{name}", p)]
                if hits:
                    matched.update(hits)
                    var = comp.variables[name]
                    fields.append({"name": name, "unit": var.unit or "",
                                   "description": var.description or "",
                                   "index": ch.offset + i})
            if fields:
                channels.append({"topic": f"/{ch.component}", "fields": fields,
                                 "schema_name": f"hapticfmu.{comp.model_description.modelName}"})
        unmatched = [p for p in self.patterns if p not in matched]
        if unmatched:
            raise ScenarioError(f"--record {','.join(unmatched)}: matches no output "
                                f"(outputs are COMPONENT.VARIABLE, e.g. plant.x)")
        return channels

    def make_tuner(self, system: System, allow_active: bool = False) -> Tuner:
        """The tuner that applies what live clients ask for (pass it to ``simulate``); its
        changes go into this file's ``hapticfmu.tuning`` record. ``allow_active``: a
        stiffness or damping may be set below 0."""
        self._tuner = Tuner(system, lambda: self.requests, self.applied, allow_active)
        return self._tuner

    def applied(self, values: dict[str, float]) -> None:
        """Tell the live view the values now in effect."""
        self._send(frames.encode_json(frames.APPLIED, values))

    def _live_header(self, system: System) -> dict | None:
        if self.live is None:
            return None
        table = self._tuner.tunables if self._tuner is not None else tunables(system)
        return {"host": self.live.host, "port": self.live.port,
                "name": f"hapticfmu {system.scenario.name}", "tunables": table.to_json()}

    def _extra_fields(self) -> tuple[tuple[str, str, str], ...]:
        return self.timing.FIELDS if self.timing is not None else ()

    def _timing_channel(self, offset: int) -> list[dict]:
        fields = [{"name": n, "unit": u, "description": d, "index": offset + i}
                  for i, (n, u, d) in enumerate(self._extra_fields())]
        return [{"topic": "/timing", "schema_name": "hapticfmu.Timing", "fields": fields}] \
            if fields else []

    def start(self, system: System, signals: Signals) -> None:
        self._system = system
        self._signals = signals
        self._started = _now()
        channels = self._fields(system, signals)
        scenario = system.scenario
        attachments = [(f"scenario/{scenario.name}.toml", "application/toml",
                        scenario.text.encode())]
        for name, comp in system.components.items():
            with zipfile.ZipFile(comp.fmu_path) as fmu:
                attachments.append((f"fmu/{name}/modelDescription.xml", "application/xml",
                                    fmu.read("modelDescription.xml")))
        header = {
            "start_ns": signals.start_ns, "step_ns": signals.step_ns,
            "row_width": 1 + len(signals.values) + len(self._extra_fields()),
            "channels": channels + self._timing_channel(len(signals.values)),
            "metadata": {PARAMETERS_METADATA: system.parameter_values()},
            "attachments": [{"name": n, "media_type": m, "data": base64.b64encode(d).decode()}
                            for n, m, d in attachments],
            "live": self._live_header(system),
            "keep_partial": self.keep_partial,
            "scene_hz": self.scene_hz,
        }
        self._send(frames.encode_json(frames.HEADER, header))
        self._pipe().flush()
        self._rows_per_block = self.ROWS_PER_BLOCK
        self._ready = False
        if self.timing is not None or self.live is not None:
            # Paced or live: the file is open and the server listening before the first
            # step, so the recording process's start-up never delays a step. Else its
            # start-up overlaps the loop, and ``finish`` checks it started.
            ready = self._wait_ready()
        if self.live is not None:
            stdout = self._running().stdout
            assert stdout is not None  # (stdout=PIPE)
            self.requests = Requests(stdout)
            if self.live.announce is not None:  # "ready ws://HOST:PORT"
                self.live.announce(ready.removeprefix(frames.READY[:-1]).decode().strip())
            # a live view sees a point ~10 ms after it is computed, not a block of 256 later
            self._rows_per_block = max(1, min(self.ROWS_PER_BLOCK,
                                              round(10_000_000 / signals.step_ns)))
        width = 1 + len(signals.values) + len(self._extra_fields())
        self._width_bytes = width * 8
        self._block = (ctypes.c_double * (self.ROWS_PER_BLOCK * width))()
        self._width = width
        self._rows = 0
        self._logs_sent = 0

    def _wait_ready(self) -> bytes:
        """The recording process's READY line; its error (e.g. "cannot write") if none."""
        stdout = self._running().stdout
        assert stdout is not None  # (stdout=PIPE)
        ready = stdout.readline()
        if not ready.startswith(frames.READY[:-1]):
            raise self._failure("failed")
        self._ready = True
        return ready

    def _running(self) -> subprocess.Popen:
        if self._proc is None:
            raise ResultsFileError(f"{self.path}: the recording process has finished")
        return self._proc

    def _pipe(self) -> IO[bytes]:
        pipe = self._running().stdin
        assert pipe is not None  # (stdin=PIPE)
        return pipe

    def _send(self, data: bytes) -> None:
        try:
            self._pipe().write(data)
        except (BrokenPipeError, OSError):
            raise self._failure("died") from None

    def _failure(self, what: str) -> ResultsFileError:
        """The recording process's own error when it raised one (it names the file and the
        cause: cannot write, disk full), else what became of it."""
        proc = self._running()
        proc.wait(timeout=600)  # (a hang guard: it finalizes the file first)
        text = self._stderr.lines()
        last = text[-1] if text else f"exit status {proc.returncode}"
        kind, sep, message = last.partition(": ")
        if sep and kind.endswith(ResultsWriteError.__name__):  # a full disk, an I/O error
            return ResultsWriteError(message)
        if sep and kind.endswith(ResultsFileError.__name__):
            return ResultsFileError(message)
        return ResultsFileError(f"{self.path}: the recording process {what}: {last}")

    def _flush(self) -> None:
        if self._rows:
            payload = bytes(memoryview(self._block).cast("B")[: self._rows * self._width_bytes])
            self._send(frames.encode(frames.BLOCK, payload))
            self._rows = 0
            if self.live is not None:  # now, not when the pipe's buffer is full
                self._pipe().flush()

    def _send_logs(self) -> None:
        log = self._signals.log
        if len(log) > self._logs_sent:
            self._flush()
            entries = [{"time_ns": m.time_ns, "level": LEVEL_OF_FMI_STATUS[min(m.status, 5)],
                        "name": m.component, "message": m.message}
                       for m in log[self._logs_sent:]]
            self._logs_sent = len(log)
            self._send(frames.encode_json(frames.LOG, entries))

    def row_tap(self) -> RowTap:
        """Our block, which the master fills: every ``every``-th point and a completed run's
        last, each row its k, the signals, and the pacer's values if paced."""
        extra = self.timing.values if self.timing is not None else None
        return RowTap(self._block, self._width, self._rows_per_block, self._filled,
                      every=self.every, extra=extra)

    def _filled(self, rows: int, last_k: int) -> None:
        self._rows = rows
        self._flush()
        self._send_logs()

    def record(self, k: int, time_ns: int) -> None:
        """Not called: the master writes this recorder's rows through its ``row_tap``."""
        raise TypeError("McapRecorder records through its row tap (the master calls row_tap)")

    def _metadata(self, result: RunResult) -> dict[str, str]:
        """The ``hapticfmu.run`` record: what ran, how it ended, with what."""
        system = self._system
        exp = system.experiment
        values = system.parameter_values()
        metadata = {
            "scenario": system.scenario.name,
            "scenario_source": system.scenario.source,
            "master": exp.master,
            "start_time_s": repr(exp.start_time),
            "stop_time_s": repr(exp.stop_time),
            "step_ns": str(self._signals.step_ns),
            "component_steps_ns": " ".join(
                f"{n}={c.decimation * self._signals.step_ns}"
                for n, c in system.components.items()),
            "steps_completed": str(result.steps),
            "end_time_ns": str(result.end_time_ns),
            "outcome": result.outcome,
            "verdict": result.verdict,
            "linear_verdict": result.linear_verdict,
            # (a target the system lacks, if any, is left out: the metadata never fails)
            "changes": " ".join(f"{target}={values[target]}"
                                for target in system.scenario.overridden if target in values),
            "record": ",".join(self.patterns),
            "record_every": str(self.every),
            "wall_clock_start": self._started,
            "wall_clock_end": _now(),
            "command_line": " ".join(self.command_line),
            "hapticfmu": hapticfmu.__version__,
            "fmpy": version("fmpy"),
            "pythonfmu": version("pythonfmu"),
            "foxglove_sdk": version("foxglove-sdk"),  # the MCAP writer
            "python": sys.version.split()[0],
            **_fmu_identities(system),
        }
        if self.continues_from is not None:  # its points are those after the saved one
            metadata["continues_from"] = str(self.continues_from)
            metadata["continues_from_step"] = str(result.start_step)
            metadata["continues_from_time_ns"] = str(
                self._signals.start_ns + result.start_step * self._signals.step_ns)
        return metadata

    def finish(self, result: RunResult) -> None:
        if self._proc is None:
            return
        completed = result.outcome == "completed"
        self._flush()
        self._send_logs()
        if not self._ready:
            self._wait_ready()
        metadata = self._metadata(result)
        keep = self.keep_partial or completed
        records = {}
        if self.timing is not None:
            records[TIMING_METADATA] = self.timing.stats().metadata()
        if self._tuner is not None:
            records[TUNING_METADATA] = self._tuner.metadata()
        self._send(frames.encode_json(frames.FINISH, {"metadata": metadata, "keep": keep,
                                                      "records": records}))
        proc, pipe = self._running(), self._pipe()
        self._proc = None
        pipe.close()
        if proc.wait(timeout=600) != 0:
            self._proc = proc
            raise self._failure("failed")


def _fmu_identities(system: System) -> dict[str, str]:
    """Each FMU's GUID (FMI 3: its instantiation token) and FMI version, by component."""
    described = {n: c.model_description for n, c in system.components.items()}
    return {"fmu_guids": " ".join(f"{n}={md.guid}" for n, md in described.items()),
            "fmi_versions": " ".join(f"{n}={md.fmiVersion}" for n, md in described.items())}
