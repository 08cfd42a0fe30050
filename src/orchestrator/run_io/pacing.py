"""Pacing a run to the wall clock: point t_k is released at T0 + k h / factor.

Deadlines are absolute (``CLOCK_MONOTONIC``, the clock ``time.monotonic_ns`` reads), so the
loop never drifts however long it runs: a late step does not push the later ones back. On
Linux the wait is ``clock_nanosleep(TIMER_ABSTIME)`` with the thread's timer slack lowered to
1 ns (the default 50 us would be added to every wake-up); elsewhere ``time.sleep``.

What is measured, per step k:

- lateness: how long after its deadline the step started [s] (the wake-up's delay, or how far
  behind the loop was);
- overrun: the loop was still busy with earlier steps at the deadline (it found itself behind,
  without sleeping); the longest run of consecutive overruns says how long it stayed behind;
- compute: how long the step that led to point k took, from point k-1's start to the wait for
  point k [s], and its slack, the period minus that (below zero: the step overran its budget).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import math
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

from ..errors import ScenarioError

_CLOCK_MONOTONIC, _TIMER_ABSTIME, _PR_SET_TIMERSLACK, _EINTR = 1, 1, 29, 4
SPIN_NS = 150_000  # wake this long before a deadline and wait for it awake
MIN_FACTOR = 1e-3  # slower than this, a 1 ms step would wait over a second
# Lateness histogram: 1 us bins up to 1 s, then bins 0.1 % wide up to ~4.7 months
_FINE = 1_000_000
_RATIO = 1.001
_COARSE = 16_000


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class Clock(Protocol):
    """Where a pacer reads the time and sleeps: ``now_ns()`` [ns], ``sleep_until(t_ns)``
    (False when a signal cut the sleep short). :class:`MonotonicClock` is the real one."""

    def now_ns(self) -> int: ...

    def sleep_until(self, t_ns: int) -> bool: ...


class MonotonicClock:
    """CLOCK_MONOTONIC: ``time.monotonic_ns`` and an absolute ``clock_nanosleep``."""

    def __init__(self) -> None:
        self.now_ns = time.monotonic_ns
        self.sleep_until = _absolute_sleep()


def _absolute_sleep():
    """``sleep_until(t_ns)`` on CLOCK_MONOTONIC."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(1), 0, 0, 0)
        nanosleep = libc.clock_nanosleep
        spec = _Timespec()

        def sleep_until(t_ns: int) -> bool:
            spec.tv_sec, spec.tv_nsec = divmod(t_ns, 1_000_000_000)
            # EINTR: a signal arrived; the caller decides whether to sleep on
            return nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(spec), None) != _EINTR
        return sleep_until

    def sleep_until_portable(t_ns: int) -> bool:
        time.sleep(max(0.0, (t_ns - time.monotonic_ns()) * 1e-9))
        return True
    return sleep_until_portable


def _bin(late_ns: int) -> int:
    if late_ns < 1_000_000_000:
        return late_ns // 1000
    return _FINE + min(int(math.log(late_ns * 1e-9) / math.log(_RATIO)), _COARSE - 1)


def _bin_start(index: int) -> float:
    """The lateness [s] where bin ``index`` starts."""
    return index * 1e-6 if index < _FINE else _RATIO ** (index - _FINE)


@dataclass(frozen=True)
class TimingStats:
    """A paced run's timing: lateness percentiles [s] (1 us resolution below 1 s, 0.1 %
    above, never above the maximum), the steps paced, overruns and the longest run of them,
    wall and simulated time [s]."""

    factor: float
    steps: int
    lateness_p50: float
    lateness_p99: float
    lateness_max: float
    overruns: int
    longest_overrun_run: int
    wall_seconds: float
    sim_seconds: float
    scheduler: str
    compute_p50: float = 0.0  # each step's compute time [s] (the first point has none)
    compute_p99: float = 0.0
    compute_max: float = 0.0
    slack_min: float = 0.0  # the period minus the longest compute time [s]

    def metadata(self) -> dict[str, str]:
        return {"factor": repr(self.factor), "steps": str(self.steps),
                "lateness_p50_s": repr(self.lateness_p50),
                "lateness_p99_s": repr(self.lateness_p99),
                "lateness_max_s": repr(self.lateness_max), "overruns": str(self.overruns),
                "longest_overrun_run": str(self.longest_overrun_run),
                "wall_seconds": repr(self.wall_seconds), "sim_seconds": repr(self.sim_seconds),
                "scheduler": self.scheduler, "compute_p50_s": repr(self.compute_p50),
                "compute_p99_s": repr(self.compute_p99), "compute_max_s": repr(self.compute_max),
                "slack_min_s": repr(self.slack_min)}

    def line(self) -> str:
        drift = (self.wall_seconds * self.factor / self.sim_seconds - 1) if self.sim_seconds \
            else 0.0
        return (f"paced x{self.factor:g}: {self.steps} points, lateness p50 "
                f"{self.lateness_p50 * 1e6:.0f} us, p99 {self.lateness_p99 * 1e6:.0f} us, max "
                f"{self.lateness_max * 1e6:.0f} us; compute p50 {self.compute_p50 * 1e6:.0f} us, "
                f"p99 {self.compute_p99 * 1e6:.0f} us, max {self.compute_max * 1e6:.0f} us, "
                f"slack min {self.slack_min * 1e6:.0f} us; {self.overruns} overruns (longest run "
                f"{self.longest_overrun_run}); wall {self.wall_seconds:.3f} s for "
                f"{self.sim_seconds:.3f} s simulated ({drift:+.3%})")


class Pacer:
    """Holds each step until its wall-clock deadline and measures how late it started.

    Lifecycle: ``begin`` once, before the first point; ``wait(k)`` before resolving each point
    k; ``stats`` at any time after. ``values`` holds the current step's (lateness [s], wall
    time since the first deadline [s]), for the ``/timing`` channel.
    """

    FIELDS = (("lateness", "s", "How long after its wall-clock deadline the step started"),
              ("wall", "s", "Wall-clock time of the step's start since the run's first step"),
              ("compute", "s", "How long the step to this point took (from the last point's "
               "start to this point's wait)"),
              ("slack", "s", "The period minus the compute time (below 0: over budget)"))

    def __init__(self, factor: float = 1.0, clock: Clock | None = None) -> None:
        """``clock``: the time's source (default: the monotonic clock; a test's own clock
        checks the schedule whatever the machine's load)."""
        if not (factor >= MIN_FACTOR and factor < float("inf")):
            raise ScenarioError(f"--realtime {factor:g}: the factor must be at least "
                                f"{MIN_FACTOR:g} (1 = real time, 0.5 = half speed)")
        self.factor = factor
        self.spin_ns = SPIN_NS
        self.scheduler = "SCHED_OTHER"  # see realtime_priority
        self.values = (ctypes.c_double * len(self.FIELDS))()
        clock = clock or MonotonicClock()
        self._now_ns, self._sleep_until = clock.now_ns, clock.sleep_until
        self._histogram = [0] * (_FINE + _COARSE)
        self._computed = [0] * (_FINE + _COARSE)  # the compute times, binned alike
        self._compute_max_ns = 0
        self._started_ns = 0  # the current point's start
        self._steps = self._overruns = self._run = self._longest = 0
        self._max_ns = 0
        self._t0 = 0
        self._period_ns = 0.0
        self._last_k = 0

    def begin(self, step_ns: int) -> None:
        self._period_ns = step_ns / self.factor
        self._t0 = self._now_ns() + round(self._period_ns)  # point 0: one period on

    def wait(self, k: int) -> bool:
        """Hold until step k's deadline: True, or False at once when a signal interrupted
        the sleep (the caller checks whether it asks the run to stop, and waits again)."""
        deadline = self._t0 + round(k * self._period_ns)
        now_ns = self._now_ns
        now = now_ns()
        computed = now - self._started_ns if self._steps else -1
        if now < deadline:
            self._run = 0
            if deadline - now > self.spin_ns and not self._sleep_until(deadline - self.spin_ns):
                return False
            while (now := now_ns()) < deadline:
                pass  # the last stretch awake: a wake-up from sleep is 50-100 us late
        else:  # still busy at the deadline
            self._overruns += 1
            self._run += 1
            self._longest = max(self._longest, self._run)
        late = now - deadline
        self._histogram[late // 1000 if late < 1_000_000_000 else _bin(late)] += 1
        self._max_ns = max(self._max_ns, late)
        self._steps += 1
        self._last_k = k
        self._started_ns = now
        values = self.values
        values[0], values[1] = late * 1e-9, (now - self._t0) * 1e-9
        if computed >= 0:
            self._computed[computed // 1000 if computed < 1_000_000_000 else _bin(computed)] += 1
            self._compute_max_ns = max(self._compute_max_ns, computed)
            values[2], values[3] = computed * 1e-9, (self._period_ns - computed) * 1e-9
        else:  # the first point: no step led to it
            values[2], values[3] = 0.0, self._period_ns * 1e-9
        return True

    def _percentile(self, q: float, computed: bool = False) -> float:
        histogram, most = ((self._computed, self._compute_max_ns) if computed else
                           (self._histogram, self._max_ns))
        target, seen = q * (self._steps - computed), 0
        for index, count in enumerate(histogram):
            seen += count
            if count and seen >= target:
                return min(_bin_start(index), most * 1e-9)
        return 0.0

    def stats(self) -> TimingStats:
        """The statistics of the steps paced so far; wall time is the last step's start since
        the first's [s], simulated time the same span's [s]."""
        sim = self._last_k * self._period_ns * self.factor * 1e-9
        return TimingStats(self.factor, self._steps, self._percentile(0.5),
                           self._percentile(0.99), self._max_ns * 1e-9, self._overruns,
                           self._longest, self.values[1], sim, self.scheduler,
                           self._percentile(0.5, True), self._percentile(0.99, True),
                           self._compute_max_ns * 1e-9,
                           (self._period_ns - self._compute_max_ns) * 1e-9)


@contextlib.contextmanager
def realtime_priority(pacer: Pacer, priority: int = 10) -> Iterator[None]:
    """Run the block with the process at real-time priority (Linux SCHED_FIFO), if allowed,
    so other processes' work does not delay a step; the policy is restored after. The pacer
    notes which scheduler it ran under. A paced loop sleeps most of each period, so it leaves
    the core to others between steps."""
    if not hasattr(os, "sched_setscheduler"):
        yield
        return
    # What exists now never needs collecting again: a full collection of a process with
    # numpy and the FMUs loaded took milliseconds in the middle of a paced run.
    gc.collect()
    gc.freeze()
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        pacer.scheduler = f"SCHED_FIFO {priority}"
    except OSError as exc:  # no CAP_SYS_NICE / RLIMIT_RTPRIO: paced all the same
        pacer.scheduler = f"SCHED_OTHER (SCHED_FIFO refused: {exc.strerror})"
        yield
        return
    try:
        yield
    finally:
        os.sched_setscheduler(0, policy, param)
