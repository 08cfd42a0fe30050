"""The live view: a Foxglove WebSocket server on the recording's own channels.

The recording process starts it on the SDK context its MCAP writer logs to (see
:mod:`.writer`), so a client sees exactly the topics, schemas and messages of the file, as
they are written. The server offers Foxglove's parameters: a client's ``setParameters`` on a
tunable parameter (``wall.K``, ...) is checked here (:mod:`.tunables`) and answered at once
with the value asked for, or refused with a warning status (unknown, not tunable, not a
number, out of its range) that also goes to the file's log. An accepted one goes to the run
process as a request line on the recording process's stdout (``set {"wall.K": 2000.0}``); the
run applies it between two steps and sends the value applied (frame ``P``), which the server
then publishes to clients.

The SDK's server accepts only clients that offer the ``foxglove.sdk.v1`` WebSocket
subprotocol (the Foxglove app does; a client offering only the older ``foxglove.websocket.v1``
gets HTTP 400), and offers no way to accept another.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from typing import BinaryIO

import foxglove
from foxglove import Context, Parameter, ParameterType, StatusLevel
from foxglove.websocket import Capability, Client, ServerListener, WebSocketServer

from .errors import ResultsFileError
from .tunables import Tunables

REQUEST = b"set "  # a line on the recording process's stdout: b"set " + JSON + b"\n"


def as_parameters(values: dict[str, float]) -> list[Parameter]:
    # Float64: else a whole value (2000.0) reaches the client as an integer
    return [Parameter(name, value=float(value), type=ParameterType.Float64)
            for name, value in values.items()]


class _Listener(ServerListener):
    """Parameters as the run last applied them; requests for tunable ones go to the run.

    A request is answered at once: the value asked for once it passed the checks of
    ``tunables`` (the run applies it between two steps and publishes it then), or the
    current value with a warning status to the clients and a record in the file's log."""

    def __init__(self, table: Tunables, requests: BinaryIO,
                 refused: Callable[[str, str], None]) -> None:
        self.table = table
        self.values = dict(table.values)
        self._requests = requests
        self._refused = refused
        self._lock = threading.Lock()  # the server's callbacks come on its own threads
        self.server: WebSocketServer | None = None

    def current(self, names: list[str] | None = None) -> list[Parameter]:
        with self._lock:
            return as_parameters({name: value for name, value in self.values.items()
                               if not names or name in names})

    def update(self, applied: dict[str, float]) -> None:
        with self._lock:
            self.values.update(applied)

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[Parameter]:
        return self.current(param_names)

    def on_set_parameters(self, client: Client, parameters: list[Parameter],
                          request_id: str | None = None) -> list[Parameter]:
        wanted, refused = {}, []
        for p in parameters:
            value = p.get_value()
            problem = self.table.refusal(p.name, value)
            if problem:
                refused.append(p.name)
                self._refuse(client, problem)
            else:
                wanted[p.name] = float(value)  # type: ignore[arg-type]  # (checked: a number)
        if wanted:  # the run applies them between two steps, then publishes them
            with self._lock:
                self._requests.write(REQUEST + json.dumps(wanted).encode() + b"\n")
                self._requests.flush()
        refused_tunables = [n for n in refused if n in self.values]
        return as_parameters(wanted) + (self.current(refused_tunables) if refused_tunables else [])

    def _refuse(self, client: Client, problem: str) -> None:
        self._refused(f"client #{client.id}", problem)
        if self.server is not None:
            self.server.publish_status(f"refused {problem}", StatusLevel.Warning,
                                       id=f"hapticfmu-refused-{client.id}")


class LiveServer:
    """A WebSocket server for Foxglove on ``context``. Lifecycle: started by the constructor,
    ``publish`` as the run applies changes, ``stop`` (idempotent) before the file closes.
    ``refused(source, message)`` is told each request refused (the file's log gets it)."""

    def __init__(self, context: Context, options: dict, requests: BinaryIO,
                 refused: Callable[[str, str], None] = lambda source, message: None) -> None:
        table = Tunables.from_json(options.get("tunables", {}))
        self._listener = _Listener(table, requests, refused)
        try:
            self._server: WebSocketServer | None = foxglove.start_server(
                name=options.get("name", "hapticfmu"), host=options["host"],
                port=options["port"], capabilities=[Capability.Parameters],
                server_listener=self._listener, context=context)
        except RuntimeError as exc:  # the SDK's FoxgloveError: "Failed to bind port: ..."
            raise ResultsFileError(f"--live {options['host']}:{options['port']}: cannot "
                                   f"serve: {str(exc).removeprefix('FoxgloveError: ')}") from None
        self._listener.server = self._server
        self.url = f"ws://{options['host']}:{self._server.port}"

    def publish(self, applied: dict[str, float]) -> None:
        """Values the run has applied: clients see them as the parameters' values."""
        self._listener.update(applied)
        if self._server is not None:
            self._server.publish_parameter_values(as_parameters(applied))

    def stop(self) -> None:
        if self._server is not None:
            self._listener.server = None
            self._server.stop()
            self._server = None
