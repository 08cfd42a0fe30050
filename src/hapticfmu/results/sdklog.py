"""The Foxglove SDK's own log in the recording process: bounded, per client, into the file.

The SDK logs through Python's ``logging`` from its own threads: every invalid frame a client
sends is an error record naming the client ("Invalid message from 127.0.0.1:50312: ..."),
every write the MCAP writer could not do a warning. Left to Python's default handler those go
to stderr, and a pipe nobody reads blocks the SDK's threads in write(2) once ~64 KB are
there (a client sending ~1,500 bad frames froze the run). :class:`SdkLog` takes them instead:
each source (a client's address, else the logger) has its first ``PER_SOURCE`` records
logged, the rest only counted, so one client's flood costs no other client, the file or the
run anything but the counting. The recording process's main loop writes what is pending to
the file's ``/log`` (``drain``), at the time of its latest row, so log times never decrease.
A write error of the MCAP writer is not logged: it is noted (``write_error``) for the
recording process to finalize the file and stop the run.
"""

from __future__ import annotations

import collections
import logging
import os
import re
import threading

PER_SOURCE = 20  # records logged per client connection; the rest are counted
PER_HOST = 200  # and per host, over all its connections
PENDING = 1000  # records waiting for the main loop at most (the oldest are dropped)
_ADDRESS = re.compile(r"\b(?:from|client) (\[?[0-9A-Fa-f.:]+\]?:\d+)")
_OS_ERROR = re.compile(r"McapError\(Io\(.*?(?:os error |code: )(\d+)")
_AFTER_FAILURE = "AttemptedWriteAfterFailure"
_LEVELS = {logging.DEBUG: 1, logging.INFO: 2, logging.WARNING: 3, logging.ERROR: 4,
           logging.CRITICAL: 5}  # foxglove.Log's


class SdkLog(logging.Handler):
    """Lifecycle: ``install`` before the SDK's writer or server starts; ``drain`` from the
    main loop; ``summary`` at the end. Thread-safe: records come on the SDK's threads.

    Budgets: ``per_source`` records per client connection (HOST:PORT), ``per_host`` per host
    over all its connections (a client that reconnects in a loop has a new port each time).
    """

    def __init__(self, per_source: int = PER_SOURCE, per_host: int = PER_HOST) -> None:
        super().__init__(logging.WARNING)
        self.per_source, self.per_host = per_source, per_host
        self.counts: collections.Counter[str] = collections.Counter()  # by connection
        self.hosts: collections.Counter[str] = collections.Counter()  # records by host
        self.logged: collections.Counter[str] = collections.Counter()  # logged by host
        self.write_error: str | None = None  # the MCAP writer's, e.g. "No space left on device"
        self._clients: set[str] = set()  # the hosts that are clients (not SDK loggers)
        self._pending: collections.deque[tuple[int, str]] = collections.deque(maxlen=PENDING)
        self._guard = threading.Lock()

    def install(self) -> SdkLog:
        logger = logging.getLogger("foxglove")
        logger.addHandler(self)
        logger.setLevel(logging.WARNING)
        logger.propagate = False  # never Python's last-resort handler (stderr)
        return self

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if record.name.startswith("foxglove.log_sink") and "McapError" in message:
            error = _OS_ERROR.search(message)
            if self.write_error is None and (error or _AFTER_FAILURE not in message):
                self.write_error = os.strerror(int(error[1])) if error else message.removeprefix(
                    "error logging message: ")
            return
        found = _ADDRESS.search(message)
        source = found[1] if found else record.name
        host = source.rpartition(":")[0] if found else source
        self._note(source, host, bool(found), _LEVELS.get(record.levelno, 4), message)

    def refused(self, client: str, message: str) -> None:
        """A client's request refused (a live parameter): logged within its budget."""
        self._note(client, client, True, 3, f"{client}: refused {message}")

    def _note(self, source: str, host: str, client: bool, level: int, message: str) -> None:
        with self._guard:
            self.hosts[host] += 1
            if client:
                self._clients.add(host)
            if self.logged[host] < self.per_host:  # (then connections need no more counting)
                self.counts[source] += 1
            if self.counts[source] <= self.per_source and self.logged[host] < self.per_host:
                self.logged[host] += 1
                self._pending.append((level, message))
            elif self.hosts[host] == self.logged[host] + 1:  # its first one not logged
                self._pending.append((3, f"{self._who(host)}: more messages than its "
                                         "budget; the rest are counted, not logged"))

    def drain(self) -> list[tuple[int, str]]:
        """The records not yet written: (foxglove.Log level, message)."""
        with self._guard:
            pending = list(self._pending)
            self._pending.clear()
        return pending

    def summary(self) -> list[tuple[int, str]]:
        """One record per host (or logger) with records not logged: how many in all."""
        with self._guard:
            return [(3, f"{self._who(host)}: {count} messages in all, {self.logged[host]} "
                        "logged")
                    for host, count in self.hosts.items() if count > self.logged[host]]

    def _who(self, host: str) -> str:
        return host if host.startswith("client") or host not in self._clients \
            else f"client {host}"
