"""Misbehaving clients of the live server (`hapticfmu run --live`), each in a thread of its
own, speaking Foxglove's WebSocket protocol with the `websockets` library (or not at all):

- a flooder: thousands of frames that are not protocol messages, then it never reads;
- a non-reader: subscribes to every channel and never reads what it is sent;
- an abrupt disconnecter: subscribes, reads a little, drops its TCP connection without a close
  frame, and again, until told to stop;
- a garbage sender: raw TCP bytes that are not even an HTTP request, again and again.

Used by tests/integration/test_live_hostile.py and benchmarks/realtime.py. Each runs until
``stop`` is set or the server goes away (the run ended); ``Hostile.counts`` says what each did.
"""

from __future__ import annotations

import collections
import contextlib
import json
import logging
import os
import socket
import threading
from urllib.parse import urlparse

from websockets.exceptions import WebSocketException
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"  # what the SDK's server accepts (see docs/commands.md)
# the library's own threads report a connection dropped under them: what these clients do
logging.getLogger("websockets").setLevel(logging.CRITICAL)


def _subscribe_all(ws) -> int:
    """Read until the channels are advertised and subscribe to all; how many."""
    while True:
        message = ws.recv(timeout=30)
        if isinstance(message, str):
            data = json.loads(message)
            if data["op"] == "advertise":
                subs = [{"id": c["id"], "channelId": c["id"]} for c in data["channels"]]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                return len(subs)


class Hostile:
    """``kinds`` of client (flood, non_reader, abrupt, garbage), started as threads on
    ``start``, stopped and joined by ``stop``. ``frames``: what the flooder sends."""

    def __init__(self, url: str, kinds: list[str], frames: int = 5000) -> None:
        self.url, self.frames = url, frames
        self.host, self.port = urlparse(url).hostname, urlparse(url).port
        self.counts: collections.Counter[str] = collections.Counter()
        self.errors: list[str] = []
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._guarded, args=(kind,), daemon=True,
                                          name=f"hostile-{kind}-{i}")
                         for i, kind in enumerate(kinds)]
        self._kinds = kinds
        # set when a looping client has misbehaved once (or ended)
        self._once = {kind: threading.Event() for kind in ("abrupt", "garbage")}

    def start(self) -> Hostile:
        """The other clients first, the flooders once each looping client has misbehaved
        once: a flood slows what the server sends everyone (the first reads of an abrupt
        client took ~2 s on a busy machine), and a short run could end before an abrupt
        client had dropped once."""
        floods = [t for t, kind in zip(self._threads, self._kinds) if kind == "flood"]
        for thread in self._threads:
            if thread not in floods:
                thread.start()
        for kind in set(self._kinds) & set(self._once):
            self._once[kind].wait(30.0)
        for thread in floods:
            thread.start()
        return self

    def stop(self, timeout: float = 120.0) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout)

    def _guarded(self, kind: str) -> None:
        try:
            getattr(self, kind)()
        except (OSError, EOFError) as exc:  # the server went with the run: done
            self.counts[f"{kind} ended by the server"] += 1
            del exc
        except WebSocketException:  # a closed connection, a handshake the server cut short
            self.counts[f"{kind} ended by the server"] += 1
        except Exception as exc:  # noqa: BLE001 - the test fails on it
            self.errors.append(f"{kind}: {type(exc).__name__}: {exc}")
        finally:
            if kind in self._once:
                self._once[kind].set()

    def flood(self) -> None:
        with connect(self.url, subprotocols=[SUBPROTOCOL], open_timeout=30,
                     max_queue=1, close_timeout=0.1) as ws:
            for i in range(self.frames):
                ws.send("not json" if i % 2 else b"\xfe" + os.urandom(15))
                self.counts["flood frames"] += 1
            self._stop.wait()  # and never reads the server's error replies

    def non_reader(self) -> None:
        with connect(self.url, subprotocols=[SUBPROTOCOL], open_timeout=30,
                     max_queue=1, close_timeout=0.1) as ws:
            self.counts["non_reader channels"] += _subscribe_all(ws)
            self._stop.wait()

    def abrupt(self) -> None:
        while not self._stop.is_set():
            with connect(self.url, subprotocols=[SUBPROTOCOL], open_timeout=30,
                         close_timeout=0.1) as ws:
                _subscribe_all(ws)
                for _ in range(50):
                    ws.recv(timeout=30)
                ws.socket.shutdown(socket.SHUT_RDWR)  # no close frame: the connection drops
                self.counts["abrupt disconnects"] += 1
                self._once["abrupt"].set()

    def garbage(self) -> None:
        while not self._stop.is_set():
            with socket.create_connection((self.host, self.port), timeout=30) as raw:
                raw.sendall(os.urandom(4096))
                with contextlib.suppress(OSError):
                    raw.recv(1024)  # whatever the server answers, or its closing
            self.counts["garbage connections"] += 1
            self._once["garbage"].set()
