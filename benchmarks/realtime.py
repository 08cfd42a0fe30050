"""Paced runs at 1 kHz: how late the steps start, with and without a live client watching.

Usage: python benchmarks/realtime.py [--duration 60] [--scenario NAME ...]

For each scenario, `hapticfmu run SCENARIO --realtime --stop-time DURATION` as a whole command,
then the same with `--live 127.0.0.1:0` and a WebSocket client (the `websockets` library)
subscribed to every channel for the whole run. Printed: the run's own timing record (lateness
p50 / p99 / max, overruns and the longest run of them, the last step's start against its
simulated time), the command's wall time against the simulated time, and the messages the
client received. Goals (issue 18): p99 < 0.5 ms, no step later than 2 ms, wall within 0.5 %.

With ``--hostile N``: the same paced run with --live and N misbehaving clients at once
(tests/interop/live_clients.py: flooders of thousands of bad frames, non-readers, abrupt
disconnects, raw garbage, in turn). Goals (issue 24): the command ends within 2 s of the
simulated time, lateness p99 <= 0.5 ms, every point in the file.

Then the platform's own floor: the same pacer releasing 80 us of busy work, no FMU, no
recording, for DURATION: what the machine (its scheduler, its hypervisor) does to a sleeping
process that must wake on time; and the same loop in C (platform_floor.c, no Python at all),
beside the time the hypervisor took from this machine's CPUs meanwhile (steal, /proc/stat).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from hapticfmu.results import read


def client(url: str, counts: dict[str, int], stop: threading.Event) -> None:
    from websockets.sync.client import connect

    with connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=10) as ws:
        topics: dict[int, str] = {}
        while not stop.is_set():
            try:
                msg = ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - the server went with the run
                return
            if isinstance(msg, str):
                data = json.loads(msg)
                if data["op"] == "advertise":
                    new = [c for c in data["channels"] if c["id"] not in topics.values()]
                    subs = [{"id": 100 + c["id"], "channelId": c["id"]} for c in new]
                    topics.update({100 + c["id"]: c["topic"] for c in new})
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif msg[0] == 1:
                topic = topics[int.from_bytes(msg[1:5], "little")]
                counts[topic] = counts.get(topic, 0) + 1


HOSTILE_KINDS = ("flood", "non_reader", "abrupt", "garbage")


def paced(scenario: str, duration: float, live: bool, out: Path, hostile: int = 0) -> None:
    args = [sys.executable, "-m", "orchestrator.cli", "run", scenario, "--realtime",
            "--stop-time", str(duration), "-o", str(out)]
    if live:
        args += ["--live", "127.0.0.1:0"]
    start = time.perf_counter()
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    counts: dict[str, int] = {}
    stop = threading.Event()
    watcher = clients = None
    if live:
        assert proc.stdout is not None
        url = re.search(r"ws://\S+", proc.stdout.readline())
        assert url, "no live URL"
        watcher = threading.Thread(target=client, args=(url[0], counts, stop))
        watcher.start()
        if hostile:
            sys.path.insert(0, str(Path(__file__).parents[1] / "tests" / "interop"))
            from live_clients import Hostile

            kinds = [HOSTILE_KINDS[i % len(HOSTILE_KINDS)] for i in range(hostile)]
            clients = Hostile(url[0], kinds).start()
    _, stderr = proc.communicate()
    wall = time.perf_counter() - start
    stop.set()
    if watcher is not None:
        watcher.join()
    if clients is not None:
        clients.stop()
    assert proc.returncode == 0, stderr
    rec = read(out)
    timing = rec.metadata["hapticfmu.timing"]
    assert len(rec.time) == round(duration * 1000) + 1, "a point is missing"
    p99, late_max = float(timing["lateness_p99_s"]), float(timing["lateness_max_s"])
    drift = float(timing["wall_seconds"]) / float(timing["sim_seconds"]) - 1
    label = f"{scenario}{' --live, client connected' if live else ''}"
    if clients is not None:
        label = f"{scenario} --live, {hostile} hostile clients"
    got = f"; client got {sum(counts.values())} messages" if live else ""
    if clients is not None:
        got += f"; hostile: {dict(clients.counts)}; every point in the file"
    print(f"{label:42s}: lateness p50 {float(timing['lateness_p50_s']) * 1e6:4.0f} us, "
          f"p99 {p99 * 1e6:5.0f} us, max {late_max * 1e6:6.0f} us; {timing['overruns']} "
          f"overruns (longest run {timing['longest_overrun_run']}); last step {drift:+.4%} "
          f"of its time; command {wall:.2f} s for {duration:g} s ({wall / duration - 1:+.2%}, "
          f"start-up included){got} [{timing['scheduler']}]")


def floor(duration: float) -> None:
    from orchestrator.run_io.pacing import Pacer, realtime_priority

    pacer = Pacer(1.0)
    with realtime_priority(pacer):
        pacer.begin(1_000_000)
        for k in range(round(duration * 1000)):
            pacer.wait(k)
            t = time.monotonic_ns()
            while time.monotonic_ns() - t < 80_000:
                pass
    print(f"{'platform floor (80 us busy work, no FMU)':42s}: {pacer.stats().line()}")


def steal_seconds() -> float:
    """CPU time the hypervisor gave to others, all CPUs, since boot (/proc/stat)."""
    with open("/proc/stat") as f:
        fields = f.readline().split()
    return int(fields[8]) / os.sysconf("SC_CLK_TCK")


def c_floor(duration: float, tmp: Path) -> None:
    binary = tmp / "platform_floor"
    subprocess.run(["cc", "-O2", "-o", str(binary), str(Path(__file__).with_name(
        "platform_floor.c"))], check=True)
    before = steal_seconds()
    out = subprocess.run([str(binary), str(duration)], check=True, capture_output=True,
                         text=True).stdout.strip()
    print(f"{'platform floor in C (80 us busy work)':42s}: {out}; steal "
          f"{steal_seconds() - before:.2f} s of CPU meanwhile")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--scenario", nargs="*", default=["paper-proposed", "paper6-proposed"])
    parser.add_argument("--hostile", type=int, default=0,
                        help="only the live run, with this many misbehaving clients")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "orchestrator.cli", "build"], check=True,
                       capture_output=True)
        if args.hostile:
            for scenario in args.scenario:
                paced(scenario, args.duration, True, Path(tmp) / "paced.mcap", args.hostile)
            return
        for scenario in args.scenario:
            for live in (False, True):
                paced(scenario, args.duration, live, Path(tmp) / "paced.mcap")
        floor(args.duration)
        c_floor(args.duration, Path(tmp))


if __name__ == "__main__":
    main()
