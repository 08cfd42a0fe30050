"""A clock for the pacer alone: sleeping reaches its deadline at once, ``work`` takes its
time, and each reading advances ``tick_ns`` (the pacer's last stretch awake ends)."""

from __future__ import annotations


class VirtualClock:
    def __init__(self, tick_ns: int = 1000) -> None:
        self.t = 10**12
        self.tick_ns = tick_ns

    def now_ns(self) -> int:
        self.t += self.tick_ns
        return self.t

    def sleep_until(self, t_ns: int) -> bool:
        self.t = max(self.t, t_ns)
        return True

    def work(self, ns: int) -> None:
        self.t += ns
