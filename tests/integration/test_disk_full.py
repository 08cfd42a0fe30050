"""A disk that fills while a run records (a small tmpfs): the file is finalized up to its last
complete chunk, the message names the file and the cause, exit code 5."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from hapticfmu.results import read

from helpers.cli import in_process


@pytest.fixture
def small_disk(tmp_path):
    where = tmp_path / "disk"
    where.mkdir()
    # 2 MB: the writer's 1 MB reserve and a few chunks of points (~3.6 s, 250 kB each)
    mount = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(where)],
                           capture_output=True, text=True)
    if mount.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root): {mount.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


@pytest.mark.parametrize("args", [[], ["--realtime", "20"]], ids=["unpaced", "paced"])
def test_a_full_disk_keeps_a_readable_file_and_exits_5(run_cli, small_disk, tmp_path, args,
                                                       mcap_js):
    out = small_disk / "long.mcap"
    proc = run_cli("run", "--stop-time", "300", *args, "-o", str(out))
    assert proc.returncode == 5, proc.stderr
    (line,) = [x for x in proc.stderr.splitlines() if x.startswith("hapticfmu: error:")]
    assert line.startswith(f"hapticfmu: error: {out}: cannot write: No space left on device; "
                           "finalized with the points up to t = ")
    assert line.endswith(" s (its last complete chunk)") and "Traceback" not in proc.stderr
    assert sorted(p.name for p in small_disk.iterdir()) == ["long.mcap"]  # no reserve left
    rec = read(out)  # readable, with its summary: every point up to the last chunk
    assert rec.metadata["hapticfmu.run"]["outcome"] == ("recorder-error: cannot write: No "
                                                       "space left on device")
    last = float(line.split("t = ")[1].split()[0])
    assert rec.time[-1] == pytest.approx(last) and len(rec.time) > 1000
    assert np.array_equal(rec.time_ns, np.arange(len(rec.time)) * 1_000_000)
    reference = tmp_path / "reference.mcap"
    # (the reference through the command line in this process: the same points)
    assert in_process("run", "--stop-time", str(rec.time[-1]), "-o",
                      str(reference)).returncode == 0
    full = read(reference)
    for key in full:  # bit for bit the points of a run that stopped there (paced: + timing)
        assert np.array_equal(rec[key], full[key][:len(rec.time)]), key
    js = mcap_js(out)  # an independent reader, through the summary written: the same
    counts = {c["topic"]: c["count"] for c in js["channels"]}
    # (the last chunk may end inside a point: the reader keeps the points every channel has)
    assert min(counts[t] for t in counts if t not in ("/log", "/tf", "/scene")) == len(rec.time)
