"""The report's jitter section: the Z-width under a random computation delay, from the
jump-linear analysis alone (the co-simulated distribution over seeds takes a minute a law:
docs/analysis.md gives it, with its command)."""

from __future__ import annotations

from hapticfmu.analysis import LoopParams
from hapticfmu.analysis.jitter import boundaries, two_point, uniform

from .report_text import markdown_table

FINE = 10  # fine steps a sample, as paper-jitter
LAWS = {"uniform 0..0.5 T": uniform(5, FINE),
        "two-point: 0.9 T with p = 0.1": two_point(9, 0.1, FINE)}


def jitter_section() -> list[str]:
    """K_max at B = 1 for each law: mean-square, almost-sure, the constant delay's."""
    rows = []
    for name, law in LAWS.items():
        b = boundaries(LoopParams(), law, runs=4, seed=1)
        rows.append([name, f"{b.mean_square:.1f}", f"{b.almost_sure:.1f}",
                     f"{b.at_mean:.1f} ({law.mean / FINE:.3g} T)",
                     f"{b.at_worst:.1f} ({law.worst / FINE:.3g} T)"])
    lines = ["## Jitter", "",
             "A computation delay drawn afresh for every command (the ZOH/DAC's `jitter`), "
             "i.i.d., makes the sampled loop a jump linear system s_k+1 = A_j s_k. K_max "
             "[N/m] at B = 1 N s/m, T = 1 ms: mean-square (the spectral radius of "
             "sum_j p_j A_j (x) A_j below 1), almost sure (the top Lyapunov exponent of 4 "
             "seeded products of 20000 samples below 0) and a constant delay at the law's "
             "mean and worst latency:", ""]
    lines += markdown_table(["latency law", "mean-square", "almost sure",
                             "constant at the mean", "constant at the worst"], rows)
    return lines + ["", "Jitter costs the Z-width its mean delay, not its worst. Through the "
                    "FMUs, each seed's K_max: `hapticfmu jitter --max 0.5 --runs 8 --seed 1`.",
                    ""]
