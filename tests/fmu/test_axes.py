"""The six-axis components are six 1-DOF models, bit for bit, however a host calls them."""

from __future__ import annotations

import dataclasses
import random
from array import array

import pytest

from hapticfmu.models import Controller, DisturbanceObserver, Operator, VirtualWall, ZohDac
from hapticfmu.models.axes import (
    Controller6,
    DisturbanceObserver6,
    Operator6,
    VirtualWall6,
    ZohDac6,
)
from hapticfmu.models.axis_names import AXES

ONE_DOF = {Operator6: Operator, ZohDac6: ZohDac, VirtualWall6: VirtualWall,
           Controller6: Controller, DisturbanceObserver6: DisturbanceObserver}

# Defaults, the paper's loop, and every branch of the 1-DOF models on some axis.
CASES = [
    (Operator6, {}),
    (Operator6, {"amplitude_y": 1.5, "waveform_y": 1, "amplitude_z": -1.0, "waveform_z": 2,
                 "amplitude_rx": 0.3, "waveform_rx": 3, "duration_rx": 0.2,
                 "amplitude_ry": 0.7, "waveform_ry": 4, "amplitude_rz": 0.2, "waveform_rz": 1,
                 "t0_rz": 0.05, "t0_x": 0.1}),
    (ZohDac6, {}),
    (ZohDac6, {"Ts_x": 3e-3, "delay_y": 2, "bits_z": 6, "range_z": 1.0, "limit_rx": 0.4,
               "Ts_ry": 2.5e-3, "delay_ry": 1, "bits_rz": 3, "limit_rz": 0.7}),
    (VirtualWall6, {}),
    (VirtualWall6, {"unilateral_x": True, "x_w_x": 0.1, "velocity_from_position_y": True,
                    "velocity_cutoff_z": 50.0, "velocity_from_position_rx": True,
                    "velocity_cutoff_rx": 20.0, "unilateral_ry": True}),
    (Controller6, {"Bc_x": 3.0}),
    (Controller6, {"Bc_x": 3.0, "Kc_y": 10.0, "velocity_from_position_z": True,
                   "velocity_cutoff_rx": 30.0, "velocity_from_position_ry": True,
                   "velocity_cutoff_ry": 5.0}),
    (DisturbanceObserver6, {}),
    (DisturbanceObserver6, {"enabled_x": False, "order_y": 3, "B_n_z": 0.0,
                            "velocity_from_position_rx": True, "velocity_cutoff_ry": 40.0,
                            "velocity_from_position_rz": True, "velocity_cutoff_rz": 10.0}),
]
RETUNE = {VirtualWall6: {"K_x": 500.0, "B_y": 3.0}, Controller6: {"Bc_x": 1.0, "Bc_rz": 0.1},
          DisturbanceObserver6: {"cutoff_x": 20.0, "cutoff_rz": 90.0}}


def bits(y) -> bytes:
    return array("d", y).tobytes()


def drive(cls, overrides: dict, steps: int = 300, seed: int = 0, bound: bool = False):
    """Drive the six-axis ``cls`` and six 1-DOF models with the same calls, a host's odd
    orders included; the two streams of outputs, as bytes. With ``bound``, most inputs come
    in one array bound to the component and rewritten in place, as the FMU's slave does."""
    rng = random.Random(seed)
    model = ONE_DOF[cls]
    params = cls.Params(**overrides)

    def axis_params(p, a):
        return model.Params(**{f.name: getattr(p, f"{f.name}_{a}")
                               for f in dataclasses.fields(model.Params)})

    six = cls(params)
    ones = [model(axis_params(params, a)) for a in AXES]
    n = len(cls.INPUTS)
    got, want = [], []
    buffer = array("d", bytes(8 * n))
    pin = memoryview(buffer)  # written through, as the slave writes its pinned inputs
    if bound:
        six.bind_inputs(buffer)

    def inputs():
        # Zeros of both signs and repeated values reach the branches and the caches' keys.
        u = [rng.choice((0.0, -0.0, 0.25)) if rng.random() < 0.15 else rng.uniform(-1.0, 1.0)
             for _ in range(n)]
        if bound and rng.random() < 0.8:
            pin[:] = array("d", u)
            return buffer
        return array("d", u) if rng.random() < 0.5 else u

    def outputs(t, u):
        got.append(bits(six.outputs(t, u)))
        ys = [c.outputs(t, u[k::6]) for k, c in enumerate(ones)]
        want.append(bits([y[i] for i in range(len(ys[0])) for y in ys]))

    def advance(t, dt, u):
        six.advance(t, dt, u)
        for k, c in enumerate(ones):
            c.advance(t, dt, u[k::6])

    for r in (six, *ones):
        r.reset(0.0)
    t = 0.0
    for k in range(steps):
        dt = 1e-3 if rng.random() < 0.8 else rng.choice((5e-4, 2e-3))
        u = inputs()
        case = rng.randrange(8)
        if case == 0:  # advance without outputs
            advance(t, dt, u)
        elif case == 1:  # new inputs between outputs and advance
            outputs(t, u)
            u = inputs()
            advance(t, dt, u)
        elif case == 2:  # the same values, one zero's sign flipped
            outputs(t, u)
            flipped = [(-x if x == 0.0 else x) for x in u]
            if u is buffer:
                pin[:] = array("d", flipped)
            else:
                u = flipped
            advance(t, dt, u)
        elif case == 3:  # outputs at another time than the step's
            outputs(t + dt, u)
            advance(t, dt, u)
        elif case == 4 and cls in RETUNE:  # a retune between outputs and advance
            outputs(t, u)
            new = dataclasses.replace(params, **{key: value * rng.uniform(0.5, 2.0)
                                                 for key, value in RETUNE[cls].items()})
            six.retune(new)
            for a, c in zip(AXES, ones):
                c.retune(axis_params(new, a))
            outputs(t, u)
            advance(t, dt, u)
        elif case == 6:  # the bound inputs rewritten, the old values in another array
            outputs(t, u)
            old = array("d", u)
            new = inputs()
            advance(t, dt, old if new is buffer else new)
        elif case == 5 and k == steps // 2:  # a reset
            outputs(t, u)
            for r in (six, *ones):
                r.reset(t)
            advance(t, dt, u)
        else:  # what a master does: outputs, perhaps again, then advance
            outputs(t, u)
            if rng.random() < 0.3:
                outputs(t, array("d", u))
            advance(t, dt, u)
        outputs(t + dt, u)
        t += dt
    return got, want


@pytest.mark.parametrize("bound", [False, True], ids=["copied", "bound"])
@pytest.mark.parametrize(("cls", "overrides"), CASES,
                         ids=[f"{c.__name__}-{i}" for i, (c, _) in enumerate(CASES)])
def test_six_axis_outputs_are_the_one_dof_models_bit_for_bit(cls, overrides, bound):
    got, want = drive(cls, overrides, bound=bound)
    assert len(got) == len(want) > 300
    first = next((i for i, (g, w) in enumerate(zip(got, want)) if g != w), None)
    assert first is None, f"outputs differ first at call {first}"


@pytest.mark.parametrize(("key", "cls", "overrides"),
                         [("dob6", DisturbanceObserver6, {}),
                          ("controller6", Controller6, {"Bc_x": 3.0}),
                          ("zoh6", ZohDac6, {}), ("wall6", VirtualWall6, {})])
def test_the_fmus_are_the_one_dof_models_bit_for_bit(fmus, tmp_path, key, cls, overrides):
    """Through FMI (our runtime, the slave's bound inputs): inputs set again between
    fmi2GetReal and fmi2DoStep, or a step without fmi2GetReal, change nothing."""
    import zipfile

    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmus[key]))
    zipfile.ZipFile(fmus[key]).extractall(tmp_path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(tmp_path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=key)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in overrides.items():
        fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    model = ONE_DOF[cls]
    params = cls.Params(**overrides)
    ones = [model(model.Params(**{f.name: getattr(params, f"{f.name}_{a}")
                                  for f in dataclasses.fields(model.Params)})) for a in AXES]
    for c in ones:
        c.reset(0.0)
    ins = [vr[row.name] for row in cls.INPUTS]
    outs = [vr[row.name] for row in cls.OUTPUTS]
    rng = random.Random(1)
    try:
        for k in range(200):
            t = k * 1e-3
            u = [rng.uniform(-1.0, 1.0) for _ in ins]
            fmu.setReal(ins, u)
            if k % 5:
                want = [c.outputs(t, u[j::6]) for j, c in enumerate(ones)]
                assert bits(fmu.getReal(outs)) == bits([y[i] for i in range(len(want[0]))
                                                        for y in want])
            if k % 3 == 0:
                u = [rng.choice((x, -x, 0.0)) for x in u]
                fmu.setReal(ins, u)
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=1e-3)
            for j, c in enumerate(ones):
                c.advance(t, 1e-3, u[j::6])
    finally:
        fmu.terminate()
        fmu.freeInstance()
