"""What ``hapticfmu run`` says at its end, whatever stopped the run: one grammar.

Every run ends with its steps (the count of its metadata's ``steps_completed``), how paced
it was, its final values, a ``verdict:`` line (warnings stay on stderr), the linear model's
word where there is one, and its ``results:`` line; an error that stopped the run follows
on stderr."""

from __future__ import annotations

from pathlib import Path

from .app import err, out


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


def report_run(system, result, path: Path, pacer=None, ended: str = "",
               written: bool = True) -> None:
    """The run's summary on stdout. ``ended``: what stopped a run before its stop time
    ("stopped by SIGINT", "diverged: ..."); ``written``: whether ``path`` holds its points
    (--no-keep-partial leaves an output alone when the run fails)."""
    out.print(_steps_line(system, result, ended), markup=False)
    if pacer is not None and pacer.stats().steps:
        out.print(pacer.stats().line(), markup=False)
    if result.final:
        out.print(f"final: {_finals(system, result)}", markup=False)
    verdict = result.verdict or "not judged: no plant position recorded"
    if verdict.startswith("unstable") and not ended:  # (an error line follows one that was)
        err.print(f"hapticfmu: warning: the loop is {verdict}", markup=False)
    out.print(f"verdict: {verdict}", markup=False)
    if result.linear_verdict:
        out.print(f"linear model: {result.linear_verdict}", markup=False)
    out.print(f"results: {path}" if written else
              f"results: none (--no-keep-partial: {path} not replaced)", markup=False)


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
