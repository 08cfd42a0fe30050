"""Master overhead: the orchestrator's cost per macro step over the FMI floor.

Usage: python benchmarks/master_overhead.py [SCENARIO] [--steps N] [--repeat R] [--fmi 2|3]
                                          [--against REF | --fmi-versions]

The floor is the same FMUs, loaded the same way, driven by a minimal straight-line loop of
its own (planned here, not by the master): per component in the Gauss-Seidel order, the raw
fmi2SetReal of the inputs that depend on components resolved before it (after their copies)
and the fmi2GetReal of its outputs, then the remaining inputs, then every fmi2DoStep, on
pre-built ctypes arrays, with no status check (with ``--fmi 3``, the FMI 3 FMUs and their
fmi3SetFloat64, fmi3GetFloat64 and fmi3DoStep). Both are timed back to back on fresh
instances; the figure is the median of the paired ratios. With ``--against REF`` the same
benchmark of git revision REF (its own code and FMUs, in a worktree) runs in alternation with
this one, R times, each run the median of 5 pairs: the two ratios share the machine's moods.

With ``--fmi-versions`` the FMI 3 FMUs are timed against their FMI 2 twins instead, in
alternation in one process: the master's per-step cost (its loop's time) and the floor's (in
this thread's CPU time, which other processes disturb less), each the median of the paired
ratios FMI 3 / FMI 2. Then the layers alone, in C with no Python in the calls
(fmi_layers.c): a get and a set of the wall's twins, ns per call.

The run is N steps of the scenario's own base step. A multi-rate scenario is refused: the
floor steps every FMU at every base step, so the two would not do the same work.
"""

from __future__ import annotations

import argparse
import ctypes
import re
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from orchestrator import prepare, simulate
from orchestrator.core.fmu import FmuInstance
from orchestrator.core.system import kind
from orchestrator.errors import HapticFmuError

ROOT = Path(__file__).resolve().parents[1]


def _floor_plan(system, instances, outputs):
    """Per component in evaluation order: (handle, set_real, input port or None, copies,
    get_real, output port); and the late inputs (handle, set_real, port, copies)."""
    position = {name: i for i, name in enumerate(system.evaluation_order)}
    plan, late = [], []

    def port_and_copies(inst, connections):
        port = inst.real_port([c.dst_var for c in connections])
        return port, [(port.values, i, outputs[c.src].values,
                       outputs[c.src].names.index(c.src_var)) for i, c in enumerate(connections)]

    for name in system.evaluation_order:
        comp, inst = system.components[name], instances[name]
        inputs = [c for c in system.connections if c.dst == name]
        early = [c for c in inputs if comp.feedthrough and position[c.src] < position[name]]
        port, copies = port_and_copies(inst, early) if early else (None, [])
        plan.append((inst.hot.set_reals, port and inst.value_args(port), copies,
                     inst.hot.get_reals, inst.value_args(outputs[name])))
        rest = [c for c in inputs if c not in early]
        if rest:
            port, copies = port_and_copies(inst, rest)
            late.append((inst.hot.set_reals, inst.value_args(port), copies))
    return plan, late


def floor_seconds(system, steps: int, clock=time.perf_counter) -> float:
    exp = system.experiment
    with tempfile.TemporaryDirectory() as work:
        instances = {n: FmuInstance(c, Path(work), lambda *a: None)
                     for n, c in system.components.items()}
        try:
            for inst in instances.values():
                inst.initialize(exp.start_time, exp.stop_time)
            outputs = {n: inst.real_port([v for v in system.components[n].outputs
                                          if kind(system.components[n].variables[v]) == "Real"])
                       for n, inst in instances.items()}
            plan, late = _floor_plan(system, instances, outputs)
            now = ctypes.c_double(0.0)
            h, t0 = exp.step, exp.start_time
            stepping = [(inst.hot.do_step, inst.step_args(now, h)) for inst in instances.values()]
            start = clock()
            for k in range(steps):
                for set_real, set_args, copies, get_real, get_args in plan:
                    if set_args is not None:
                        for dst, i, src, j in copies:
                            dst[i] = src[j]
                        set_real(*set_args)
                    get_real(*get_args)
                for set_real, set_args, copies in late:
                    for dst, i, src, j in copies:
                        dst[i] = src[j]
                    set_real(*set_args)
                now.value = t0 + k * h
                for do_step, step_args in stepping:
                    do_step(*step_args)
            return clock() - start
        finally:
            for inst in instances.values():
                inst.close()


def benchmarked(scenario: str, steps: int, fmi: int = 2):
    """The system ``steps`` of its own base steps long, of FMI ``fmi`` FMUs; SystemExit (one
    line) for a scenario the floor cannot match: a multi-rate one, or one that does not
    load."""
    try:
        system = prepare(scenario, fmi=fmi)
        exp = system.experiment
        slow = {n: c.decimation for n, c in system.components.items() if c.decimation != 1}
        if slow:
            raise SystemExit(
                f"master_overhead: scenario '{system.scenario.name}' is multi-rate "
                f"({', '.join(f'{n} every {d} steps' for n, d in slow.items())}): the floor "
                f"steps every FMU every step, so it would compare unequal work")
        return prepare(scenario, stop_time=exp.start_time + steps * exp.step, fmi=fmi)
    except HapticFmuError as exc:
        raise SystemExit(f"master_overhead: {exc}") from None


def measure(scenario: str, steps: int, repeat: int, fmi: int = 2) -> tuple[float, float, float]:
    """(median floor [s], median master [s], median of the paired ratios)."""
    system = benchmarked(scenario, steps, fmi)
    ratios, floors, masters = [], [], []
    for _ in range(repeat):
        floor = floor_seconds(system, steps)
        master = simulate(system).loop_seconds
        floors.append(floor)
        masters.append(master)
        ratios.append(master / floor)
    return statistics.median(floors), statistics.median(masters), statistics.median(ratios)


def fmi_versions(scenario: str, steps: int, repeat: int) -> None:
    """FMI 3 against FMI 2, the master and the floor, alternately in this process."""
    systems = {fmi: benchmarked(scenario, steps, fmi) for fmi in (2, 3)}
    seconds: dict[tuple[str, int], list[float]] = {}
    for _ in range(repeat):
        for fmi, system in systems.items():
            seconds.setdefault(("floor", fmi), []).append(
                floor_seconds(system, steps, time.thread_time))
            seconds.setdefault(("master", fmi), []).append(simulate(system).loop_seconds)
    print(f"scenario {scenario}: {steps} steps, median of {repeat}, FMI 3 against FMI 2")
    for what in ("floor", "master"):
        two, three = seconds[(what, 2)], seconds[(what, 3)]
        ratio = statistics.median(b / a for a, b in zip(two, three))
        print(f"{what:6s}: FMI 2 {statistics.median(two) / steps * 1e6:6.1f} us/step, FMI 3 "
              f"{statistics.median(three) / steps * 1e6:6.1f} us/step, FMI 3 / FMI 2 "
              f"{ratio:.3f} (median of paired ratios)")
    print(_layer_costs(), end="")


def _layer_costs() -> str:
    """fmi_layers.c's lines: the entry layers' own cost per call, in C."""
    import fmpy
    from fmpy import read_model_description

    from orchestrator.supply.build import ensure_fmu

    with tempfile.TemporaryDirectory() as tmp:
        where, ids = Path(tmp), []
        for fmi in (2, 3):
            fmu = ensure_fmu("wall", fmi=fmi)
            zipfile.ZipFile(fmu).extractall(where / f"fmi{fmi}")
            md = read_model_description(str(fmu))
            ids.append(md.guid)
        vr = {v.name: str(v.valueReference) for v in md.modelVariables}
        binary = where / "fmi_layers"
        subprocess.run(["cc", "-O2", "-I", str(Path(fmpy.__file__).parent / "c-code"), "-o",
                        str(binary), str(ROOT / "benchmarks" / "fmi_layers.c"), "-ldl"],
                       check=True)
        return subprocess.run([str(binary), str(where / "fmi2"), str(where / "fmi3"), *ids,
                               vr["x"], vr["v"], vr["F"]], capture_output=True, text=True,
                              check=True, env={}).stdout


def against(ref: str, scenario: str, steps: int, repeat: int) -> None:
    """This revision and ``ref``, alternately, ``repeat`` times, each in a process of its own
    (the median of 5 paired ratios a process)."""
    with tempfile.TemporaryDirectory(prefix="master-overhead-") as tmp:
        tree = Path(tmp) / "ref"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), ref],
                       check=True, capture_output=True)
        try:
            ratios: dict[str, list[float]] = {"this": [], ref: []}
            for _ in range(repeat):
                for label, root in (("this", ROOT), (ref, tree)):
                    env = {"PYTHONPATH": str(root / "src"), "HAPTICFMU_CACHE":
                           str(Path(tmp) / f"cache-{label == 'this'}"), "PATH": "/usr/bin:/bin"}
                    proc = subprocess.run(
                        [sys.executable, str(root / "benchmarks" / "master_overhead.py"),
                         scenario, "--steps", str(steps), "--repeat", "5"],
                        capture_output=True, text=True, env=env, check=True)
                    ratios[label].append(float(re.search(r"master / floor\s*:\s*([\d.]+)x",
                                                         proc.stdout)[1]))
            for label, values in ratios.items():
                print(f"{label:>12}: master / floor {statistics.median(values):.3f}x "
                      f"(median of {len(values)}: {', '.join(f'{v:.3f}' for v in values)})")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(tree)], capture_output=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="paper-proposed")
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=11)
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                        help="FMI version of the built-in FMUs")
    parser.add_argument("--against", metavar="REF", help="git revision to compare with")
    parser.add_argument("--fmi-versions", action="store_true",
                        help="time the FMI 3 FMUs against their FMI 2 twins")
    args = parser.parse_args()
    benchmarked(args.scenario, args.steps, args.fmi)  # refused here, before any worktree
    if args.fmi_versions:
        fmi_versions(args.scenario, args.steps, args.repeat)
        return
    if args.against:
        against(args.against, args.scenario, args.steps, args.repeat)
        return
    floor, master, ratio = measure(args.scenario, args.steps, args.repeat, args.fmi)
    print(f"scenario {args.scenario}: {args.steps} steps, median of {args.repeat}, "
          f"FMI {args.fmi}")
    print(f"FMI floor (raw calls)   : {floor / args.steps * 1e6:6.1f} us/step")
    print(f"hapticfmu master        : {master / args.steps * 1e6:6.1f} us/step")
    print(f"master / floor          : {ratio:6.3f}x (median of paired ratios)")


if __name__ == "__main__":
    main()
