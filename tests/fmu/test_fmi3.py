"""The FMI 3.0 FMUs, twins of the FMI 2.0 ones (one model, one runtime, another entry layer):
valid for fmpy and fmu-manipulation-toolbox, equal to their twins in fmpy and in a C host, and
their FMU state."""

from __future__ import annotations

import ctypes
import json
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave, fmi3Float64, fmi3ValueReference
from fmpy.validation import validate_fmu

from orchestrator.supply.build import BUILTIN_FMUS

from helpers import TESTS

KEYS = sorted(BUILTIN_FMUS)
HERE = TESTS
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


@pytest.mark.parametrize("key", KEYS)
def test_fmpy_validates_every_fmi3_fmu_with_no_problem(fmus3, key):
    assert read_model_description(str(fmus3[key])).fmiVersion == "3.0"
    assert validate_fmu(str(fmus3[key])) == []


def _by_name(md) -> dict:
    return {v.name: v for v in md.modelVariables if v.causality != "independent"}


def _dependencies(unknowns) -> dict[str, list[str]]:
    return {u.variable.name: sorted(d.name for d in u.dependencies) for u in unknowns}


@pytest.mark.parametrize("key", KEYS)
def test_the_description_is_the_fmi2_ones_in_fmi3_form(fmus, fmus3, key):
    md2, md3 = (read_model_description(str(f[key])) for f in (fmus, fmus3))
    assert md3.guid and md3.guid != md2.guid  # two private namespaces in one process
    assert md3.coSimulation.modelIdentifier == md2.coSimulation.modelIdentifier
    xml = ET.fromstring(zipfile.ZipFile(fmus3[key]).read("modelDescription.xml"))
    flags = xml.find("CoSimulation").attrib  # type: ignore[union-attr]
    assert {k: flags[k] for k in ("needsExecutionTool", "hasEventMode", "canGetAndSetFMUState",
                                  "canSerializeFMUState")} == {
        "needsExecutionTool": "false", "hasEventMode": "false", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true"}
    times = [v for v in md3.modelVariables if v.causality == "independent"]
    assert [(v.name, v.type, v.variability) for v in times] == [("time", "Float64", "continuous")]
    assert times[0].valueReference not in {v.valueReference for v in md2.modelVariables}
    old, new = _by_name(md2), _by_name(md3)
    assert list(old) == list(new)  # the same scalars, in the same order
    for name, var in old.items():
        twin = new[name]
        assert twin.type == TYPES[var.type], name
        for attribute in ("valueReference", "causality", "variability", "initial", "unit",
                          "description"):
            assert getattr(twin, attribute) == getattr(var, attribute), (name, attribute)
        for attribute in ("start", "min", "max"):  # the same numbers, maybe written otherwise
            a, b = getattr(var, attribute), getattr(twin, attribute)
            assert (a is None) == (b is None), name
            if a is not None and var.type == "Boolean":
                assert a == b, name
            elif a is not None:
                assert float(a) == float(b), name
    assert _dependencies(md3.outputs) == _dependencies(md2.outputs)
    assert _dependencies(md3.initialUnknowns) == _dependencies(md2.initialUnknowns)
    assert {u.name for u in md3.unitDefinitions} == {u.name for u in md2.unitDefinitions}


def test_int32_and_boolean_parameters(fmus3):
    zoh, dob = (_by_name(read_model_description(str(fmus3[k]))) for k in ("zoh", "dob"))
    assert (zoh["bits"].type, zoh["delay"].type, zoh["delay"].max) == ("Int32", "Int32", "1000")
    assert (dob["enabled"].type, dob["enabled"].start) == ("Boolean", "true")


@pytest.mark.parametrize("key", ["wall", "plant6"])
def test_the_archive_is_the_fmi2_ones_resources_and_an_fmi3_binary(fmus, fmus3, key, tmp_path):
    with zipfile.ZipFile(fmus[key]) as a2, zipfile.ZipFile(fmus3[key]) as a3:
        identifier = read_model_description(str(fmus3[key])).coSimulation.modelIdentifier
        binaries = [n for n in a3.namelist() if n.startswith("binaries/")]
        assert binaries == [f"binaries/x86_64-linux/{identifier}.so"]
        resources = sorted(n for n in a2.namelist() if n.startswith("resources/"))
        assert sorted(n for n in a3.namelist() if n.startswith("resources/")) == resources
        manifest = "resources/hapticfmu_runtime.txt"
        for name in resources:
            if name != manifest:
                assert a3.read(name) == a2.read(name), name
        md3 = read_model_description(str(fmus3[key]))
        lines = a3.read(manifest).decode().splitlines()
        time_vr = next(v.valueReference for v in md3.modelVariables if v.name == "time")
        assert f"guid {md3.guid}" in lines and f"time {time_vr}" in lines
        binary = tmp_path / "runtime.so"
        binary.write_bytes(a3.read(binaries[0]))
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True,
                             text=True, check=True).stdout
    exported = {line.split()[-1] for line in symbols.splitlines() if line.split()[1] in "TDBR"}
    declared = set(_declared_fmi3_functions())
    assert exported == declared and len(declared) > 70


def _declared_fmi3_functions() -> list[str]:
    import re

    import fmpy

    header = (Path(fmpy.__file__).parent / "c-code" / "fmi3Functions.h").read_text()
    return re.findall(r"FMI3_Export (fmi3\w+)TYPE", header)


def _driven(md, stop: float = 0.5) -> np.ndarray | None:
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    if not inputs:
        return None
    t = np.arange(0.0, stop + 0.005, 0.01)
    signal = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in inputs])
    signal["time"] = t
    for i, name in enumerate(inputs):
        signal[name] = 0.3 * np.sin(7.0 * t + i) + 0.1 * i
    return signal


@pytest.mark.parametrize("key", KEYS)
def test_fmpy_simulates_each_to_where_its_fmi2_twin_ends(fmus, fmus3, key):
    signal = _driven(read_model_description(str(fmus3[key])))
    runs = [simulate_fmu(str(f[key]), stop_time=0.5, step_size=1e-3, output_interval=1e-3,
                         input=signal) for f in (fmus, fmus3)]
    names = [n for n in runs[0].dtype.names if n != "time"]
    assert names and names == [n for n in runs[1].dtype.names if n != "time"]
    for name in names:  # every point, bit for bit (the brief asks 1e-12 at the end)
        assert np.array_equal(runs[0][name], runs[1][name]), name
    moved = max(np.ptp(runs[1][name]) for name in names)
    assert moved > 1e-6 or key in ("operator", "operator6")  # sources hold a step


@pytest.fixture
def wall3(fmus3, tmp_path):
    """An FMI 3 wall in fmpy's FMU3Slave, logging into ``wall3.messages``."""
    md = read_model_description(str(fmus3["wall"]))
    messages: list[tuple[int, bytes]] = []
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus3["wall"]), tmp_path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="wall3")
    fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message:
                    messages.append((status, message)))
    fmu.md, fmu.messages = md, messages
    fmu.vr = {v.name: v.valueReference for v in md.modelVariables}
    yield fmu
    fmu.terminate()
    fmu.freeInstance()


def test_time_is_the_start_then_the_end_of_each_step_and_cannot_be_set(wall3):
    vr = wall3.vr
    assert f"_hapticfmu_fmu_{wall3.md.guid.replace('-', '')}" in sys.modules  # its own code
    wall3.setFloat64([vr["K"]], [300.0])
    wall3.enterInitializationMode(startTime=0.25)
    wall3.exitInitializationMode()
    wall3.enterStepMode()  # without Event Mode already in Step Mode: a no-op
    assert wall3.getFloat64([vr["time"]]) == [0.25]
    wall3.setFloat64([vr["x"], vr["v"]], [0.01, 0.2])
    assert wall3.doStep(0.25, 1e-3) == (False, False, False, 0.25 + 1e-3)
    assert wall3.getFloat64([vr["F"], vr["time"], vr["K"]]) == [-300.0 * 0.01 - 0.2,
                                                                 0.25 + 1e-3, 300.0]
    with pytest.raises(FMICallException):
        wall3.setFloat64([vr["time"]], [1.0])
    assert (3, b"fmi3SetFloat64: time is the independent variable: it cannot be set") \
        in wall3.messages


def test_nvalues_must_match_and_booleans_are_one_byte(wall3, fmus3, tmp_path):
    vr = wall3.vr
    refs = (fmi3ValueReference * 2)(vr["x"], vr["v"])
    values = (fmi3Float64 * 2)()
    assert wall3.dll.fmi3GetFloat64(wall3.component, refs, 2, values, 3) == 3
    assert (3, b"fmi3GetFloat64: nValues 3 for 2 value references: every variable of this FMU "
            b"is a scalar") in wall3.messages
    assert wall3.getBoolean([vr["unilateral"], vr["velocity_from_position"]]) == [False, False]
    wall3.setBoolean([vr["unilateral"]], [True])
    assert wall3.getBoolean([vr["unilateral"], vr["velocity_from_position"]]) == [True, False]
    wall3.enterInitializationMode(startTime=0.0)
    wall3.exitInitializationMode()
    wall3.setFloat64([vr["x"]], [-0.01])  # inside a unilateral wall: pushed out, else nothing
    assert wall3.getFloat64([vr["F"]]) == [0.0]


def test_int32_parameters_reach_the_model(fmus3, tmp_path):
    md = read_model_description(str(fmus3["zoh"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus3["zoh"]), tmp_path),
                    modelIdentifier="HapticZoh", instanceName="zoh3")
    fmu.instantiate()
    fmu.setInt32([vr["bits"]], [2])  # 4 levels over [-10, 10): 0.3 N quantizes to 0
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    fmu.setFloat64([vr["F_in"]], [0.3])
    assert fmu.getInt32([vr["bits"]]) == [2] and fmu.getFloat64([vr["F"]]) == [0.0]
    fmu.setFloat64([vr["F_in"]], [6.0])
    assert fmu.getFloat64([vr["F"]]) == [5.0]
    fmu.terminate()
    fmu.freeInstance()


def test_what_it_lacks_is_fmi3error_logged(wall3):
    with pytest.raises(FMICallException):
        wall3.enterEventMode()
    with pytest.raises(FMICallException):
        wall3.getDirectionalDerivative([wall3.vr["F"]], [wall3.vr["x"]], [1.0])
    assert wall3.getFloat32([]) == []  # no values of a type it has none of: fine
    logged = [m for s, m in wall3.messages if s == 3]
    assert b"fmi3EnterEventMode: not supported by this FMU" in logged
    assert b"fmi3GetDirectionalDerivative: not supported by this FMU" in logged


def test_a_wrong_token_and_model_exchange_instantiate_nothing(fmus3, tmp_path):
    md = read_model_description(str(fmus3["wall"]))
    where = Path(extract(str(fmus3["wall"]), tmp_path))
    lib = ctypes.CDLL(str(where / "binaries" / "x86_64-linux" / "HapticWall.so"))
    messages = []
    callback = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p,
                                ctypes.c_char_p)(lambda e, s, c, m: messages.append(m))
    lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    lib.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
    resources = f"{where}/resources/".encode()
    assert not lib.fmi3InstantiateCoSimulation(b"w", b"{not-it}", resources, False, False,
                                               False, False, None, 0, None, callback, None)
    assert not lib.fmi3InstantiateModelExchange(b"w", md.guid.encode(), resources, False,
                                                False, None, callback)
    assert messages[0] == f"hapticfmu: GUID mismatch: this FMU is {md.guid}; the host passed " \
        "{not-it}".encode()
    assert messages[1] == b"hapticfmu: this FMU supports co-simulation only"


@pytest.fixture(scope="module")
def c_host3(tmp_path_factory):
    import fmpy

    out = tmp_path_factory.mktemp("c-host3") / "c_host3"
    subprocess.run(["gcc", "-I", str(Path(fmpy.__file__).parent / "c-code"), "-o", str(out),
                    str(HERE / "interop" / "c_host3.c"), "-ldl"], check=True, capture_output=True)
    return out


@pytest.mark.parametrize("key", KEYS)
def test_a_plain_c_fmi3_host_under_env_i_matches_fmpys_fmi2_run(fmus, fmus3, c_host3, key,
                                                                 tmp_path):
    steps, h = 200, 1e-3
    md = read_model_description(str(fmus3[key]))
    where = tmp_path / "fresh"
    zipfile.ZipFile(fmus3[key]).extractall(where)
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    values = [0.3 + 0.1 * i for i in range(len(inputs))]
    time_vr = next(v.valueReference for v in md.modelVariables if v.name == "time")
    proc = subprocess.run([str(c_host3), str(where / "binaries" / "x86_64-linux" /
                                             f"{md.coSimulation.modelIdentifier}.so"),
                           str(where), md.guid, str(steps), repr(h),
                           ",".join(str(v.valueReference) for v in inputs) or "-",
                           ",".join(map(repr, values)) or "-",
                           ",".join(str(v.valueReference) for v in outputs), str(time_vr)],
                          capture_output=True, text=True, env={}, timeout=120)
    assert proc.returncode == 0, proc.stderr  # and no abort at exit
    *got, time = [float(line) for line in proc.stdout.split()]
    assert time == (steps - 1) * h + h
    signal = None
    if inputs:
        signal = np.zeros(2, dtype=[("time", float)] + [(v.name, float) for v in inputs])
        signal["time"] = [0.0, 1.0]
        for v, value in zip(inputs, values):
            signal[v.name] = value
    twin = simulate_fmu(str(fmus[key]), stop_time=steps * h, step_size=h, output_interval=h,
                        input=signal, output=[v.name for v in outputs])
    np.testing.assert_allclose(got, [twin[v.name][-1] for v in outputs], rtol=1e-12,
                               atol=1e-12)


@pytest.fixture(scope="module")
def fmutool_checked(fmus3) -> dict[str, tuple[int, str]]:
    """``fmutool -input FMU -check`` of every FMI 3 FMU: key -> (exit code, what it said), the
    tool's entry point called once per FMU in one process of its own (tests/interop)."""
    paths = [str(fmus3[key]) for key in KEYS]
    proc = subprocess.run([sys.executable, str(HERE / "interop" / "run_fmutool.py"), *paths],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    checked = json.loads(proc.stdout.splitlines()[-1])
    return {key: tuple(checked[str(fmus3[key])]) for key in KEYS}


@pytest.mark.slow
@pytest.mark.xdist_group("fmutool")  # one worker: the checks of all the FMUs are one process
@pytest.mark.parametrize("key", KEYS)
def test_fmutool_check_finds_every_fmi3_fmu_compliant(fmutool_checked, key):
    code, said = fmutool_checked[key]
    assert code == 0, said
    assert "compliant with FMI-3.0" in said and "No semantic error against the FMI-3" in said
    assert "ERROR" not in said


class Host3:
    """One FMI 3 instance in fmpy's FMU3Slave, its log kept (test_fmu_state's Host, FMI 3)."""

    def __init__(self, path: Path, workdir: Path, start: float):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[int, bytes]] = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=extract(str(path), workdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="state")
        self.fmu.instantiate(logMessage=lambda env, status, category, message:
                             self.log.append((status, message)))
        self.fmu.enterInitializationMode(startTime=start)
        self.fmu.exitInitializationMode()
        self.inputs = [v.valueReference for v in self.md.modelVariables
                       if v.causality == "input"]
        self.outputs = [v.valueReference for v in self.md.modelVariables
                        if v.causality == "output"] + [self.vr["time"]]

    def drive(self, k0: int, steps: int, seed: int) -> list[list[float]]:
        rng = np.random.default_rng(seed)
        seen = []
        for k in range(k0, k0 + steps):
            if self.inputs:
                self.fmu.setFloat64(self.inputs, list(0.2 * rng.normal(size=len(self.inputs))))
            seen.append(self.fmu.getFloat64(self.outputs))
            self.fmu.doStep(0.25 + k * 1e-3, 1e-3)
        return seen


TUNABLE = {"wall": "K", "controller": "Bc", "dob": "cutoff", "wall6": "B_y",
           "controller6": "Bc_rx", "dob6": "cutoff_z"}


@pytest.mark.parametrize("key", KEYS)
def test_a_restored_fmi3_fmu_repeats_its_continuation_to_the_bit(fmus, fmus3, key, tmp_path):
    """FMI 3 state through FMU3Slave: the FMI 2 core's, the time (the independent variable)
    restored with the rest; another instance from the bytes continues alike; the FMI 2
    twin's bytes are another FMU's."""
    a = Host3(fmus3[key], tmp_path / "a", 0.25)
    xml = ET.fromstring(zipfile.ZipFile(fmus3[key]).read("modelDescription.xml"))
    flags = xml.find("CoSimulation").attrib  # type: ignore[union-attr]
    assert flags["canGetAndSetFMUState"] == flags["canSerializeFMUState"] == "true"
    tunable = TUNABLE.get(key)
    a.drive(0, 150, seed=1)
    if tunable:
        a.fmu.setFloat64([a.vr[tunable]], [7.5])
    saved = a.fmu.getFMUState()
    first = a.drive(150, 120, seed=2)
    if tunable:
        a.fmu.setFloat64([a.vr[tunable]], [31.0])
    a.fmu.setFMUState(saved)
    assert a.fmu.getFloat64([a.vr["time"]]) == [0.25 + 149 * 1e-3 + 1e-3]  # the last step's end
    if tunable:
        assert a.fmu.getFloat64([a.vr[tunable]]) == [7.5]
    assert a.drive(150, 120, seed=2) == first
    blob = a.fmu.serializeFMUState(saved)
    a.fmu.freeFMUState(saved)
    b = Host3(fmus3[key], tmp_path / "b", 0.0)
    b.fmu.setFMUState(b.fmu.deserializeFMUState(blob))
    assert b.drive(150, 120, seed=2) == first
    assert not [m for s, m in a.log + b.log if s > 1]
    md2 = read_model_description(str(fmus[key]))
    twin = FMU2Slave(guid=md2.guid, unzipDirectory=extract(str(fmus[key]), tmp_path / "twin"),
                     modelIdentifier=md2.coSimulation.modelIdentifier, instanceName="twin")
    twin.instantiate()
    twin.setupExperiment(startTime=0.25)
    twin.enterInitializationMode()
    twin.exitInitializationMode()
    other = twin.serializeFMUstate(twin.getFMUstate())
    twin.terminate()
    twin.freeInstance()
    with pytest.raises(FMICallException):
        b.fmu.deserializeFMUState(other)
    assert any(s == 3 and b"fmi3DeserializeFMUState: StateError: " in m and
               f"its GUID is '{md2.guid}'".encode() in m
               for s, m in b.log), b.log
    for host in (a, b):
        host.fmu.terminate()
        host.fmu.freeInstance()
