"""The built FMUs: valid model descriptions, and each facade equal to its model."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from orchestrator.supply.build import BUILTIN_FMUS, ensure_fmu


@pytest.mark.parametrize("key", sorted(BUILTIN_FMUS))
def test_fmpy_validate_reports_no_problem(fmus, key):
    assert validate_fmu(str(fmus[key])) == []


@pytest.mark.parametrize("key", sorted(BUILTIN_FMUS))
def test_every_real_variable_has_a_unit_and_description(fmus, key):
    md = read_model_description(str(fmus[key]))
    assert md.coSimulation.needsExecutionTool is False
    for var in md.modelVariables:
        assert var.description, var.name
        if var.type == "Real":
            assert var.unit, var.name
    units = {u.name for u in md.unitDefinitions}
    assert {v.unit for v in md.modelVariables if v.unit} <= units


def test_plant_outputs_depend_on_no_input_so_the_loop_has_no_algebraic_loop(fmus):
    md = read_model_description(str(fmus["plant"]))
    assert [u.dependencies for u in md.outputs] == [[], [], []]
    wall = read_model_description(str(fmus["wall"]))
    assert [d.name for d in wall.outputs[0].dependencies] == ["x", "v"]


def test_build_is_cached_when_nothing_changed(fmus):
    path = fmus["plant"]
    stamp = path.stat().st_mtime_ns
    assert ensure_fmu("plant") == path
    assert path.stat().st_mtime_ns == stamp


def test_fmu_bundles_the_model_sources(fmus):
    names = zipfile.ZipFile(fmus["dob"]).namelist()
    assert "resources/hapticfmu/models/dob.py" in names
    assert "resources/hapticfmu_slave.py" in names


def test_plant_fmu_through_fmpy_equals_the_analytic_step(fmus):
    result = simulate_fmu(str(fmus["plant"]), stop_time=2.0, step_size=1e-3, output_interval=1e-3,
                          start_values={"F_h": 1.0, "load": -0.25, "m": 0.6576, "b": 1.566})
    t = result["time"]
    a = 1.566 / 0.6576
    force = 0.75
    v = force / 1.566 * (1 - np.exp(-a * t))
    x = force / 1.566 * (t - (1 - np.exp(-a * t)) / a)
    np.testing.assert_allclose(result["v"], v, atol=1e-12)
    np.testing.assert_allclose(result["x"], x, atol=1e-12)


@pytest.mark.parametrize("key", sorted(BUILTIN_FMUS))
def test_each_fmu_is_a_thin_facade_over_its_model(fmus, key, tmp_path):
    """Driven with the same random inputs, the FMU's outputs equal the model's, bit for bit."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    from hapticfmu.signals import parameter_signals

    model_class = BUILTIN_FMUS[key][1]
    md = read_model_description(str(fmus[key]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = Path(extract(str(fmus[key]), tmp_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=key)
    params = {row.name: row.start for row in parameter_signals(model_class.Params)}
    kernel = getattr(model_class, "KERNEL", None)  # the same compiled numerics as the FMU
    options = {"kernel": unzipped / "resources" / "hapticfmu" / "models" / kernel.LIBRARY.name
               } if kernel else {}
    model = model_class(model_class.Params(**params), **options)
    model.reset(0.0)
    rng = np.random.default_rng(7)
    inputs = [row.name for row in model_class.INPUTS]
    outputs = [row.name for row in model_class.OUTPUTS]
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        h = 1e-3
        t = 0.0  # the FMU's own clock: the end of its last step, current time + step size
        for k in range(50):
            u = list(rng.normal(size=len(inputs)))
            if inputs:
                fmu.setReal([vr[n] for n in inputs], u)
            assert fmu.getReal([vr[n] for n in outputs]) == list(model.outputs(t, u))
            fmu.doStep(k * h, h)
            model.advance(k * h, h, u)
            t = k * h + h
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_six_instances_of_one_fmu_in_one_process_and_reinstantiation(fmus, tmp_path):
    """Six DOB instances side by side (6 axes), each with its own parameters, then freed and
    instantiated again (sweeps): pythonfmu 0.7.0 crashes here unless the slave module is
    forgotten after each instantiation (see fmus/hapticfmu_slave.py)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmus["dob"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmus["dob"]), tmp_path)
    for _ in range(2):
        instances = []
        for axis in range(6):
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                            modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=f"dob{axis}")
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setReal([vr["cutoff"]], [10.0 + axis])  # each axis its own Q
            fmu.exitInitializationMode()
            instances.append(fmu)
        for k in range(3):  # a constant velocity 0.1 m/s with no force: d_hat = B_n v
            for fmu in instances:
                fmu.setReal([vr["v"]], [0.1])
                fmu.doStep(k * 1e-3, 1e-3)
        estimates = [fmu.getReal([vr["d_hat"]])[0] for fmu in instances]
        assert len(set(estimates)) == 6  # independent instances, different Q
        assert all(0 < e < 1.566 * 0.1 for e in estimates)
        for fmu in instances:
            fmu.terminate()
            fmu.fmi2FreeInstance(fmu.component)
