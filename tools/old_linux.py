"""Run every component FMU on an older Linux, Debian 11, and compare it with this machine.

    sudo python tools/old_linux.py [--root DIR] [--fmus DIR]

Makes once (then reuses) a Debian 11 root: ``debootstrap --variant=minbase`` with python3,
python3-venv and python3-pip (glibc 2.31, Python 3.9.2), and a venv in it holding fmpy from the
package registry. Its default place is ``<cache>/old-linux/debian-11`` (the FMU cache,
``$HAPTICFMU_CACHE`` or ``~/.cache/hapticfmu``); ``$HAPTICFMU_OLD_LINUX_ROOT`` or ``--root``
put it elsewhere. It builds the seventeen component FMUs in FMI 2.0 and in FMI 3.0 (or takes
those of ``--fmus``), copies them in, and runs the same driver (tools/fmu_drive.py: every Real
input a small sine, every output read after every step) in the root and here. Every FMU must
load there and end where it ends here, each output to 1e-12 relative. Prints a table; exits 0
when all match, 1 when any FMU fails, 2 on bad usage (not root, no FMU in --fmus). Needs root
(debootstrap, chroot, mounting /proc) and Debian's apt to install debootstrap if it is missing.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from fmpy import read_model_description

from orchestrator.supply.build import build_all, cache_dir

SUITE = "bullseye"  # Debian 11
PACKAGES = "python3,python3-venv,python3-pip"
VENV = "/opt/venv"
WORK = "/opt/hapticfmu-check"  # inside the root
READY = "hapticfmu-old-linux.json"  # in the root: what it holds, written once it is complete
PIP_FILES = (Path("/etc/pip.conf"), Path.home() / ".config/pip/pip.conf",
             Path("/etc/ssl/certs/ca-certificates.crt"))
STEP, STEPS, TOLERANCE = 1e-3, 300, 1e-12
# The sources, which have no input, run a multisine (waveform 4) rather than their step.
PARAMETERS = {"HapticOperator.fmu": {"waveform": 4},
              "HapticOperator6.fmu": {"waveform_x": 4, "waveform_rz": 1, "amplitude_rz": 0.1}}
DRIVER = Path(__file__).with_name("fmu_drive.py")


def default_root() -> Path:
    return Path(os.environ.get("HAPTICFMU_OLD_LINUX_ROOT") or cache_dir() / "old-linux"
                / "debian-11")


def debian_mirror(sources: Path = Path("/etc/apt/sources.list.d/debian.sources")) -> str:
    """The first Debian archive (not its security suites) of this machine's apt sources."""
    if sources.is_file():
        for paragraph in sources.read_text().split("\n\n"):
            fields = dict(line.split(":", 1) for line in paragraph.splitlines()
                          if ":" in line and not line.startswith(("#", " ")))
            uris, suites = fields.get("URIs", "").split(), fields.get("Suites", "")
            if uris and "security" not in suites:
                return uris[0]
    return "http://deb.debian.org/debian"


def _run(command: list[str], **kwargs) -> subprocess.CompletedProcess:
    proc = subprocess.run(command, capture_output=True, text=True, **kwargs)
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        raise RuntimeError(f"{' '.join(command[:4])} ... failed ({proc.returncode}):\n{tail}")
    return proc


def _ensure_debootstrap() -> None:
    if shutil.which("debootstrap") and shutil.which("gpgv"):
        return
    install = ["apt-get", "install", "-y", "-q", "debootstrap", "gpgv"]
    if subprocess.run(install, capture_output=True).returncode != 0:
        _run(["apt-get", "update", "-q"])
        _run(install)


@contextlib.contextmanager
def _proc_mounted(root: Path) -> Iterator[None]:
    (root / "proc").mkdir(exist_ok=True)
    _run(["mount", "-t", "proc", "proc", str(root / "proc")])
    try:
        yield
    finally:
        subprocess.run(["umount", str(root / "proc")], check=False)


def _setup_env() -> dict[str, str]:
    """This machine's environment (its network settings reach pip in the root) without what
    points at its own Pythons."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("PYTHON") and k not in ("VIRTUAL_ENV", "PATH", "HOME")}
    return {**env, "PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "HOME": "/root"}


def _in_root(root: Path, *command: str, env: dict[str, str] | None = None) -> str:
    chroot = shutil.which("chroot") or "/usr/sbin/chroot"
    return _run([chroot, str(root), *command], env=env or _setup_env()).stdout


def make_root(root: Path) -> None:
    """debootstrap Debian 11 at ``root`` with fmpy in a venv (built aside, then renamed)."""
    _ensure_debootstrap()
    partial = root.with_name(root.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.parent.mkdir(parents=True, exist_ok=True)
    _run(["debootstrap", "--variant=minbase", f"--include={PACKAGES}", SUITE, str(partial),
          debian_mirror()])
    for path in PIP_FILES:  # pip in the root reaches the registry as this machine's does
        if path.is_file():
            inside = partial / path.relative_to("/")
            inside.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(path, inside)
    with _proc_mounted(partial):
        _in_root(partial, "python3", "-m", "venv", VENV)
        _in_root(partial, f"{VENV}/bin/pip", "install", "-q", "fmpy")
        versions = _in_root(partial, f"{VENV}/bin/python", "-c",
                            "import fmpy, platform; print(platform.python_version(), "
                            "fmpy.__version__, ' '.join(platform.libc_ver()))")
    python, fmpy_version, libc = versions.split(maxsplit=2)
    (partial / READY).write_text(json.dumps({"suite": SUITE, "python": python,
                                             "fmpy": fmpy_version, "libc": libc.strip()}))
    shutil.rmtree(root, ignore_errors=True)
    partial.rename(root)


def inputs_for(fmu_dir: Path, fmus: list[Path]) -> dict:
    """Every Real input of every FMU (by its path in ``fmu_dir``): a small sine of its own
    amplitude, frequency, phase; computed here, so both runs get the same bits."""
    times = [k * STEP for k in range(STEPS)]
    inputs = {}
    for fmu in fmus:
        names = [v.name for v in read_model_description(str(fmu)).modelVariables
                 if v.type in ("Real", "Float64") and v.causality == "input"]
        inputs[fmu.relative_to(fmu_dir).as_posix()] = {
            name: [0.01 * (1 + i % 3) * math.sin((10.0 + 3 * i) * t + 0.3 * i) for t in times]
            for i, name in enumerate(names)}
    return {"step": STEP, "steps": STEPS, "inputs": inputs, "parameters": PARAMETERS}


def drive_here(fmu_dir: Path, spec: Path, out: Path) -> dict:
    _run([sys.executable, str(DRIVER), str(fmu_dir), str(spec), str(out)])
    return json.loads(out.read_text())


def drive_there(root: Path, fmu_dir: Path, spec: dict) -> dict:
    work = root / WORK.lstrip("/")
    shutil.rmtree(work, ignore_errors=True)
    shutil.copytree(fmu_dir, work / "fmus")
    shutil.copy(DRIVER, work / DRIVER.name)
    (work / "inputs.json").write_text(json.dumps(spec))
    bare = {"PATH": "/usr/bin:/bin", "HOME": "/root", "LANG": "C.UTF-8"}  # a Debian 11 shell
    with _proc_mounted(root):
        _in_root(root, f"{VENV}/bin/python", f"{WORK}/{DRIVER.name}", f"{WORK}/fmus",
                 f"{WORK}/inputs.json", f"{WORK}/out.json", env=bare)
    return json.loads((work / "out.json").read_text())


def _deviation(a: float, b: float) -> float:
    scale = max(abs(a), abs(b))
    return abs(a - b) / scale if scale > 0 else 0.0


def compare(here: dict, there: dict) -> tuple[str, str, str]:
    """(end deviation, deviation over every row, verdict) of one FMU's two runs."""
    for side, run in (("here", here), ("Debian 11", there)):
        if "error" in run:
            return "-", "-", f"FAIL: {side}: {run['error']}"
    if here["outputs"] != there["outputs"] or len(here["rows"]) != len(there["rows"]):
        return "-", "-", "FAIL: different outputs or rows"
    end = max((_deviation(a, b) for a, b in zip(here["rows"][-1], there["rows"][-1])),
              default=0.0)
    every = max((_deviation(a, b) for ra, rb in zip(here["rows"], there["rows"])
                 for a, b in zip(ra, rb)), default=0.0)
    verdict = "ok" if end <= TOLERANCE else f"FAIL: end differs by {end:.2e} > {TOLERANCE:g}"
    return f"{end:.2e}", f"{every:.2e}", verdict


def report(here: dict, there: dict) -> bool:
    """Print the table (and each failure in full below it); True if every FMU matched."""
    for label, run in (("this machine", here), ("Debian 11   ", there)):
        print(f"{label}: Python {run['host']['python']}, fmpy {run['host']['fmpy']}, "
              f"{run['host']['libc']}")
    rows = [("FMU", "outputs", "end: max rel. dev.", "all rows: max rel. dev.", "result")]
    failures = []
    for name in sorted(here["fmus"]):
        a, b = here["fmus"][name], there["fmus"].get(name, {"error": "not run"})
        end, every, verdict = compare(a, b)
        if verdict != "ok":
            failures.append(f"{name}: {verdict.removeprefix('FAIL: ')}")
            verdict = f"FAIL ({len(failures)})"
        rows.append((name, str(len(a.get("outputs", []))), end, every, verdict))
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    for row in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(row, widths)) + "  " + row[4])
    for number, failure in enumerate(failures, 1):
        print(f"({number}) {failure}")
    print(f"{len(rows) - 1 - len(failures)} of {len(rows) - 1} FMUs load on Debian 11 and end "
          f"where they end here (tolerance {TOLERANCE:g} relative, {STEPS} steps of {STEP:g} s)")
    return not failures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", type=Path, default=None, help="the Debian 11 root")
    parser.add_argument("--fmus", type=Path, default=None,
                        help="a folder of FMUs to check (default: build all seventeen, "
                             "FMI 2 and 3)")
    args = parser.parse_args(argv)
    if os.geteuid() != 0:
        print("old_linux: needs root (debootstrap, chroot, mount)", file=sys.stderr)
        return 2
    root = args.root or default_root()
    started = time.perf_counter()
    if not (root / READY).is_file():
        print(f"making the Debian 11 root at {root} (debootstrap, fmpy; a few minutes)")
        make_root(root)
        print(f"root made in {time.perf_counter() - started:.0f} s")
    else:
        print(f"Debian 11 root: {root} (cached)")
    with tempfile.TemporaryDirectory(prefix="hapticfmu-old-linux-") as tmp:
        fmu_dir = args.fmus or Path(tmp) / "fmus"
        if args.fmus is None:
            for fmi in (2, 3):
                build_all(out_dir=fmu_dir / f"fmi{fmi}", fmi=fmi)
        fmus = sorted(fmu_dir.rglob("*.fmu"))
        if not fmus:
            print(f"old_linux: {fmu_dir}: no .fmu file", file=sys.stderr)
            return 2
        spec = inputs_for(fmu_dir, fmus)
        (Path(tmp) / "inputs.json").write_text(json.dumps(spec))
        here = drive_here(fmu_dir, Path(tmp) / "inputs.json", Path(tmp) / "here.json")
        there = drive_there(root, fmu_dir, spec)
    ok = report(here, there)
    print(f"total {time.perf_counter() - started:.0f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
