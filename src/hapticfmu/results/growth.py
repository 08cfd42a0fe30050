"""Whether a recorded loop is unstable: the growth of its velocity, read from the samples.

Used for a run's verdict (``hapticfmu run`` warns of an unstable loop) and for a sweep's
``stable`` metric.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Growth:
    """The verdict on one signal: growing or not, and what was seen."""

    growing: bool
    how: str  # "oscillation", "runaway" or "" (not growing)
    first: float = 0.0  # the size it grew from (a swing, or |v| [signal units])
    last: float = 0.0  # and to, at the end of the run

    def describe(self, name: str, unit: str = "") -> str:
        """``"plant.v oscillates with a growing amplitude: |plant.v| up to 0.31 m/s ..."``."""
        if not self.growing:
            return f"{name} does not grow"
        unit = f" {unit}" if unit else ""
        if self.how == "oscillation":
            return (f"{name} oscillates with a growing amplitude: |{name}| up to "
                    f"{self.first:.3g}{unit} after the run's first quarter, {self.last:.3g}"
                    f"{unit} at its end")
        return (f"{name} runs away: |{name}| rose from {self.first:.3g}{unit} to "
                f"{self.last:.3g}{unit}")


BLOCKS = 6  # the last three quarters of the run, cut into this many blocks
MIN_RISE = 0.01  # the least growth over those blocks read as growth (1 %)
NOISE = 4.0  # and it must stand this many times above the blocks' scatter about the trend
STEADY_PERIOD = 0.2  # an unstable mode keeps its frequency; a chirp's response does not


def _slope(e: np.ndarray, s: np.ndarray) -> float:
    return float(np.polyfit(e, s, 1)[0]) if len(e) >= 2 and np.ptp(e) > 0 else 0.0


def _blocks(u: np.ndarray, at: np.ndarray, turns: np.ndarray, n: int, start: int):
    """(centre time, amplitude, mean half-period, largest |u|) of each block of the record
    from sample ``start`` on.

    The amplitude is read with the discrete Teager-Kaiser energy of the first differences
    d_k: for d_k = A r^k sin(w k + phi), d_k^2 - d_{k-1} d_{k+1} = A^2 r^{2k} sin^2 w exactly,
    whatever the sampling phase (a sampled extremum wanders with it) and the signal's offset.
    None where a block holds less than one half-period."""
    d = np.diff(u)
    energy = d[1:-1] ** 2 - d[:-2] * d[2:]
    edges = np.linspace(start, n, BLOCKS + 1)
    # each block [lo, hi) as slices: at, and so the turns' and the energy terms' record
    # indices (at[2:-1]), increase
    at_turns, at_sample, at_all = (np.searchsorted(a, edges) for a in (at[turns], at[2:-1], at))
    rows = []
    for b, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        inside = turns[at_turns[b]:at_turns[b + 1]]
        terms = energy[at_sample[b]:at_sample[b + 1]]
        if len(inside) < 2 or not len(terms):
            return None
        rows.append((0.5 * (lo + hi) / n, math.sqrt(max(float(terms.mean()), 0.0)),
                     float(np.mean(np.diff(at[inside]))),
                     float(np.abs(u[at_all[b]:at_all[b + 1]]).max())))
    return np.array(rows)


def _period_changed(blocks: np.ndarray) -> bool:
    half = BLOCKS // 2
    periods = blocks[:half, 2].mean(), blocks[half:, 2].mean()
    return abs(periods[1] / periods[0] - 1.0) >= STEADY_PERIOD


def _oscillation(blocks: np.ndarray | None, scale: float,
                 keeps_rate: float = 0.5) -> Growth | None:
    """Growing oscillation over the blocks (see ``growth``), or None; ``keeps_rate``: how
    fast the second half must rise against the first."""
    if blocks is None:
        return None
    e, s = blocks[:, 0], np.log(blocks[:, 1] + 1e-12 * scale)
    trend = np.polyfit(e, s, 1)
    scatter = float(np.std(s - np.polyval(trend, e)))
    rise = float(trend[0]) * float(e[-1] - e[0])
    half = BLOCKS // 2
    early, late = _slope(e[:half + 1], s[:half + 1]), _slope(e[half - 1:], s[half - 1:])
    if (rise > max(MIN_RISE, NOISE * scatter) and late >= keeps_rate * early
            and not _period_changed(blocks)):
        return Growth(True, "oscillation", float(blocks[0, 3]), float(blocks[-1, 3]))
    return None


def growth(v: np.ndarray) -> Growth:
    """Unstable if the signal's oscillation grows without levelling off, or it runs away
    without oscillating.

    Oscillation: the last three quarters of the run cut into six blocks, the amplitude of
    each (its Teager-Kaiser energy, see ``_blocks``) and the logarithm of those fitted by a
    line in time. Growing if the line rises by more than 1 % and by more than four times the blocks'
    scatter about it, its second half rises at least half as fast as its first (exponential
    growth keeps its rate; a resonance building up to its steady amplitude slows down), and
    the oscillation keeps its period within 20 % (an unstable mode does; the response of a
    stable loop to a chirp nearing its resonance grows while its period shrinks). Running
    away: over the last quarter |v| rises ever faster, above anything before it (a
    first-order approach to a constant decelerates). Where the period changed over those
    blocks (a mode of another period took over from a decaying transient), the last half is
    judged alone, its second half rising at least 0.8 times as fast as its first. A held
    signal (a component stepping slower than the record) is read at its changes.

    Parameters
    ----------
    v : ndarray
        The samples of one signal (a handle velocity), one per step.

    Returns
    -------
    Growth
        Not growing for fewer than 16 samples or a signal that stays at 0. ``first`` and
        ``last`` are the largest |v| of the first and the last block.
    """
    v = np.asarray(v, dtype=float)
    n = len(v)
    scale = float(np.abs(v).max()) if n else 0.0
    if n < 16 or not scale > 1e-12:
        return Growth(False, "")
    at = np.flatnonzero(np.r_[True, np.diff(v) != 0.0])  # where a held signal changes
    u = v[at]
    d = np.diff(u)
    turns = np.flatnonzero(d[1:] * d[:-1] < 0) + 1  # the samples where v turns
    blocks = _blocks(u, at, turns, n, n // 4)
    seen = _oscillation(blocks, scale)
    if seen is None and blocks is not None and _period_changed(blocks):
        # A mode of another period took over: it may have only just risen above a decaying
        # transient. Its growth alone, over the last half, must keep its rate closely.
        seen = _oscillation(_blocks(u, at, turns, n, n // 2), scale, keeps_rate=0.8)
    if seen is not None:
        return seen
    tail = np.abs(u[at >= 3 * n // 4])
    rise_ = np.diff(tail)
    if (len(rise_) >= 2 and tail[-1] > np.abs(v[:3 * n // 4]).max() and (rise_ > 0).all()
            and (np.diff(rise_) > 0).all()):
        return Growth(True, "runaway", float(tail[0]), float(tail[-1]))
    return Growth(False, "")
