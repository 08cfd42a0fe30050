"""What ``hapticfmu run`` says at its end, whatever stopped the run: one grammar.

Every run ends with its steps (the count of its metadata's ``steps_completed``), how paced
it was, its final values, a ``verdict:`` line (warnings stay on stderr), the linear model's
word where there is one, and its ``results:`` line; an error that stopped the run follows
on stderr."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .app import err, out, print_json


class KeptResult:
    """An observer that keeps the run's result, which a failed run's exception does not
    carry (it is finished after the watch and the recorder, so it sees their words)."""

    result = None

    def start(self, system, signals) -> None:
        pass

    def record(self, k: int, time_ns: int) -> None:
        pass

    def finish(self, result) -> None:
        self.result = result


@dataclass(frozen=True)
class Summary:
    """How a run's end is told. ``ended``: what stopped a run before its stop time
    ("stopped by SIGINT", "diverged"); ``written``: whether the output holds its points
    (--no-keep-partial leaves an output alone when the run fails); ``state``: the state file
    saved, and when."""

    pacer: Any = None
    ended: str = ""
    written: bool = True
    as_json: bool = False
    state: str | None = None


def report_run(system, result, path: Path, how: Summary) -> None:
    """The run's summary on stdout: text, or one JSON object (``run_json``)."""
    verdict = result.verdict or "not judged: no plant position recorded"
    if verdict.startswith("unstable") and not how.ended:  # (an error line follows one that was)
        err.print(f"hapticfmu: warning: the loop is {verdict}", markup=False)
    if how.as_json:
        print_json(run_json(system, result, path, how))
        return
    out.print(_steps_line(system, result, how.ended), markup=False)
    if how.pacer is not None and how.pacer.stats().steps:
        out.print(how.pacer.stats().line(), markup=False)
    if result.final:
        out.print(f"final: {_finals(system, result)}", markup=False)
    out.print(f"verdict: {verdict}", markup=False)
    if result.linear_verdict:
        out.print(f"linear model: {result.linear_verdict}", markup=False)
    out.print(f"results: {path}" if how.written else
              f"results: none (--no-keep-partial: {path} not replaced)", markup=False)
    if how.state:
        out.print(f"state: {how.state}", markup=False)


def run_json(system, result, path: Path, how: Summary) -> dict[str, Any]:
    """The summary's numbers at full precision (docs/commands.md lists the fields)."""
    exp = system.experiment
    began = exp.start_time + result.start_step * exp.step
    end = result.end_time_ns / 1e9
    timing = None
    if how.pacer is not None and how.pacer.stats().steps:
        timing = dataclasses.asdict(how.pacer.stats())
        timing["points"] = timing.pop("steps")  # points paced: t_0 .. t_steps
    return {
        "scenario": system.scenario.name, "steps": result.steps - result.start_step,
        "steps_completed": result.steps, "start_time_s": began, "end_time_s": end,
        "step_s": exp.step, "master": exp.master, "outcome": result.outcome,
        "wall_seconds": result.wall_seconds,
        "loop_seconds": result.loop_seconds if not how.ended else None,
        "real_time_factor": (end - began) / max(result.loop_seconds, 1e-12)
        if not how.ended else None,
        "final": dict(result.final), "verdict": result.verdict or None,
        "linear_verdict": result.linear_verdict or None,
        "timing": timing,
        "results": str(path) if how.written else None, "state": how.state}


def _steps_line(system, result, ended: str) -> str:
    exp = system.experiment
    began = exp.start_time + result.start_step * exp.step
    steps = result.steps - result.start_step
    since = f" from t = {began:g} s" if result.start_step else ""
    head = (f"{system.scenario.name}: {steps} steps{since} of {exp.step * 1e3:g} ms "
            f"({exp.master}) in {result.wall_seconds:.2f} s")
    if ended:
        return f"{head}, to t = {result.end_time_ns * 1e-9:g} s; {ended}"
    rate = (result.end_time_ns * 1e-9 - began) / max(result.loop_seconds, 1e-12)
    return f"{head}; closed loop {result.loop_seconds:.2f} s = {rate:.1f}x real time"


def _finals(system, result) -> str:
    from ..core.roles import Role, signal

    shown = [signal(system, role, variable) for role, variable in (
        (Role.OPERATOR, "F"), (Role.WALL, "F"), (Role.DOB, "d_hat"), (Role.PLANT, "x"),
        (Role.PLANT, "v"))]
    return ", ".join(f"{k} = {result.final[k]:.6g}" for k in shown if k in result.final)
