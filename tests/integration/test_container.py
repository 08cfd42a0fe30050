"""``hapticfmu export-fmu``: the whole loop as one FMU, against our Jacobi master."""

from __future__ import annotations

import functools
import re
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from orchestrator import prepare, simulate
from orchestrator.core import stepper
from orchestrator.core.fmu import CONTAINER_NOTES
from orchestrator.core.master import ArrayRecorder

from helpers.cli import in_process

STOP, STEP = 1.0, 1e-3
AMPLITUDE, OMEGA = 2.0, 10.0


@pytest.fixture(scope="module")
def exported(fmus, tmp_path_factory):
    """The loop FMUs, exported through the command line's function in this process (the
    refusal below goes through the real command line)."""
    made = {}

    def export(scenario: str, *args: str):
        key = (scenario, *args)
        if key not in made:
            out = tmp_path_factory.mktemp("container") / "loop.fmu"
            proc = in_process("export-fmu", scenario, *args, "-o", str(out), cwd=out.parent)
            assert proc.returncode == 0, proc.stderr
            made[key] = out
        return made[key]

    return export


@functools.cache  # (three tests compare with the same run)
def ours(scenario: str, *assignments: str) -> dict[str, np.ndarray]:
    recorder = ArrayRecorder()
    simulate(prepare(scenario, list(assignments), stop_time=STOP, master="jacobi"), [recorder])
    return recorder.arrays()


def force(names: list[str], values) -> np.ndarray:
    times = np.arange(0.0, STOP + STEP / 2, STEP)
    signal = np.zeros(len(times), dtype=[("time", float)] + [(n, float) for n in names])
    signal["time"] = times
    for name, value in zip(names, values):
        signal[name] = value(times) if callable(value) else value
    return signal


def assert_same(theirs, expected: dict[str, np.ndarray]) -> None:
    compared = [name for name in expected if name in theirs.dtype.names]
    assert len(compared) == len(theirs.dtype.names) - 1  # every output but time
    for name in compared:
        np.testing.assert_allclose(theirs[name], expected[name], rtol=1e-9, atol=1e-9,
                                   err_msg=name)
    assert np.abs(expected["plant.x" if "plant.x" in expected else "plant.x_x"]).max() > 1e-3


@pytest.mark.parametrize("scenario", ["paper-proposed", "paper6-proposed"])
def test_the_loop_fmu_validates_and_declares_units_and_no_feedthrough(exported, scenario):
    path = exported(scenario)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == (["F_h"] if scenario == "paper-proposed"
                      else [f"F_h_{a}" for a in ("x", "y", "z", "rx", "ry", "rz")])
    outputs = {v.name: v.unit for v in md.modelVariables if v.causality == "output"}
    assert outputs["wall.F" if scenario == "paper-proposed" else "wall.F_x"] == "N"
    assert outputs["plant.x" if scenario == "paper-proposed" else "plant.x_rx"] in ("m", "rad")
    assert all(outputs.values())
    assert all(not unknown.dependencies for unknown in md.outputs)


def test_driven_by_a_constant_force_it_is_our_jacobi_run(exported):
    theirs = simulate_fmu(str(exported("paper-proposed")), stop_time=STOP, output_interval=STEP,
                          input=force(["F_h"], [AMPLITUDE]))
    assert_same(theirs, ours("paper-proposed"))


def test_driven_by_fmpy_with_a_sine_it_is_our_run_with_that_input(exported):
    sine = lambda t: AMPLITUDE * np.sin(OMEGA * t)  # noqa: E731
    theirs = simulate_fmu(str(exported("paper-proposed")), stop_time=STOP, output_interval=STEP,
                          input=force(["F_h"], [sine]))
    assert_same(theirs, ours("paper-proposed", "operator.waveform=1",
                             f"operator.omega={OMEGA}", f"operator.amplitude={AMPLITUDE}"))


def test_with_its_operator_inside_it_runs_the_scenario_alone(exported):
    path = exported("paper-proposed", "--with-operator", "--set", "wall.K=300")
    md = read_model_description(str(path))
    assert [v.name for v in md.modelVariables if v.causality == "input"] == []
    theirs = simulate_fmu(str(path), stop_time=STOP, output_interval=STEP)
    assert_same(theirs, ours("paper-proposed", "wall.K=300"))


def test_the_six_dof_loop_fmu_is_our_jacobi_run(exported):
    names = [f"F_h_{a}" for a in ("x", "y", "z", "rx", "ry", "rz")]
    theirs = simulate_fmu(str(exported("paper6-proposed")), stop_time=STOP,
                          output_interval=STEP, input=force(names, [AMPLITUDE, 0, 0, 0, 0, 0]))
    assert_same(theirs, ours("paper6-proposed"))


def test_a_c_host_runs_the_loop_fmu(exported, c_host, tmp_path):
    from test_c_host import run_c_host

    path = exported("paper-proposed")
    md = read_model_description(str(path))
    proc = run_c_host(c_host, path, tmp_path / "fresh", {})  # env -i
    assert proc.returncode == 0, proc.stderr
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    theirs = dict(zip(outputs, map(float, proc.stdout.split())))
    # The C host holds its inputs at 0.3 + 0.1 i over 200 steps of 1 ms: F_h = 0.3 N.
    expected = simulate(prepare("paper-proposed", ["operator.amplitude=0.3"], stop_time=0.2,
                                master="jacobi"), []).final
    del expected["operator.F"]  # outside the container: its input
    assert set(theirs) == set(expected)
    for name, value in expected.items():
        assert theirs[name] == pytest.approx(value, rel=1e-9, abs=1e-12), name


def test_what_cannot_be_a_container_is_refused_in_one_line(run_cli, tmp_path, capsys):
    from orchestrator.cli.app import run_command

    multirate = tmp_path / "multirate.toml"
    multirate.write_text('extends = "paper-proposed"\nname = "multirate"\n\n'
                         "[components.controller]\nstep = 0.002\n")
    proc = run_cli("export-fmu", str(multirate), "-o", str(tmp_path / "x.fmu"))
    assert proc.returncode == 2, proc.stderr
    said = "component 'controller' steps every 2 base steps"
    assert said in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    capsys.readouterr()  # the other refusal through the command line's function, here
    assert run_command(["export-fmu", "-o", str(tmp_path / "missing" / "loop.fmu")]) == 2
    stderr = capsys.readouterr().err
    assert "cannot write" in stderr and len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / "missing").exists()


def test_the_inner_fmus_carry_the_scenarios_values(exported, tmp_path):
    path = exported("paper-proposed")
    with zipfile.ZipFile(path) as archive:
        inner = [n for n in archive.namelist() if n.endswith("resources/hapticfmu_start.json")]
    assert len(inner) >= 4  # plant (load), wall, controller (Bc), dob: the scenario sets them


# The docs' fmpy example drops the container runtime's start-up notes with this logger
# (docs/fmus.md, "A worked example: a Python notebook").
FMPY_RUN = """
import sys
import numpy as np
from fmpy import simulate_fmu

NOTES = {"FMUContainer 'V2.0'", "Solver configure....",
         "Container use PARALLEL mode with MONO thread."}
LEVELS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]


def quiet(env, instance, status, category, message):
    if message.decode() not in NOTES:
        print(f"[{LEVELS[status]}] {message.decode()}")


loop, mode, force, out = sys.argv[1:]
result = simulate_fmu(loop, stop_time=1.0, output_interval=1e-3, input=np.load(force),
                      logger=quiet if mode == "quiet" else None)
np.save(out, result)
"""


def _fmpy_run(loop, mode: str, tmp_path):
    np.save(tmp_path / "force.npy", force(["F_h"], [AMPLITUDE]))
    proc = subprocess.run([sys.executable, "-c", FMPY_RUN, str(loop), mode,
                           str(tmp_path / "force.npy"), str(tmp_path / f"{mode}.npy")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout + proc.stderr, np.load(tmp_path / f"{mode}.npy")


def test_an_fmpy_run_of_the_loop_prints_no_error(exported, tmp_path):
    """fmpy's own logger shows the toolbox 2.0 runtime's notes as [WARNING] and [ERROR];
    they are exactly what we filter, and the filtered run prints no [ERROR] and is our
    Jacobi run."""
    loud, _ = _fmpy_run(exported("paper-proposed"), "default", tmp_path)
    flagged = re.findall(r"^\[(?:WARNING|ERROR)\] (.*)$", loud, re.MULTILINE)
    assert "[ERROR] Solver configure...." in loud  # else the toolbox changed: drop the filter
    assert set(flagged) == CONTAINER_NOTES
    printed, theirs = _fmpy_run(exported("paper-proposed"), "quiet", tmp_path)
    assert "[ERROR]" not in printed and "[WARNING]" not in printed, printed
    assert_same(theirs, ours("paper-proposed"))


def test_our_master_records_the_containers_notes_as_information(exported, tmp_path):
    scenario = tmp_path / "with-loop.toml"
    scenario.write_text(f"""name = "with-loop"
[experiment]
stop_time = 0.01
step = 0.001
[components.operator]
fmu = "operator"
[components.loop]
fmu = "{exported("paper-proposed")}"
[connections]
"operator.F" = ["loop.F_h"]
""")
    result = simulate(prepare(str(scenario), []), [])
    notes = [m for m in result.log if m.message in CONTAINER_NOTES]
    assert {m.message for m in notes} == CONTAINER_NOTES and all(m.status == 0 for m in notes)
    assert [m.message for m in result.log if m.status >= 1] == []
    if stepper.library() is not None:  # its logger formats the messages: "%s" no more
        assert "5 FMUs to be loaded (5 CS, 0 ME)." in {m.message for m in result.log}
    assert result.final["loop.wall.F"] < 0  # the loop ran, pushed by the operator


def test_a_recording_of_the_loop_fmu_reads_back_under_its_dotted_names(exported, tmp_path):
    """The loop FMU's outputs are named ``plant.x``...: no ROS 1 field name, so the schema
    writes ``plant_x`` and keeps the name, and the reader gives ``loop.plant.x`` back."""
    from hapticfmu.results import read
    from orchestrator import McapRecorder

    scenario = tmp_path / "with-loop.toml"
    scenario.write_text(f"""name = "with-loop"
[experiment]
stop_time = 0.2
step = 0.001
[components.operator]
fmu = "operator"
[components.loop]
fmu = "{exported("paper-proposed")}"
[connections]
"operator.F" = ["loop.F_h"]
""")
    recorder = ArrayRecorder()
    result = simulate(prepare(str(scenario), []), [recorder, McapRecorder(tmp_path / "r.mcap")])
    recording = read(tmp_path / "r.mcap")
    expected = recorder.arrays()
    assert set(expected) <= set(recording) and "loop.plant.x" in expected
    for name, values in expected.items():
        assert np.array_equal(recording[name], values), name
    assert recording.units["loop.plant.x"] == "m" and recording.units["loop.wall.F"] == "N"
    assert result.final["loop.plant.x"] > 0
