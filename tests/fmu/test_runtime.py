"""Our FMU runtime (fmus/runtime): shared buffers against the Python path, errors, reset."""

from __future__ import annotations

import zipfile
from pathlib import Path

import fmpy.fmi2 as fmi2
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from pythonfmu.enums import Fmi2Status

from helpers import ROOT


def logging_callbacks(messages: list, with_category: bool = False):
    """fmpy callbacks whose logger appends (status, message), or (status, category,
    message), to ``messages``."""
    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: messages.append(
            (status, category, message) if with_category else (status, message)))
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
    return callbacks


@pytest.fixture
def open_fmu(fmus, tmp_path):
    opened = []

    def open_(key, logger=None, instance_name=None):
        path = fmus[key]
        md = read_model_description(str(path))
        where = tmp_path / key
        zipfile.ZipFile(path).extractall(where)
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(where),
                        modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=instance_name or key)
        fmu.instantiate(loggingOn=True, **({"callbacks": logger} if logger else {}))
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        opened.append(fmu)
        return fmu, {v.name: v.valueReference for v in md.modelVariables}

    yield open_
    for fmu in opened:
        fmu.terminate()
        fmu.freeInstance()


def test_fast_and_runtime_paths_see_the_same_inputs_and_outputs(open_fmu):
    fmu, vr = open_fmu("wall")
    fmu.setReal([vr["x"], vr["v"]], [0.01, 0.2])  # inputs only: the fast path
    fast = fmu.getReal([vr["F"]])
    # A parameter in the list sends the whole call through Python (ModelSlave._get_values).
    slow = fmu.getReal([vr["F"], vr["K"]])
    assert fast[0] == slow[0] == pytest.approx(-(200.0 * 0.01 + 1.0 * 0.2))
    assert slow[1] == 200.0
    fmu.setReal([vr["x"], vr["K"]], [0.02, 200.0])  # mixed set: the runtime path
    assert fmu.getReal([vr["F"]])[0] == pytest.approx(-(200.0 * 0.02 + 1.0 * 0.2))


def test_fast_do_step_advances_the_model(open_fmu):
    fmu, vr = open_fmu("plant")
    fmu.setReal([vr["F_a"]], [1.0])
    for k in range(10):
        fmu.doStep(k * 1e-3, 1e-3)
    v = fmu.getReal([vr["v"]])[0]
    assert 0.0 < v < 1.0 * 0.01 / 0.6576  # pushed from rest, slower than a free mass


def test_a_model_error_in_do_step_is_logged_by_type_and_message(open_fmu):
    messages: list = []
    fmu, vr = open_fmu("plant6", logging_callbacks(messages))
    fmu.setReal([vr["F_a_x"], vr["F_h_x"]], [1e308, 1e308])
    with pytest.raises(FMICallException) as failed:
        fmu.doStep(0.0, 1e-3)
    assert failed.value.status == 3  # fmi2Error: the instance stays valid (terminate, free)
    assert (3, b"fmi2DoStep: KernelError: plant6: a leg length is zero or not a number in "
               b"the step from pose [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]") in messages


def test_after_reset_the_fast_path_drives_the_new_slave(open_fmu):
    fmu, vr = open_fmu("plant")

    def push():
        fmu.setReal([vr["F_a"]], [1.0])
        for k in range(10):
            fmu.doStep(k * 1e-3, 1e-3)
        return fmu.getReal([vr["v"]])[0]

    first = push()
    fmu.reset()  # pythonfmu constructs a new slave object here
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert fmu.getReal([vr["v"], vr["x"]]) == [0.0, 0.0]
    assert push() == first


def test_the_host_import_path_is_left_as_it_was_through_instantiation_and_resets(open_fmu):
    """The resources are importable while a slave is constructed only: sys.path does not grow
    with each reset, and processes spawned afterwards import no FMU's bundled hapticfmu."""
    import sys

    before = list(sys.path)
    fmu, _ = open_fmu("zoh")
    for _ in range(3):
        fmu.reset()
    assert sys.path == before


def test_what_the_slave_logs_reaches_the_host(open_fmu, fmus):
    import gc
    import sys

    messages: list = []
    callbacks = logging_callbacks(messages, with_category=True)
    # A name no other instance has: the sweeps' instance pool keeps "wall" slaves alive.
    fmu, vr = open_fmu("wall", callbacks, instance_name="wall-log-test")
    # In this Python host the FMU's slave lives in this interpreter, in the FMU's private
    # package (fmus/runtime/hapticfmu_loader.py): find it and log from it.
    guid = read_model_description(str(fmus["wall"])).guid
    package = "_hapticfmu_fmu_" + "".join(c for c in guid if c.isalnum())
    slave_class = sys.modules[f"{package}.hapticfmu_slave"].ModelSlave
    slave = next(o for o in gc.get_objects()
                 if isinstance(o, slave_class) and o.instance_name == "wall-log-test")
    slave.log("100% fine", Fmi2Status.warning)
    fmu.doStep(0.0, 1e-3)
    # The message is a printf format (FMI): its '%' doubled, so it prints as "100% fine".
    assert (1, b"logStatusWarning", b"100%% fine") in messages
    fmu.doStep(1e-3, 1e-3)
    assert sum(m[2] == b"100%% fine" for m in messages) == 1  # sent once, then cleared


# --- the contracts between the runtime and the slave, each broken on purpose ---------------
@pytest.fixture
def broken_fmu(fmus, tmp_path):
    """An extraction of a built FMU with its Python code edited (old -> new in a resource
    file), under a GUID of its own: this process's copy of the original stays untouched."""
    opened = []

    def make(key, resource, old, new):
        import uuid

        path = fmus[key]
        md = read_model_description(str(path))
        where = tmp_path / f"{key}-broken"
        zipfile.ZipFile(path).extractall(where)
        source = where / "resources" / resource
        text = source.read_text()
        assert old in text
        source.write_text(text.replace(old, new))
        guid = str(uuid.uuid4())
        manifest = where / "resources" / "hapticfmu_runtime.txt"
        manifest.write_text(manifest.read_text().replace(md.guid, guid))
        messages: list = []
        callbacks = logging_callbacks(messages)
        fmu = FMU2Slave(guid=guid, unzipDirectory=str(where),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=key)
        opened.append(fmu)
        return fmu, {v.name: v.valueReference for v in md.modelVariables}, callbacks, messages

    yield make
    for fmu in opened:
        if fmu.component is not None:
            fmu.freeInstance()


def test_a_model_with_the_wrong_number_of_outputs_gets_fmi2error(broken_fmu):
    fmu, vr, callbacks, messages = broken_fmu(
        "wall", "hapticfmu/models/virtual_wall.py",
        "- p.B * v,)", "- p.B * v, 0.0)")
    fmu.instantiate(callbacks=callbacks)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException) as failed:
        fmu.getReal([vr["F"]])
    assert failed.value.status == 3  # fmi2Error, and the instance can still be freed
    assert (3, b"fmi2GetReal: ValueError: VirtualWall.outputs returned 2 values; its signal "
               b"table declares 1") in messages


@pytest.mark.parametrize("damage, why", [
    ("data[48:56] = (10 ** 6).to_bytes(8, 'little')", "a value reference out of range"),
    ("data = data[:-8]", "its size does not match its counts"),
    ("data[16:24] = bytes(8)", "a null buffer"),
    ("data[24:32] = (-1).to_bytes(8, 'little', signed=True)", "counts out of range"),
])
def test_malformed_shared_buffers_are_refused_at_instantiate(broken_fmu, damage, why):
    fmu, _, callbacks, messages = broken_fmu(
        "wall", "hapticfmu_slave.py", "    def setup_experiment(",
        "    def _fast_io(self, _fast_io=_fast_io):\n"
        f"        data = bytearray(_fast_io(self))\n        {damage}\n"
        "        return bytes(data)\n\n    def setup_experiment(")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=callbacks)
    assert (3, f"fmi2Instantiate: the slave's shared buffers are malformed ({why})".encode()) \
        in messages


def test_values_of_the_wrong_size_from_the_slave_are_fmi2error(broken_fmu):
    fmu, vr, callbacks, messages = broken_fmu(
        "wall", "hapticfmu_slave.py", "    def _set_values(",
        "    def _get_values(self, kind, vrs):\n        return b'1234'\n\n    def _set_values(")
    fmu.instantiate(callbacks=callbacks)
    with pytest.raises(FMICallException) as failed:
        fmu.getReal([vr["K"]])  # a parameter: through the slave's _get_values
    assert failed.value.status == 3
    assert (3, b"fmi2GetReal: the slave returned 4 bytes for 1 values") in messages


def test_the_shared_buffers_cannot_move(open_fmu, fmus):
    import gc
    import sys

    fmu, vr = open_fmu("plant", instance_name="plant-pinned")
    guid = read_model_description(str(fmus["plant"])).guid
    package = "_hapticfmu_fmu_" + "".join(c for c in guid if c.isalnum())
    slave_class = sys.modules[f"{package}.hapticfmu_slave"].ModelSlave
    slave = next(o for o in gc.get_objects()
                 if isinstance(o, slave_class) and o.instance_name == "plant-pinned")
    for buffer in (slave._u, slave._y_shared, slave._valid):
        with pytest.raises(BufferError):
            buffer.append(0)
    with pytest.raises(BufferError):
        slave._u[:] = slave._u[:1]  # a shorter slice assignment would reallocate
    fmu.setReal([vr["F_a"]], [1.0])
    fmu.doStep(0.0, 1e-3)
    assert fmu.getReal([vr["v"]])[0] > 0.0


def test_calls_on_a_handle_that_is_not_an_instance_return_fmi2error(open_fmu):
    fmu, _ = open_fmu("zoh")
    dll = fmu.dll
    assert dll.fmi2DoStep(None, 0.0, 1e-3, 1) == 3
    assert dll.fmi2SetupExperiment(None, 0, 0.0, 0.0, 0, 0.0) == 3
    assert dll.fmi2Terminate(None) == 3
    dll.fmi2FreeInstance(None)  # a no-op, not a crash


def test_a_step_whose_result_is_no_truth_value_is_fmi2error(broken_fmu):
    fmu, vr, callbacks, messages = broken_fmu(
        "wall", "hapticfmu_slave.py", "class ModelSlave(",
        "class NoTruth:\n    def __bool__(self):\n        raise RuntimeError('no truth here')\n\n\n"
        "class ModelSlave(")
    source = Path(fmu.unzipDirectory) / "resources" / "hapticfmu_slave.py"
    text = source.read_text()
    source.write_text(text.replace("        self._valid[0] = 0\n        return True",
                                   "        self._valid[0] = 0\n        return NoTruth()"))
    fmu.instantiate(callbacks=callbacks)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException) as failed:
        fmu.doStep(0.0, 1e-3)
    assert failed.value.status == 3
    assert (3, b"fmi2DoStep: RuntimeError: no truth here") in messages
    assert fmu.getReal([vr["K"]]) == [200.0]  # no exception left pending for the next call


def test_outputs_follow_an_integer_parameter_set_after_they_were_read(open_fmu, fmus):
    path = fmus["zoh"]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    where = path.parent.parent / "zoh-integer-test"
    zipfile.ZipFile(path).extractall(where)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(where),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="zoh-int")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["F_in"]], [1.2345])
    assert fmu.getReal([vr["F"]]) == [1.2345]
    fmu.setInteger([vr["bits"]], [3])  # 8 levels over [-10, 10): 1.2345 N is held as 0 N
    assert fmu.getReal([vr["F"]]) == [0.0]
    fmu.exitInitializationMode()
    fmu.terminate()
    fmu.freeInstance()


def test_an_fmus_modules_never_load_from_the_hosts_finders(broken_fmu):
    """Once its extraction folder is gone, a module of the FMU not imported yet is not found
    (its own finder says so), rather than found by the host's finders without the FMU's
    import rules."""
    import importlib
    import shutil
    import sys

    fmu, _, callbacks, _ = broken_fmu("wall", "hapticfmu_slave.py", "class ModelSlave(",
                                      "class ModelSlave(")  # unchanged: a GUID of its own
    fmu.instantiate(callbacks=callbacks)
    package = "_hapticfmu_fmu_" + "".join(c for c in fmu.guid if c.isalnum())
    assert package in sys.modules
    shutil.rmtree(fmu.unzipDirectory)
    with pytest.raises(ModuleNotFoundError, match="in the FMU's resources"):
        importlib.import_module(f"{package}.hapticfmu.models.stewart")


def test_setting_no_inputs_of_an_fmu_without_inputs(fmus):
    import importlib.util
    import sys

    here = ROOT / "fmus"
    sys.path.insert(0, str(here))
    try:
        spec = importlib.util.spec_from_file_location("hapticfmu_operator_direct",
                                                      here / "hapticfmu_operator.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(here))
    slave = module.HapticOperator(instance_name="no-inputs")
    slave.set_real([], [])  # pythonfmu's runtime (Windows) may call fmi2SetReal with n = 0
    slave.exit_initialization_mode()
    force = next(iter(slave._output_slot))  # the value reference of F
    assert slave.get_real([force]) == [2.0]
