"""`hapticfmu run --live`: a real WebSocket client (the `websockets` library speaking Foxglove's
protocol) subscribes, decodes what it receives, and tunes the wall while the loop runs."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
import websockets.sync.client as websockets  # a test dependency (pyproject.toml)
from websockets.exceptions import ConnectionClosed, InvalidStatus

from hapticfmu.results import read, summarize
from hapticfmu.results.schema import schema_fields

from helpers.cli import in_process

# Every test here runs the command line with a live server and a client
pytestmark = pytest.mark.slow

SUBPROTOCOL = "foxglove.sdk.v1"  # what the SDK 0.30 server accepts (the app offers it too)


def _start(tmp_path, *args):
    out = tmp_path / "live.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "run", "--live", "127.0.0.1:0", *args,
         "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=os.environ.copy())
    assert proc.stdout is not None
    line = proc.stdout.readline()  # printed before the first step
    match = re.match(r"live: (ws://127\.0\.0\.1:(\d+))", line)
    assert match, (line, proc.stderr.read() if proc.poll() is not None else "")
    return proc, out, match[1], int(match[2])


class Client:
    """The Foxglove WebSocket protocol's client side, as far as the test needs it."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.channels: dict[str, dict] = {}
        self.by_subscription: dict[int, str] = {}
        self.received: dict[str, list[tuple[int, tuple[float, ...]]]] = {}
        self.texts: list[dict] = []

    def pump(self, seconds: float, until=lambda: False) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            try:
                msg = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except ConnectionClosed:  # the server went with the run
                return
            if isinstance(msg, str):
                data = json.loads(msg)
                self.texts.append(data)
                if data["op"] == "advertise":
                    self.channels.update({c["topic"]: c for c in data["channels"]})
            elif msg[0] == 1:  # messageData: subscription id, log time, the message
                sub, log_time = struct.unpack_from("<IQ", msg, 1)
                payload = msg[13:]
                values = struct.unpack(f"<{len(payload) // 8}d", payload)  # ros1 float64s
                self.received.setdefault(self.by_subscription[sub], []).append(
                    (log_time, values))

    def subscribe(self, *topics: str) -> None:
        subs = []
        for i, topic in enumerate(topics, start=1):
            self.by_subscription[i] = topic
            subs.append({"id": i, "channelId": self.channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def set_parameter(self, name: str, value: object, request: str | None = None) -> None:
        parameter = {"name": name, "value": value}
        if isinstance(value, float):
            parameter["type"] = "float64"
        self.ws.send(json.dumps({"op": "setParameters", "id": request or name,
                                 "parameters": [parameter]}))

    def answer(self, request: str) -> list[dict]:
        """The parameterValues answering ``request``, once it came."""
        def found():
            return [m for m in self.texts if m["op"] == "parameterValues"
                    and m.get("id") == request]
        self.pump(30, until=found)
        return found()[0]["parameters"]


def _refused(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) != 0


def _watch_and_tune(client: Client) -> None:
    """Subscribe to /wall and /plant, then ask for wall.K = -5 (refused) and 2000; each step
    waits for what it needs (a hang guard of a minute), never for a time."""
    client.pump(60, until=lambda: {"/wall", "/plant"} <= set(client.channels))
    wall = client.channels["/wall"]
    assert wall["encoding"] == "ros1" and wall["schemaEncoding"] == "ros1msg"
    assert wall["schema"].startswith("float64 F  # ")
    client.subscribe("/wall", "/plant")
    client.pump(60, until=lambda: min(len(client.received.get(t, [])) for t in
                                      ("/wall", "/plant")) >= 300)
    client.ws.send(json.dumps({"op": "subscribeParameterUpdates",
                               "parameterNames": ["wall.K"]}))
    client.set_parameter("wall.K", -5.0)  # below its minimum: refused, and logged
    client.pump(60, until=lambda: any(m["op"] == "status" for m in client.texts))
    client.set_parameter("wall.K", 2000.0)
    client.pump(60, until=lambda: published(client)[-2:] == [2000.0, 2000.0])  # applied


def test_a_live_client_sees_every_value_and_tunes_the_wall(fmus, tmp_path):
    proc, out, url, port = _start(tmp_path, "--realtime")  # until Ctrl-C: time to see it
    with websockets.connect(url, subprotocols=[SUBPROTOCOL], open_timeout=60) as ws:
        client = Client(ws)
        _watch_and_tune(client)
        names = [n for n, _ in schema_fields(client.channels["/plant"]["schema"].encode())]
        x = names.index("x")
        # the stiffer wall holds the 2 N push at 1 mm instead of 10 mm: seen live, then stop
        client.pump(60, until=lambda: all(abs(values[x] - 0.001) < 2e-5 for _, values in
                                          client.received["/plant"][-300:]))
        proc.send_signal(signal.SIGINT)
        client.pump(60, until=lambda: proc.poll() is not None)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert _refused(port)  # the server went with the run

    rec = read(out)
    info = summarize(out)
    assert set(client.channels) == {c["topic"] for c in info["channels"]}  # /log: the changes
    # what the client decoded is what the file holds, value for value, time for time
    index = {t: i for i, t in enumerate(rec.time_ns.tolist())}
    for topic in ("/wall", "/plant"):  # decoded by the schema the server advertised
        names = [n for n, _ in schema_fields(client.channels[topic]["schema"].encode())]
        assert "F" in names if topic == "/wall" else {"x", "v"} <= set(names)
        got = client.received[topic]
        assert len(got) > 300, topic
        for log_time, values in got:
            i = index[log_time]
            assert values == tuple(rec[f"{topic[1:]}.{n}"][i] for n in names)

    changes = rec.metadata["hapticfmu.tuning"]
    assert list(changes) == ["1"] and " wall.K 200.0 -> 2000.0" in changes["1"]
    refused, applied = rec.log
    assert refused.message.endswith(": refused wall.K = -5.0: outside [0, inf] (the FMU's "
                                    "declared range)")
    assert refused.level == 3 and refused.name == "live"  # a warning
    assert applied.message.startswith("wall.K = 2000.0 (was 200.0)") and applied.level == 2
    t = applied.time_ns
    assert 0 < t < rec.time_ns[-1]  # mid-run
    after = rec.time_ns >= t
    # wall.F = -K x - B v: the old K before the change, the new one exactly from it on
    expected = -np.where(after, 2000.0, 200.0) * rec["plant.x"] - 1.0 * rec["plant.v"]
    assert np.array_equal(rec["wall.F"], expected)
    old_k = -200.0 * rec["plant.x"][after] - rec["plant.v"][after]
    assert np.abs(old_k - rec["wall.F"][after]).max() > 0.1
    # the stiffer wall holds the 2 N push at 1 mm instead of 10 mm
    assert rec["plant.x"][-1] == pytest.approx(0.001, rel=0.05)
    values = [p for m in client.texts if m["op"] == "parameterValues"
              for p in m["parameters"] if p["name"] == "wall.K"]
    assert values and values[-1]["value"] == 2000.0  # the value the run applied, published


def test_an_interrupted_live_run_leaves_no_server_and_a_finalized_file(fmus, tmp_path):
    proc, out, url, port = _start(tmp_path, "--realtime")  # open-ended
    with websockets.connect(url, subprotocols=[SUBPROTOCOL], open_timeout=60) as ws:
        client = Client(ws)
        client.pump(60, until=lambda: "/wall" in client.channels)
        client.subscribe("/wall")
        client.pump(60, until=lambda: len(client.received.get("/wall", [])) > 100)
        proc.send_signal(signal.SIGINT)  # with the client still connected
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert _refused(port)
    rec = read(out)
    assert rec.metadata["hapticfmu.run"]["outcome"] == "interrupted: SIGINT"
    assert len(client.received["/wall"]) > 100
    assert int(rec.metadata["hapticfmu.timing"]["steps"]) == len(rec.time)


def test_a_bad_address_is_one_line_naming_it(run_cli, tmp_path):
    proc = run_cli("run", "--live", "127.0.0.1:99999", "--stop-time", "0.1", "-o",
                   str(tmp_path / "x.mcap"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--live 127.0.0.1:99999" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    with socket.socket() as busy:  # a port another server holds
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        # (the command line in this process: the refusal is the recording process's)
        proc = in_process("run", "--live", f"127.0.0.1:{port}", "--stop-time", "0.1", "-o",
                          str(tmp_path / "x.mcap"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"hapticfmu: error: --live 127.0.0.1:{port}: cannot serve")
    assert not list(tmp_path.iterdir())  # the run never started: no file


def test_the_tunable_parameters_are_declared_in_the_model_descriptions(fmus):
    from fmpy import read_model_description

    tunable = {}
    for key in ("wall", "controller", "dob", "plant", "wall6", "dob6"):
        md = read_model_description(str(fmus[key]))
        tunable[key] = {v.name for v in md.modelVariables if v.variability == "tunable"}
        assert all(v.causality == "parameter" for v in md.modelVariables
                   if v.variability == "tunable")
    assert tunable["wall"] == {"K", "B"} and tunable["controller"] == {"Bc"}
    assert tunable["dob"] == {"cutoff"} and tunable["plant"] == set()
    assert tunable["wall6"] == {f"{p}_{a}" for p in "KB" for a in
                                ("x", "y", "z", "rx", "ry", "rz")}
    assert "cutoff_x" in tunable["dob6"]


class _Queue:
    """Requests in a list, taken at given steps: the source a live server feeds, without one."""

    def __init__(self, at: dict[int, dict[str, float]]) -> None:
        self.at, self.k = at, -1  # pending() is asked once per point, from k = 0

    def __bool__(self) -> bool:
        self.k += 1
        return self.k in self.at

    def take(self) -> dict[str, float]:
        return self.at[self.k]


def test_retuning_the_dob_keeps_its_state_through_the_fmu(fmus):
    """The DOB's cut-off lowered at t = 10 ms, while it converges on gravity's 0.5 N, in a real
    run through the FMUs: before, the run is the untuned one bit for bit; the estimate carries
    on from its value (a rebuilt observer would restart from 0), then converges more slowly,
    on the same disturbance."""
    from orchestrator import prepare, simulate
    from orchestrator.core.master import ArrayRecorder
    from orchestrator.run_io.tuning import Tuner

    system = prepare("paper-proposed", stop_time=1.0)
    plain, tuned = ArrayRecorder(), ArrayRecorder()
    simulate(system, [plain])
    tuner = Tuner(system, lambda: queue)
    queue = _Queue({10: {"dob.cutoff": 3.0}})
    result = simulate(system, [tuned], tune=tuner)
    a, b = plain.arrays()["dob.d_hat"], tuned.arrays()["dob.d_hat"]
    assert np.array_equal(a[:11], b[:11])  # up to t_10, recorded before the change
    assert b[10] < -0.1 and abs(b[11] - b[10]) <= 2 * abs(a[11] - a[10])
    error_plain, error_tuned = np.abs(a + 0.5), np.abs(b + 0.5)
    assert error_tuned[50] > 2 * error_plain[50]  # slower: a tenth of the bandwidth
    assert error_tuned[-1] < 1e-3  # and there all the same
    assert tuner.events == [(11_000_000, "dob.cutoff", 30.0, 3.0)]
    assert "dob.cutoff = 3.0 (was 30.0)" in result.log[0].message


def test_each_live_request_is_answered_at_once_and_each_refusal_said_and_kept(fmus, tmp_path):
    """Every setParameters is answered at once (the value asked for, or the current one when
    refused, with a warning status to the clients); an accepted value is published again when
    the run applies it; the refusals are in the file's log. A damping below 0 (an active
    wall: the loop diverged 0.3 s after such a change) is refused without --allow-active."""
    proc, out, url, port = _start(tmp_path, "--realtime", "--stop-time", "3")
    with websockets.connect(url, subprotocols=[SUBPROTOCOL], open_timeout=30) as ws:
        client = Client(ws)
        client.pump(30, until=lambda: "/wall" in client.channels)
        ws.send(json.dumps({"op": "subscribeParameterUpdates", "parameterNames": ["wall.K"]}))
        cases = {"unknown": ("wall.Q", 1.0), "fixed": ("plant.m", 2.0),
                 "text": ("wall.K", "stiff"), "active": ("wall.B", -0.5),
                 "active gain": ("controller.Bc", -1.0), "accepted": ("wall.K", 2000.0)}
        answers = {}
        for request, (name, value) in cases.items():
            client.set_parameter(name, value, request)
            answers[request] = client.answer(request)
        client.pump(30, until=lambda: published(client)[-2:] == [2000.0, 2000.0])
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr

    # at once: the validated value, or for a refused tunable its current one
    assert answers["accepted"] == [{"name": "wall.K", "value": 2000.0, "type": "float64"}]
    assert answers["text"] == [{"name": "wall.K", "value": 200.0, "type": "float64"}]
    assert answers["active"] == [{"name": "wall.B", "value": 1.0, "type": "float64"}]
    assert answers["active gain"][0]["value"] == 3.0
    assert answers["unknown"] == answers["fixed"] == []
    statuses = [m["message"] for m in client.texts if m["op"] == "status"]
    expected = [
        "refused wall.Q: no such tunable parameter (tunable: wall.K, wall.B, controller.Bc, "
        "dob.cutoff)",
        "refused plant.m: not tunable while the run goes on (it is set before: --set "
        "plant.m=VALUE)",
        "refused wall.K = 'stiff': not a number",
        "refused wall.B = -0.5: outside [0, inf] (a damping below 0 adds energy: run with "
        "--allow-active to allow it)",
        "refused controller.Bc = -1.0: outside [0, inf] (a damping below 0 adds energy: run "
        "with --allow-active to allow it)"]
    assert statuses == expected
    assert all(m["level"] == 1 for m in client.texts if m["op"] == "status")  # warnings
    # published to subscribers (the SDK publishes each answer): 200 as it stays after the
    # refusal, 2000 when accepted, and 2000 again when the run applied it
    assert published(client) == [200.0, 2000.0, 2000.0]
    rec = read(out)
    assert [e.message for e in rec.log if e.name == "live"] == [
        f"client #1: {text}" for text in expected]
    assert all(e.level == 3 for e in rec.log if e.name == "live")
    assert rec.metadata["hapticfmu.tuning"]["1"].endswith(" wall.K 200.0 -> 2000.0")
    assert len(rec.metadata["hapticfmu.tuning"]) == 1  # nothing refused was applied


def published(client: Client) -> list[float]:
    """The values of wall.K published to the client's parameter subscription."""
    return [p["value"] for m in client.texts if m["op"] == "parameterValues" and "id" not in m
            for p in m["parameters"] if p["name"] == "wall.K"]


def test_allow_active_lets_a_live_damping_go_below_zero(fmus, tmp_path):
    proc, out, url, port = _start(tmp_path, "--realtime", "--stop-time", "1",
                                  "--allow-active")
    with pytest.raises(InvalidStatus, match="HTTP 400"):  # as docs/commands.md says
        websockets.connect(url, subprotocols=["foxglove.websocket.v1"], open_timeout=30)
    with websockets.connect(url, subprotocols=[SUBPROTOCOL], open_timeout=30) as ws:
        client = Client(ws)
        client.pump(30, until=lambda: "/wall" in client.channels)
        client.set_parameter("wall.B", -0.5, "b")
        assert client.answer("b") == [{"name": "wall.B", "value": -0.5, "type": "float64"}]
        client.set_parameter("wall.K", -1.0, "k")  # the FMU's own minimum still holds
        assert client.answer("k")[0]["value"] == 200.0
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    rec = read(out)
    (change,) = rec.metadata["hapticfmu.tuning"].values()
    assert change.endswith(" wall.B 1.0 -> -0.5")
    t = next(e.time_ns for e in rec.log if e.message.startswith("wall.B = -0.5 (was 1.0)"))
    after = rec.time_ns >= t
    expected = -200.0 * rec["plant.x"] - np.where(after, -0.5, 1.0) * rec["plant.v"]
    assert np.array_equal(rec["wall.F"], expected) and after.any() and not after.all()
