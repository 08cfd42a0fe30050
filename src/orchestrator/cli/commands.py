"""Commands that run scenarios and handle their results."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated, Optional

import typer

from hapticfmu.results.errors import ResultsFileError

from ..errors import HapticFmuError, Interrupted, ScenarioError
from .app import (
    FMI_HELP,
    Assignments,
    Fmi,
    Master,
    Table,
    app,
    err,
    fmi_version,
    out,
    print_json,
    reported,
    stop_on_signals,
    warn,
)
from .paths import picture_kinds, writable_dir, writable_file
from .progress import shown
from .run_summary import KeptResult, Summary, report_run


@app.command()
def run(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name (see `hapticfmu scenarios`).")] = None,
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="MCAP file to write (default: SCENARIO-NAME.mcap).")] = None,
    assignments: Assignments = None,
    stop_time: Annotated[Optional[float], typer.Option(
        "--stop-time", help="Stop time in seconds (default: the scenario's).")] = None,
    master: Annotated[Optional[Master], typer.Option(
        "--master", help="Master algorithm (default: the scenario's).")] = None,
    fmi: Annotated[Optional[Fmi], typer.Option("--fmi", help=FMI_HELP)] = None,
    record: Annotated[Optional[list[str]], typer.Option(
        "--record", help="Record only these outputs: COMPONENT.VARIABLE patterns, comma "
        "separated or repeated, e.g. 'plant.*,wall.F' (default: every output).")] = None,
    record_every: Annotated[int, typer.Option(
        "--record-every", min=1, help="Record every N-th step (the last point always).")] = 1,
    keep_partial: Annotated[bool, typer.Option(
        "--keep-partial/--no-keep-partial",
        help="On failure or interrupt, still replace the output with the finalized file of the "
             "steps completed (else leave an existing output untouched).")] = True,
    realtime: Annotated[Optional[float], typer.Option(
        "--realtime", help="Pace the loop to the wall clock: FACTOR 1 (the default when "
        "given alone) is real time, 0.5 half speed, at least 0.001. Without --stop-time the run "
        "goes on until Ctrl-C (exit 0; SIGTERM: 143).")] = None,
    live: Annotated[Optional[str], typer.Option(
        "--live", help="Also stream every recorded signal to Foxglove over WebSocket while "
        "the run goes on, at HOST:PORT (default when given alone: 127.0.0.1:8765; port 0 "
        "picks a free one); its parameters panel tunes the wall's K and B, the controller's "
        "Bc and the DOB's cut-off.")] = None,
    save_state: Annotated[Optional[Path], typer.Option(
        "--save-state", help="Save the run's whole state (every FMU's and the master's) to "
        "FILE at the time --at gives; the run goes on to its stop time.")] = None,
    at: Annotated[Optional[float], typer.Option(
        "--at", help="When --save-state saves [s]: a point of the slowest component's grid "
        "(its step times a whole number, from the start time).")] = None,
    from_state: Annotated[Optional[Path], typer.Option(
        "--from-state", help="Continue the run saved in FILE by --save-state, to the stop time "
        "(the saved run's, or --stop-time); --set then takes tunable parameters only. The "
        "recording holds the points after the saved time (default output: "
        "SCENARIO-NAME-continued.mcap).")] = None,
    allow_active: Annotated[bool, typer.Option(
        "--allow-active", help="Let live changes take a stiffness or damping below 0 (an "
        "active element, which adds energy); the FMUs' declared ranges still hold.")] = False,
    scene_rate: Annotated[float, typer.Option(
        "--scene-rate", min=0.0, help="Draw the device as a 3D scene (/tf, /scene: Foxglove's "
        "3D panel) at most HZ times a simulated second; 0: no scene.")] = 60.0,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the summary as one JSON object instead (docs/commands.md: "
        "its fields).")] = False,
) -> None:
    """Run a scenario (default: paper-proposed) and record every signal to MCAP."""
    from ..run_io.live_requests import parse_address
    from ..run_io.pacing import Pacer, realtime_priority
    from ..run_io.recorder import McapRecorder, Selection
    from ..run_io.verdict import StabilityWatch
    from ..runner import run_system

    with reported():
        _check_outputs(output, save_state, at)
        pacer = Pacer(realtime) if realtime is not None else None
        streaming = parse_address(live, _announcer(as_json)) if live is not None else None
        open_ended = pacer is not None and stop_time is None
        system, saved, resume = _prepared(scenario, assignments or [], from_state, stop_time=(
            OPEN_ENDED_S if open_ended else stop_time), master=master.value if master else
            None, fmi=fmi_version(fmi))
        warn(system)
        path = output or Path(f"{system.scenario.name}{'-continued' if saved else ''}.mcap")
        kept = KeptResult()
        try:
            with stop_on_signals() as (stop, reason):
                recorder = McapRecorder(path, Selection(record or ["*"], record_every),
                                        timing=pacer, live=streaming,
                                        continues_from=from_state, keep_partial=keep_partial)
                recorder.scene_hz = scene_rate
                tuner = recorder.make_tuner(system, allow_active) if streaming else None
                save = _save_point(system, save_state, at, tuner, saved, resume)
                with realtime_priority(pacer) if pacer else contextlib.nullcontext():
                    watch = StabilityWatch(tuned=lambda: bool(tuner and tuner.events))
                    result = run_system(system, [watch, recorder, kept], stop=stop,
                                        stop_reason=reason, pace=pacer, tune=tuner,
                                        save=save, resume=resume)
        except HapticFmuError as exc:
            if kept.result is None:  # stopped before the run began
                raise
            ended = (f"stopped by {exc.signal_name}" if isinstance(exc, Interrupted)
                     else kept.result.outcome.split(":")[0])  # the error line says why
            report_run(system, kept.result, path, Summary(pacer, ended, keep_partial, as_json))
            if not (open_ended and isinstance(exc, Interrupted) and exc.signal_name == "SIGINT"):
                raise  # (Ctrl-C is how an open-ended run ends; SIGTERM: 143)
            return
        state = (f"{save_state} (t = {at:g} s)" if save is not None and result.steps >= save.k
                 else None)
        report_run(system, result, path, Summary(pacer, as_json=as_json, state=state))


def _check_outputs(output, save_state, at) -> None:
    """The run's files writable, before anything is built or run."""
    writable_file(output, "-o")
    if output is None:  # SCENARIO-NAME.mcap, here
        writable_dir(Path.cwd(), "-o")
    writable_file(save_state, "--save-state")
    if (save_state is None) != (at is None):
        raise ScenarioError("--save-state FILE and --at SECONDS go together")


def _prepared(scenario, assignments, from_state, **experiment):
    """The run's System, and with --from-state the saved run and how to resume it."""
    from ..runner import prepare

    if from_state is None:
        return prepare(scenario, assignments, **experiment), None, None
    from ..run_io.run_state import continued, read

    saved = read(from_state)
    system, resume = continued(saved, scenario, assignments, **experiment)
    return system, saved, resume


def _save_point(system, path, at, tuner, saved, resume):
    """The run's save point (None without --save-state); a live tuner of a continued run
    starts from the values in effect when it was saved."""
    from ..run_io.run_state import save_at

    if tuner is not None and saved is not None:
        tuner.values.update({k: float(v) for k, v in saved.manifest["tunables"].items()})
        tuner.values.update(resume.tunings)
    return save_at(system, at, path, tuner) if path is not None else None


def _announcer(as_json: bool):
    """Where the live address is said: stdout, or stderr when stdout is JSON."""
    console = err if as_json else out

    def announce(url: str) -> None:
        console.print(f"live: {url} (Foxglove: open connection, Foxglove WebSocket)")
        console.file.flush()

    return announce


OPEN_ENDED_S = 1e7  # a paced run without --stop-time: ~116 days, i.e. until stopped


@app.command()
def check(
    scenario: Annotated[Optional[str], typer.Argument(
        help="Scenario file or built-in name.")] = None,
    assignments: Assignments = None,
    fmi: Annotated[Optional[Fmi], typer.Option("--fmi", help=FMI_HELP)] = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print what was checked as one JSON object instead.")] = False,
) -> None:
    """Validate a scenario against its FMUs without running it."""
    from ..runner import prepare

    with reported():
        system = prepare(scenario, assignments or [], fmi=fmi_version(fmi))
        warn(system)
        exp = system.experiment
        if as_json:
            print_json({"source": system.scenario.source, "scenario": system.scenario.name,
                        "components": list(system.components),
                        "connections": len(system.connections), "master": exp.master,
                        "step_s": exp.step, "start_time_s": exp.start_time,
                        "stop_time_s": exp.stop_time,
                        "evaluation_order": list(system.evaluation_order),
                        "warnings": list(system.warnings)})
            return
        out.print(f"{system.scenario.source}: ok: {len(system.components)} components, "
                  f"{len(system.connections)} connections, {exp.master}, step "
                  f"{exp.step:g} s, {exp.start_time:g} to {exp.stop_time:g} s; "
                  f"evaluation order {' -> '.join(system.evaluation_order)}")


@app.command()
def build(
    output: Annotated[Optional[Path], typer.Option(
        "-o", "--output", help="Also copy the FMUs into this directory.")] = None,
    fmi: Annotated[Fmi, typer.Option(
        "--fmi", help="FMI version of the FMUs: 2 (FMI 2.0) or 3 (FMI 3.0).")] = Fmi.two,
) -> None:
    """Build every component FMU (cached: unchanged sources are not rebuilt)."""
    from ..studies.progress import each
    from ..supply.build import BUILTIN_FMUS, build_all

    with reported():
        writable_dir(output, "-o")
        with shown():
            built = [build_all([key], out_dir=output, fmi=int(fmi.value))
                     for key in each(f"FMI {fmi.value} FMUs", BUILTIN_FMUS)]
        for paths in built:
            for key, path in paths.items():
                out.print(f"{key:11s} {path}")


@app.command()
def scenarios(
    show: Annotated[Optional[str], typer.Option(
        "--show", help="Print this built-in scenario's TOML (to copy and edit).")] = None,
) -> None:
    """List the built-in scenarios, or print one."""
    from ..core.scenario import builtin_names, load_scenario

    with reported():
        if show is not None:
            out.print(load_scenario(show).text, markup=False, end="")
            return
        for name in builtin_names():
            out.print(f"{name:16s} {load_scenario(name).spec.description}")


@app.command()
def inspect(
    file: Annotated[Path, typer.Argument(help="An MCAP file written by `hapticfmu run`.")],
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the same as one JSON object instead.")] = False,
) -> None:
    """Show the channels, counts, time range and metadata of a results file."""
    from hapticfmu.results import summarize

    with reported():
        info = summarize(file)
        span_ns = info["end_ns"] - info["start_ns"]
        for ch in info["channels"]:
            ch["rate_hz"] = (ch["messages"] - 1) * 1e9 / span_ns \
                if span_ns > 0 and ch["messages"] > 1 else None
        if as_json:
            print_json({"file": str(file), "outcome": info["metadata"].get(
                "hapticfmu.run", {}).get("outcome"), "start_time_s": info["start_ns"] / 1e9,
                "end_time_s": info["end_ns"] / 1e9, **info})
            return
        table = Table(title=str(file))
        widest = max((len(ch["schema"]) for ch in info["channels"]), default=0)
        for header in ("topic", "schema", "messages", "rate [Hz]", "fields"):
            # only the fields wrap: the others keep their width whatever the terminal's
            table.add_column(header, no_wrap=header != "fields",
                             min_width=widest if header == "schema" else None)
        for ch in info["channels"]:
            rate = f"{ch['rate_hz']:.6g}" if ch["rate_hz"] is not None else "-"
            table.add_row(ch["topic"], ch["schema"], str(ch["messages"]), rate,
                          ", ".join(ch["fields"]))
        out.print(table)
        run = info["metadata"].get("hapticfmu.run", {})
        if run:
            out.print(f"outcome: {run.get('outcome', '?')}", markup=False)
        out.print(f"time: {info['start_ns'] * 1e-9:g} s to {info['end_ns'] * 1e-9:g} s "
                  f"({span_ns * 1e-9:g} s), {info['messages']} messages")
        for name, data in info["metadata"].items():
            out.print(f"[bold]{name}[/bold]")
            for key, value in data.items():
                out.print(f"  {key} = {value}", markup=False)
        if info["attachments"]:
            out.print("attachments: " + ", ".join(info["attachments"]))


@app.command()
def export(
    file: Annotated[Path, typer.Argument(help="An MCAP file written by `hapticfmu run`.")],
    csv_dir: Annotated[Path, typer.Option("--csv", help="Write one CSV per component here.")],
) -> None:
    """Export a results file as CSV tables: one per component, and log.csv when the FMUs
    logged anything."""
    from hapticfmu.results import read
    from hapticfmu.results.export import to_csv

    with reported():
        writable_dir(csv_dir, "--csv")
        for path in to_csv(read(file), csv_dir):
            out.print(str(path))


_PLOTTED = ("plant.x", "operator.F", "wall.F", "zoh.F", "dob.d_hat")  # or their 6-DOF names


@app.command()
def plot(
    file: Annotated[Path, typer.Argument(help="An MCAP file written by `hapticfmu run`.")],
    signals: Annotated[Optional[list[str]], typer.Argument(
        help="COMPONENT.VARIABLE patterns (default: plant.x and the forces; their x axis in "
        "a 6-DOF recording).")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG to write.")] = Path(
        "plot.png"),
    time_window: Annotated[Optional[tuple[float, float]], typer.Option(
        "--time", help="Only from START to END [s].")] = None,
    scene: Annotated[bool, typer.Option(
        "--scene", help="Draw the device's 3D scene instead, as recorded at the last drawn "
        "point (of --time's window).")] = False,
) -> None:
    """Plot recorded signals against time, one axis per unit, or the device in 3D."""
    from hapticfmu.models.axis_names import one_dof_names
    from hapticfmu.results import read
    from hapticfmu.results.export import plot as plot_signals
    from hapticfmu.results.export import select

    with reported():
        writable_file(output, "-o", picture_kinds())
        if time_window is not None and not time_window[0] < time_window[1]:
            raise ScenarioError(f"--time {time_window[0]:g} {time_window[1]:g}: START must be "
                                "before END")
        rec = read(file)
        _check_window(time_window, rec.time)
        if scene:
            out.print(str(_draw_scene(file, rec, output, time_window)))
            return
        patterns = signals or [name for default in _PLOTTED for name in one_dof_names(default)
                               if name in rec]
        if not patterns:
            raise ResultsFileError(f"{file}: records none of the default signals "
                                   f"({', '.join(_PLOTTED)}); name some: hapticfmu plot FILE "
                                   f"COMPONENT.VARIABLE ... (recorded: {', '.join(rec)})")
        try:
            keys = select(rec, patterns)
        except ResultsFileError as exc:
            raise ResultsFileError(f"{file}: {exc}") from None
        run = rec.metadata.get("hapticfmu.run", {})
        title = run.get("scenario", file.stem)
        if run.get("changes"):
            title += f" ({run['changes']})"
        out.print(str(plot_signals(rec, keys, output, title, time_window)))




def _draw_scene(file: Path, rec, output: Path, window) -> Path:
    """The scene at the last point drawn (in the window), as recorded on /tf and /scene."""
    from hapticfmu.results.scene_reader import draw_scene, read_scene

    frames = [f for f in read_scene(file)
              if window is None or window[0] <= f.time_ns * 1e-9 <= window[1]]
    if not frames:
        raise ResultsFileError(f"{file}: holds no 3D scene" + (" in the window" if window
                               else " (recorded with --scene-rate 0)"))
    scenario = rec.metadata.get("hapticfmu.run", {}).get("scenario", file.stem)
    return draw_scene(frames[-1], output, f"{scenario} at t = {frames[-1].time_ns * 1e-9:g} s")


def _check_window(window, time) -> None:
    """A window that holds no recorded point is refused, not drawn as empty axes."""
    if window is None or not len(time):
        return
    if window[0] > time[-1] or window[1] < time[0]:
        raise ScenarioError(f"--time {window[0]:g} {window[1]:g}: outside the recording "
                            f"({time[0]:g} to {time[-1]:g} s)")
