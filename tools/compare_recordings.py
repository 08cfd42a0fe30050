"""Every recorded signal of two revisions, compared bit for bit.

Usage:
    python tools/compare_recordings.py record DIR [--hapticfmu CMD]   # one revision's files
    python tools/compare_recordings.py compare DIR_A DIR_B           # exit 1 on any difference

``record`` runs every built-in scenario (``hapticfmu scenarios``) for its own stop time (the
6-DOF ones, long, for 1 s), and the paths a run may take besides: Jacobi, FMI 3.0, recording
decimation (--record-every 7), paced (--realtime 50), multi-rate (the wall, controller, DOB and
DAC on a 3 ms grid, the plant on 1 ms), each with ``HAPTICFMU_NATIVE_LOOP`` 1 and 0 (the C
stepper and the Python reference). Run it with each revision's ``hapticfmu`` (``--hapticfmu
/path/to/venv/bin/hapticfmu``), into two directories, then ``compare`` reads every channel of
every file with ``hapticfmu.results.read`` and compares them with numpy, exactly (NaN equal to
NaN); ``/timing`` (the pacer's wall clock) is left out.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

SIX_DOF_STOP = "1"
MULTI_RATE = """extends = "paper-proposed"
name = "multi-rate"
[components.wall]
step = 0.003
[components.controller]
step = 0.003
[components.dob]
step = 0.003
[components.zoh]
step = 0.003
"""


def cases(scenarios: list[str], workdir: Path) -> dict[str, list[str]]:
    """File name -> the ``hapticfmu run`` arguments that make it."""
    multi = workdir / "multi-rate.toml"
    multi.write_text(MULTI_RATE)
    runs: dict[str, list[str]] = {}
    for name in scenarios:
        stop = ["--stop-time", SIX_DOF_STOP] if name.startswith("paper6") else []
        runs[name] = [name, *stop]
    runs["jacobi"] = ["paper-proposed", "--master", "jacobi"]
    runs["fmi3"] = ["paper-proposed", "--fmi", "3", "--stop-time", "2"]
    runs["fmi3-6dof"] = ["paper6-proposed", "--fmi", "3", "--stop-time", "0.5"]
    runs["every7"] = ["paper-proposed", "--record-every", "7"]
    runs["every7-6dof"] = ["paper6-dob", "--record-every", "7", "--stop-time", "0.5"]
    runs["paced"] = ["paper-proposed", "--realtime", "50", "--stop-time", "5"]
    runs["paced-every3"] = ["paper-typical", "--realtime", "50", "--record-every", "3",
                            "--stop-time", "5"]
    runs["multi-rate"] = [str(multi)]
    runs["multi-rate-jacobi"] = [str(multi), "--master", "jacobi", "--record-every", "4"]
    return runs


def record(out: Path, command: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    listing = subprocess.run([command, "scenarios"], capture_output=True, text=True,
                             check=True).stdout
    scenarios = [line.split()[0] for line in listing.splitlines() if line.strip()]
    for native in ("1", "0"):
        env = {**os.environ, "HAPTICFMU_NATIVE_LOOP": native}
        for name, args in cases(scenarios, out).items():
            path = out / f"{name}-native{native}.mcap"
            proc = subprocess.run([command, "run", *args, "-o", str(path)], env=env,
                                  capture_output=True, text=True)
            print(f"{path.name}: exit {proc.returncode}", flush=True)
            if proc.returncode != 0:
                sys.exit(f"{path.name}: {proc.stderr.strip().splitlines()[-1:]}")


def differences(a: Path, b: Path) -> list[str]:
    from hapticfmu.results import read

    left, right = read(a), read(b)
    keys_a = {k for k in left if not k.startswith("timing.")}
    keys_b = {k for k in right if not k.startswith("timing.")}
    if keys_a != keys_b:
        return [f"{a.name}: channels differ: {sorted(keys_a ^ keys_b)}"]
    found = []
    if not np.array_equal(left.time_ns, right.time_ns):
        found.append(f"{a.name}: the points' times differ")
    if [(e.time_ns, e.message) for e in left.log] != [(e.time_ns, e.message) for e in right.log]:
        found.append(f"{a.name}: the FMUs' logs differ")
    for key in sorted(keys_a):
        x, y = np.asarray(left[key]), np.asarray(right[key])
        if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
            found.append(f"{a.name}: {key} differs ({x.shape} vs {y.shape})")
    return found


def compare(dir_a: Path, dir_b: Path) -> int:
    files = sorted(p.name for p in dir_a.glob("*.mcap"))
    missing = sorted({p.name for p in dir_b.glob("*.mcap")} ^ set(files))
    found = [f"{name}: in one directory only" for name in missing]
    for name in files:
        if (dir_b / name).is_file():
            found += differences(dir_a / name, dir_b / name)
    for line in found:
        print(line)
    print(f"{len(files)} files compared, {len(found)} differences")
    return 1 if found else 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("out", type=Path)
    rec.add_argument("--hapticfmu", default="hapticfmu")
    cmp = sub.add_parser("compare")
    cmp.add_argument("a", type=Path)
    cmp.add_argument("b", type=Path)
    args = parser.parse_args()
    if args.what == "record":
        record(args.out, args.hapticfmu)
    else:
        sys.exit(compare(args.a, args.b))


if __name__ == "__main__":
    main()
