"""The live view: a Foxglove WebSocket server on the recording's own channels.

The recording process starts it on the SDK context its MCAP writer logs to (see
:mod:`.writer`), so a client sees exactly the topics, schemas and messages of the file, as
they are written. The server offers Foxglove's parameters: a client's ``setParameters`` on a
tunable parameter (``wall.K``, ...) goes to the run process as a request line on the
recording process's stdout (``set {"wall.K": 2000.0}``); the run applies it between two steps
and answers with the value applied (frame ``P``), which the server then publishes to clients.
"""

from __future__ import annotations

import json
import math
import threading
from typing import BinaryIO

import foxglove
from foxglove import Context, Parameter, ParameterType
from foxglove.websocket import Capability, Client, ServerListener, WebSocketServer

from .errors import ResultsFileError

REQUEST = b"set "  # a line on the recording process's stdout: b"set " + JSON + b"\n"


def parameters(values: dict[str, float]) -> list[Parameter]:
    # Float64: else a whole value (2000.0) reaches the client as an integer
    return [Parameter(name, value=float(value), type=ParameterType.Float64)
            for name, value in values.items()]


class _Listener(ServerListener):
    """Parameters as the run last applied them; requests for tunable ones go to the run."""

    def __init__(self, values: dict[str, float], requests: BinaryIO) -> None:
        self.values = dict(values)
        self._requests = requests
        self._lock = threading.Lock()  # the server's callbacks come on its own threads

    def current(self, names: list[str] | None = None) -> list[Parameter]:
        with self._lock:
            return parameters({name: value for name, value in self.values.items()
                               if not names or name in names})

    def update(self, applied: dict[str, float]) -> None:
        with self._lock:
            self.values.update(applied)

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[Parameter]:
        return self.current(param_names)

    def on_set_parameters(self, client: Client, parameters: list[Parameter],
                          request_id: str | None = None) -> list[Parameter]:
        wanted = {}
        for p in parameters:
            value = p.get_value()
            if p.name in self.values and isinstance(value, (int, float)) \
                    and not isinstance(value, bool) and math.isfinite(value):
                wanted[p.name] = float(value)
        if wanted:  # the run answers with what it applied (or refused): see publish
            with self._lock:
                self._requests.write(REQUEST + json.dumps(wanted).encode() + b"\n")
                self._requests.flush()
        return self.current([p.name for p in parameters])


class LiveServer:
    """A WebSocket server for Foxglove on ``context``. Lifecycle: started by the constructor,
    ``publish`` as the run applies changes, ``stop`` (idempotent) before the file closes."""

    def __init__(self, context: Context, options: dict, requests: BinaryIO) -> None:
        self._listener = _Listener(options.get("parameters", {}), requests)
        try:
            self._server: WebSocketServer | None = foxglove.start_server(
                name=options.get("name", "hapticfmu"), host=options["host"],
                port=options["port"], capabilities=[Capability.Parameters],
                server_listener=self._listener, context=context)
        except RuntimeError as exc:  # the SDK's FoxgloveError: "Failed to bind port: ..."
            raise ResultsFileError(f"--live {options['host']}:{options['port']}: cannot "
                                   f"serve: {str(exc).removeprefix('FoxgloveError: ')}") from None
        self.url = f"ws://{options['host']}:{self._server.port}"

    def publish(self, applied: dict[str, float]) -> None:
        """Values the run has applied: clients see them as the parameters' values."""
        self._listener.update(applied)
        if self._server is not None:
            self._server.publish_parameter_values(parameters(applied))

    def stop(self) -> None:
        if self._server is not None:
            self._server.stop()
            self._server = None
