"""``hapticfmu jitter``: the Z-width under a random computation delay, through the FMUs (a
distribution over seeds) beside the jump-linear analysis."""

from __future__ import annotations

from enum import Enum
from typing import Annotated, Optional

import typer

from .app import Assignments, Table, app, out, print_json, reported


class Law(str, Enum):
    uniform = "uniform"
    two_point = "two-point"


@app.command()
def jitter(
    scenario: Annotated[Optional[str], typer.Argument(
        help="A 1-DOF multi-rate scenario: the DAC on the base step, the wall on its "
        "command_period (default: paper-jitter).")] = None,
    most: Annotated[Optional[float], typer.Option(
        "--max", help="Largest extra latency [samples of T], a whole number of fine steps "
        "(default: the scenario's zoh.jitter).")] = None,
    delay: Annotated[Optional[float], typer.Option(
        "--delay", help="Constant latency beneath it [samples of T] (default: the "
        "scenario's).")] = None,
    law: Annotated[Optional[Law], typer.Option(
        "--law", help="uniform over 0..max, or two-point: 0, or max with probability --late "
        "(default: the scenario's).")] = None,
    late: Annotated[Optional[float], typer.Option(
        "--late", help="The two-point law's probability of max.")] = None,
    runs: Annotated[int, typer.Option(
        "--runs", min=1, help="Seeds co-simulated (and Lyapunov products).")] = 8,
    seed: Annotated[int, typer.Option(
        "--seed", min=0, help="The first seed: zoh.jitter_seed = SEED .. SEED + RUNS - 1.")] = 1,
    cosim: Annotated[bool, typer.Option(
        "--cosim/--no-cosim", help="Also find each seed's K_max through the FMUs.")] = True,
    assignments: Assignments = None,
    as_json: Annotated[bool, typer.Option(
        "--json", help="Print the figures as one JSON object instead of a table.")] = False,
) -> None:
    """The Z-width under jitter: the largest stable K with a latency drawn per command.

    Through the FMUs, for each seed, the largest K whose co-simulated growth (the handle
    velocity's peak-to-peak over 2.5-3 s against 2-2.5 s) is below 1, by bisection to 1e-4;
    beside it the analysis of the same loop as a jump linear system: the mean-square
    boundary (Kronecker second moment), the almost-sure one (top Lyapunov exponent over as
    many seeded products of 20000 samples), and a constant delay at the law's mean and
    worst latency. Modelled without the DOB and velocity filters."""
    from ..core.changes import Changes
    from ..studies.jitter import jitter_zwidth, law_changes

    with reported():
        name = scenario or "paper-jitter"
        sets = Changes.from_assignments(assignments or [])
        base = [sets, law_changes(name, sets, most=most, delay=delay, late=late,
                                  law=None if law is None else list(Law).index(law))]
        result = jitter_zwidth(name, base, runs=runs, seed=seed, cosimulate=cosim)
        if as_json:
            print_json(_as_data(name, result))
            return
        _table(name, result)


def _as_data(name: str, result) -> dict:
    import numpy as np

    latency, a = result.loop.latency, result.analysis
    T = result.loop.loop.T
    K = list(result.K_max)
    return {
        "scenario": name, "T_s": T, "fine_steps_per_sample": latency.fine,
        "latency_fine_steps": list(latency.steps), "probabilities": list(latency.probabilities),
        "mean_latency_s": latency.mean * T / latency.fine,
        "worst_latency_s": latency.worst * T / latency.fine,
        "seeds": list(result.seeds), "cosimulated_K_max_N_per_m": K,
        "cosimulated_min_median_max_N_per_m": [min(K), float(np.median(K)), max(K)] if K else [],
        "cosimulated_rtol": result.rtol,
        "mean_square_K_max_N_per_m": a.mean_square, "almost_sure_K_max_N_per_m": a.almost_sure,
        "constant_delay_at_mean_K_max_N_per_m": a.at_mean,
        "constant_delay_at_worst_K_max_N_per_m": a.at_worst}


def _table(name: str, result) -> None:
    data = _as_data(name, result)
    T, fine = data["T_s"], data["fine_steps_per_sample"]
    steps = data["latency_fine_steps"]
    table = Table("K_max [N/m]", "how", title=(
        f"{name}: latency {steps[0] / fine:g}..{steps[-1] / fine:g} T "
        f"({len(steps)} values, mean {data['mean_latency_s'] / T:.3g} T), T = {T * 1e3:g} ms"))
    if result.seeds:
        low, median, high = data["cosimulated_min_median_max_N_per_m"]
        table.add_row(f"{low:.5g} / {median:.5g} / {high:.5g}",
                      f"through the FMUs, min / median / max of {len(result.seeds)} seeds "
                      f"({result.seeds[0]}..{result.seeds[-1]}), each to {result.rtol:g}")
    for key, how in (("mean_square", "mean-square (Kronecker second moment)"),
                     ("almost_sure", f"almost sure (Lyapunov, {result.runs} products of "
                                     "20000 samples)"),
                     ("constant_delay_at_mean", "a constant delay at the mean latency"),
                     ("constant_delay_at_worst", "a constant delay at the worst latency")):
        value = data[key + "_K_max_N_per_m"]
        if value != value:  # nan: the law straddles a sample
            table.add_row("-", how + ": not analysed, the law straddles a sample")
        else:
            table.add_row(f"{value:.5g}", how)
    out.print(table)
