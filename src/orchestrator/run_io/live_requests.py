"""A run watched live in Foxglove: where its server listens, and the changes a client asks for.

The server itself runs in the recording process (``hapticfmu.results.live``), on the channels
of the file. What a client asks to change comes back to the run process as request lines on
that process's stdout; :class:`Requests` reads them on a thread and the loop takes them
between two steps (``orchestrator.run_io.tuning``).
"""

from __future__ import annotations

import collections
import json
import re
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO

from ..errors import ScenarioError

DEFAULT_ADDRESS = "127.0.0.1:8765"
_ADDRESS = re.compile(r"^(?:(?P<host>[\w.\-]+|\[[0-9a-fA-F:]+\]):)?(?P<port>\d{1,5})$")
_REQUEST = b"set "  # hapticfmu.results.live.REQUEST


@dataclass(frozen=True)
class LiveOptions:
    """Serve the run live: ``host`` and ``port`` (0: any free port); ``announce`` is called
    with the server's ``ws://`` URL once it listens, before the first step."""

    host: str = "127.0.0.1"
    port: int = 8765
    announce: Callable[[str], None] | None = None


def looks_like_address(text: str) -> bool:
    return _ADDRESS.match(text) is not None


def parse_address(text: str, announce: Callable[[str], None] | None = None) -> LiveOptions:
    """``HOST:PORT`` or ``PORT`` as :class:`LiveOptions`; a bad one names ``--live``."""
    match = _ADDRESS.match(text)
    if match is None or int(match["port"]) > 65535:
        raise ScenarioError(f"--live {text}: expected HOST:PORT or PORT (e.g. "
                            f"{DEFAULT_ADDRESS}; port 0 picks a free one)")
    return LiveOptions(match["host"] or "127.0.0.1", int(match["port"]), announce)


def reader_thread(target: Callable[[], None], name: str) -> threading.Thread:
    """A daemon thread that reads a pipe, started, with SIGINT and SIGTERM blocked in it: a
    signal then always reaches the main thread, and interrupts its sleep (the pacer's)."""

    def run() -> None:
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        target()

    thread = threading.Thread(target=run, daemon=True, name=name)
    thread.start()
    return thread


class StderrTail:
    """The last lines a process wrote on ``stream`` (its stderr), read as they come."""

    def __init__(self, stream: IO[bytes], keep: int = 50) -> None:
        self._lines: collections.deque[bytes] = collections.deque(maxlen=keep)
        self._thread = reader_thread(lambda: self._lines.extend(stream), "hapticfmu-stderr")

    def lines(self, timeout: float = 60.0) -> list[str]:
        """Its lines, once the stream ended (the process exited), or after ``timeout`` [s]."""
        self._thread.join(timeout)
        return [line.decode(errors="replace").rstrip() for line in list(self._lines)
                if line.strip()]


class Requests:
    """Changes clients asked for, read from the recording process's stdout on a thread.

    ``take()`` empties the queue: ``{"component.parameter": value}``, later requests winning.
    """

    def __init__(self, stream: IO[bytes]) -> None:
        self._queue: collections.deque[dict[str, float]] = collections.deque()
        self._thread = reader_thread(lambda: self._read(stream), "hapticfmu-live-requests")

    def _read(self, stream: IO[bytes]) -> None:
        for line in stream:  # ends when the recording process closes its stdout (exits)
            if line.startswith(_REQUEST):
                try:
                    self._queue.append({str(k): float(v) for k, v in
                                        json.loads(line[len(_REQUEST):]).items()})
                except (ValueError, TypeError, AttributeError):
                    continue  # (the server sends only what it checked: never seen)

    def __bool__(self) -> bool:
        return bool(self._queue)

    def take(self) -> dict[str, float]:
        wanted: dict[str, float] = {}
        while self._queue:
            wanted.update(self._queue.popleft())
        return wanted
