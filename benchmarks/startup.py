"""How much of `hapticfmu run` is outside the stepping loop: its start-up and shutdown.

Usage: python benchmarks/startup.py [--repeat N] [--scenario NAME] [--before REV] [--realtime]

Times the whole command (a subprocess, warm FMU cache) at two stop times and fits a line
through the medians: its intercept is the start-up and shutdown (imports, scenario and cache
lookup, FMU extraction and instantiation, recorder, finish), its slope the seconds per
simulated second. Also the import of ``orchestrator.cli`` alone, and bare interpreter start.
With ``--before REV``, the same figures for a git revision of this checkout (its ``src`` put
first on PYTHONPATH), measured interleaved with the working tree's so the load is shared.
With ``--realtime``, the commands are paced (``run --realtime``; stop times 0.01 and 1 s).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IMPORT = ("import time; t = time.perf_counter(); import orchestrator.cli; "
          "print(time.perf_counter() - t)")


def _env(src: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(src), *filter(None, [env.get("PYTHONPATH")])])
    return env


def run_seconds(env: dict[str, str], scenario: str, stop: float, out: Path,
                extra: tuple[str, ...] = ()) -> tuple[float, float]:
    """(wall, CPU) seconds of one command; CPU (user + system, the recording process's
    included) is what a loaded machine disturbs least."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", scenario, "--stop-time",
                    repr(stop), "-o", str(out), *extra], check=True, capture_output=True,
                   env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def import_seconds(env: dict[str, str]) -> float:
    proc = subprocess.run([sys.executable, "-c", IMPORT], check=True, capture_output=True,
                          text=True, env=env)
    return float(proc.stdout)


def bare_seconds() -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    return time.perf_counter() - start


def checkout(rev: str, into: Path) -> Path:
    """``src`` and ``fmus`` of ``rev``, extracted under ``into``; returns its ``src``."""
    archive = into / "rev.tar"
    with archive.open("wb") as file:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src", "fmus"], check=True,
                       stdout=file)
    with tarfile.open(archive) as tar:
        tar.extractall(into / "tree", filter="data")
    return into / "tree" / "src"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--scenario", default="paper-proposed")
    parser.add_argument("--stop-times", type=float, nargs=2, metavar=("SHORT", "LONG"))
    parser.add_argument("--before", metavar="REV", help="Also measure this git revision.")
    parser.add_argument("--realtime", action="store_true", help="Pace the runs (real time).")
    args = parser.parse_args()
    short, long = args.stop_times or ((0.01, 1.0) if args.realtime else (0.01, 10.0))
    extra = ("--realtime", "1") if args.realtime else ()
    with tempfile.TemporaryDirectory(prefix="hapticfmu-startup-") as tmp:
        tmpdir = Path(tmp)
        trees = {"after": _env(None)}
        if args.before:
            trees = {"before": _env(checkout(args.before, tmpdir)), **trees}
        for env in trees.values():  # warm: FMUs built, bytecode compiled, files cached
            run_seconds(env, args.scenario, short, tmpdir / "warm.mcap", extra)
        times: dict[tuple[str, str], list[float]] = {}
        for _ in range(args.repeat):
            for name, env in trees.items():
                for kind, stop in (("short", short), ("long", long)):
                    wall, cpu = run_seconds(env, args.scenario, stop, tmpdir / "r.mcap",
                                            extra)
                    times.setdefault((name, kind), []).append(wall)
                    times.setdefault((name, f"{kind} cpu"), []).append(cpu)
                times.setdefault((name, "import"), []).append(import_seconds(env))
            times.setdefault(("python", "bare"), []).append(bare_seconds())
    m = {key: statistics.median(values) for key, values in times.items()}
    print(f"{args.scenario}{' --realtime' if extra else ''}, --stop-time {short:g} and "
          f"{long:g}, median of {args.repeat}; "
          f"bare interpreter start {m['python', 'bare'] * 1e3:.0f} ms")
    for name in trees:
        line = []
        for label, short_key, long_key in (("wall", "short", "long"),
                                           ("CPU", "short cpu", "long cpu")):
            slope = (m[name, long_key] - m[name, short_key]) / (long - short)
            intercept = m[name, short_key] - slope * short
            line.append(f"{label} {intercept:.3f} s (+{slope * 1e3:.0f} ms per simulated s)")
        print(f"{name:6s}: start-up + shutdown {', '.join(line)}; whole command at {short:g} "
              f"s {m[name, 'short']:.3f} s; import orchestrator.cli "
              f"{m[name, 'import'] * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
