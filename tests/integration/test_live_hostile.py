"""`hapticfmu run --live` with misbehaving clients at once (tests/interop/live_clients.py): a
flooder of thousands of bad frames, a non-reader, abrupt disconnects, raw garbage. The run
still ends by itself, exit 0, every point in the file; each client's errors are in /log,
bounded."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from hapticfmu.results import read

from helpers import INTEROP

sys.path.insert(0, str(INTEROP))
from live_clients import Hostile  # noqa: E402

# A paced live run with clients that misbehave
pytestmark = pytest.mark.slow


def test_hostile_clients_at_once_cost_the_run_nothing(fmus, tmp_path):
    out = tmp_path / "live.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "orchestrator.cli", "run", "--realtime", "--stop-time", "3",
         "--live", "127.0.0.1:0", "-o", str(out)], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    assert proc.stdout is not None
    url = re.match(r"live: (ws://\S+)", proc.stdout.readline())
    assert url
    hostile = Hostile(url[1], ["flood", "non_reader", "abrupt", "garbage", "flood"],
                      frames=5000).start()
    try:
        stdout, stderr = proc.communicate(timeout=300)  # a hang guard: it takes ~3.5 s
    finally:
        hostile.stop()
    assert proc.returncode == 0, stderr
    assert not hostile.errors, hostile.errors
    # thousands of bad frames sent (the server may drop a flooder that reads none of its
    # error replies before it has sent them all)
    assert hostile.counts["flood frames"] >= 2000
    assert hostile.counts["non_reader channels"] == 10  # six components, /timing, /log, /tf, /scene
    assert hostile.counts["abrupt disconnects"] >= 1 and hostile.counts["garbage connections"]

    rec = read(out)
    assert rec.metadata["hapticfmu.run"]["outcome"] == "completed"
    assert len(rec.time) == 3001 and rec.time_ns[-1] == 3_000_000_000  # every point
    assert int(rec.metadata["hapticfmu.timing"]["steps"]) == 3001
    assert not out.with_name(out.name + ".partial").exists()
    # the SDK's errors about the clients, bounded: at most 200 records per host and a
    # notice, then the count of all in the summary at the end
    live = [entry for entry in rec.log if entry.name == "live"]
    invalid = [e for e in live if e.message.startswith("Invalid message from 127.0.0.1:")]
    about_host = [e for e in live if "127.0.0.1:" in e.message  # the SDK's, of a client
                  and not e.message.startswith("client 127.0.0.1: ")]
    assert 20 <= len(invalid) and len(about_host) <= 200
    (notice,) = [e for e in live if e.message.startswith("client 127.0.0.1: more messages")]
    (summary,) = [e for e in live if e.message.startswith("client 127.0.0.1: ")
                  and "messages in all" in e.message]
    counted = int(summary.message.split(": ")[1].split()[0])
    assert counted >= 2000  # the bad frames, counted though not logged
    assert summary.time_ns == rec.time_ns[-1] and notice.time_ns <= summary.time_ns
