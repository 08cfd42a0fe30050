"""Every model's declared state (hapticfmu.models.state) is the whole of its memory.

For every component model, in several configurations: run it with varied inputs, odd call
orders and retunes, save it, restore into a freshly built model, and compare *every* attribute
of the two, deeply and to the bit: an attribute a model keeps between steps that its STATE
does not declare makes this test fail. Then both continue, with the same inputs and another
retune, and must agree to the bit; the original, restored over its own later state, repeats
that continuation.
"""

from __future__ import annotations

import array
import ctypes
import dataclasses
import random
import struct
import types
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from hapticfmu import models
from hapticfmu.models import plant6_kernel, snapshot, state
from orchestrator.supply.build import BUILTIN_FMUS, compile_kernel

H = 1e-3


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    path = compile_kernel(plant6_kernel, tmp_path_factory.mktemp("kernel") / "k.so")
    if path is None:
        pytest.skip("no C compiler")
    return plant6_kernel.Kernel(path)


def differences(a, b, where="model", seen=None) -> list[str]:
    """Where ``a`` and ``b`` differ, compared through every attribute (floats by their bits);
    a type it cannot compare is a difference too, so nothing goes unchecked."""
    seen = set() if seen is None else seen
    if (id(a), id(b)) in seen:
        return []
    seen.add((id(a), id(b)))
    if type(a) is not type(b):
        return [f"{where}: {type(a).__name__} vs {type(b).__name__}"]
    if isinstance(a, float):
        return [] if struct.pack("<d", a) == struct.pack("<d", b) else [f"{where}: {a!r} vs {b!r}"]
    if a is None or isinstance(a, (bool, int, str, bytes, Path, type, types.ModuleType,
                                   types.BuiltinFunctionType)):
        return [] if a == b or a is b else [f"{where}: {a!r} vs {b!r}"]
    if isinstance(a, (list, tuple, deque)):
        if len(a) != len(b):
            return [f"{where}: {len(a)} vs {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b))
                for d in differences(x, y, f"{where}[{i}]", seen)]
    if isinstance(a, dict):
        if a.keys() != b.keys():
            return [f"{where}: keys {sorted(a)} vs {sorted(b)}"]
        return [d for k in a for d in differences(a[k], b[k], f"{where}[{k!r}]", seen)]
    if isinstance(a, np.ndarray):
        same = a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
        return [] if same else [f"{where}: arrays differ"]
    if isinstance(a, (ctypes.Structure, ctypes.Array)):
        return [] if bytes(a) == bytes(b) else [f"{where}: C memory differs"]
    if type(a).__name__ == "CArgObject":  # ctypes.byref: what it points to
        return differences(a._obj, b._obj, f"{where}._obj", seen)
    if isinstance(a, ctypes._CFuncPtr):
        return [] if a.__name__ == b.__name__ else [f"{where}: {a.__name__} vs {b.__name__}"]
    if isinstance(a, ctypes.CDLL):
        return [] if a._name == b._name else [f"{where}: {a._name} vs {b._name}"]
    if isinstance(a, types.MethodType):
        if a.__func__ is not b.__func__:
            return [f"{where}: {a.__func__.__qualname__} vs {b.__func__.__qualname__}"]
        return differences(a.__self__, b.__self__, f"{where}.__self__", seen)
    if isinstance(a, memoryview):
        same = a.format == b.format and a.tolist() == b.tolist()
        return differences(a.obj, b.obj, f"{where}.obj", seen) if same else [f"{where}: views"]
    if isinstance(a, array.array):
        same = a.typecode == b.typecode and a.tobytes() == b.tobytes()
        return [] if same else [f"{where}: arrays differ"]
    if hasattr(a, "__dict__"):
        return differences(vars(a), vars(b), f"{where}", seen)
    return [f"{where}: cannot compare a {type(a).__name__}"]


def _inputs(rng: random.Random, n: int) -> list[float]:
    # Around zero with occasional exact zeros and repeats: the models' branches all run.
    return [rng.choice((0.0, -0.0, rng.uniform(-3, 3), rng.uniform(-0.01, 0.01))) for _ in range(n)]


def _retune(model, rng: random.Random):
    tunable = [f for f in dataclasses.fields(model.p) if f.metadata.get("tunable")]
    if not tunable:
        return
    f = rng.choice(tunable)
    low = f.metadata["min"] if f.metadata["min"] is not None else 0.0
    model.retune(dataclasses.replace(model.p, **{f.name: low + rng.uniform(0.5, 80.0)}))


def _drive(model, rng: random.Random, k0: int, steps: int, u_array=None) -> list[bytes]:
    """Run ``steps`` samples from k0 with every host call order; the outputs' bits."""
    seen = []
    n_in = len(model.INPUTS)
    for k in range(k0, k0 + steps):
        t = k * H
        u = _inputs(rng, n_in)
        if u_array is not None:  # a model bound to a buffer reads it in place
            memoryview(u_array)[:] = array.array("d", u)  # in place, as the FMU
            u = u_array
        way = rng.randrange(4)
        if way == 0 and hasattr(model, "evaluate"):
            y, memo = model.evaluate(t, u)
            model.commit(t, H, u, memo)
        elif way == 1:
            y = model.outputs(t, u)
            model.advance(t, H, u)
        else:
            y = model.outputs(t, u)
            model.outputs(t, u)
            model.advance(t, H if way == 2 else 2 * H, u)
        seen.append(struct.pack(f"<{len(y)}d", *y))
        if rng.random() < 0.05:
            _retune(model, rng)
    return seen


def _params(cls, **changes):
    return dataclasses.replace(cls.Params(), **changes)


CASES = {
    "plant": (models.Plant1DOF, {}),
    "plant-friction-encoder": (models.Plant1DOF, {"f_coulomb": 0.4, "resolution": 1e-4}),
    "plant-no-damping": (models.Plant1DOF, {"b": 0.0}),
    "zoh": (models.ZohDac, {}),
    "zoh-slow-delayed-quantized": (models.ZohDac, {"Ts": 3e-3, "delay": 2, "bits": 8,
                                                   "limit": 2.0}),
    "zoh-jittered": (models.ZohDac, {"jitter": 5, "command_period": 3, "jitter_seed": 9}),
    "dob": (models.DisturbanceObserver, {}),
    "dob-encoder-filtered": (models.DisturbanceObserver, {"velocity_from_position": True,
                                                          "velocity_cutoff": 40.0, "order": 3}),
    "dob-no-damping": (models.DisturbanceObserver, {"B_n": 0.0, "enabled": False}),
    "wall": (models.VirtualWall, {}),
    "wall-unilateral-encoder": (models.VirtualWall, {"unilateral": True,
                                                     "velocity_from_position": True,
                                                     "velocity_cutoff": 100.0}),
    "controller": (models.Controller, {"Bc": 3.0}),
    "controller-encoder": (models.Controller, {"velocity_from_position": True, "Kc": 5.0}),
    "operator": (models.Operator, {}),
    "operator-band": (models.Operator, {"waveform": 4, "t0": 0.01}),
    "operator-chirp": (models.Operator, {"waveform": 3}),
    "motion": (models.PrescribedMotion, {}),
    "hand": (models.Hand, {}),
    "hand-motion": (models.Hand, {"drive": 1, "waveform": 1}),
    "coupling": (models.VirtualCoupling, {}),
    "coupling-encoder": (models.VirtualCoupling, {"velocity_from_position": True}),
    "tdpa": (models.PassivityControl, {}),
    "tdpa-bounding-encoder": (models.PassivityControl, {"mode": 2, "velocity_from_position": True,
                                                        "E_max": 1e-3}),
    "tdpa6": (models.PassivityControl6, {"mode_rx": 2, "alpha_max_y": 5.0}),
    "tdpa6-port": (models.PassivityControl6, {"port": 1, "mode_z": 0, "E_max_x": 1e-3}),
    "operator6": (models.Operator6, {}),
    "zoh6": (models.ZohDac6, {"Ts_y": 2e-3, "delay_rz": 1}),
    "dob6": (models.DisturbanceObserver6, {"velocity_from_position_x": True}),
    "wall6": (models.VirtualWall6, {"velocity_cutoff_z": 30.0}),
    "controller6": (models.Controller6, {"Bc_x": 3.0}),
    "plant6-numpy": (models.Plant6DOF, {"f_coulomb": 0.2}),
    "plant6-c": (models.Plant6DOF, {"f_coulomb": 0.2}),
}


def _build(case, kernel):
    cls, changes = CASES[case]
    options = {}
    if cls is models.Plant6DOF:
        options = {"kernel": kernel if case.endswith("-c") else None}
    model = cls(_params(cls, **changes), **options)
    return model, (lambda: cls(_params(cls, **changes), **options))


def test_every_component_model_is_covered():
    covered = {cls for cls, _ in CASES.values()}
    assert covered == {cls for _, cls in BUILTIN_FMUS.values()}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("bound", [False, True], ids=["unbound", "bound-inputs"])
def test_a_restored_model_is_the_saved_one_to_the_bit(case, bound, kernel):
    rng = random.Random(case)
    model, fresh = _build(case, kernel)
    if bound and not hasattr(model, "bind_inputs"):
        pytest.skip("the model takes no bound inputs")
    buffers = [array.array("d", bytes(8 * len(model.INPUTS))) for _ in range(2)]
    if bound:
        model.bind_inputs(buffers[0])
    model.reset(0.25)
    _drive(model, rng, 250, 300, buffers[0] if bound else None)
    saved = snapshot.save(model)

    restored = fresh()  # built from the first parameters: retunes come back through load
    restored.reset(0.0)
    if bound:
        restored.bind_inputs(buffers[1])
    snapshot.load(restored, saved)
    memoryview(buffers[1])[:] = buffers[0]  # the inputs are the host's (an FMU saves them itself)
    assert differences(model, restored) == []

    after = rng.getstate()
    first = _drive(model, rng, 550, 200, buffers[0] if bound else None)
    rng.setstate(after)
    assert _drive(restored, rng, 550, 200, buffers[1] if bound else None) == first

    snapshot.load(model, saved)  # over its own later state (and other tunings)
    rng.setstate(after)
    assert _drive(model, rng, 550, 200, buffers[0] if bound else None) == first
    assert differences(model, restored) == []


def test_an_undeclared_memory_fails_the_comparison():
    model = models.Plant1DOF(models.Plant1DOF.Params())
    _drive(model, random.Random(1), 0, 10)
    restored = models.Plant1DOF(models.Plant1DOF.Params())
    snapshot.load(restored, snapshot.save(model))
    assert differences(model, restored) == []
    model._memory = 1.0  # what a model that forgot to declare a memory would hold
    restored._memory = 2.0
    assert differences(model, restored) == ["model['_memory']: 1.0 vs 2.0"]


def test_a_class_without_a_declaration_cannot_be_saved():
    class Undeclared:
        pass

    with pytest.raises(state.StateError, match="Undeclared declares no STATE"):
        state.declaration(Undeclared)


def test_bad_bytes_are_refused_and_leave_the_model_as_it_was():
    model = models.DisturbanceObserver(models.DisturbanceObserver.Params())
    _drive(model, random.Random(2), 0, 20)
    before = snapshot.save(model)
    good = snapshot.save(models.DisturbanceObserver(models.DisturbanceObserver.Params()))
    wall = snapshot.save(models.VirtualWall(models.VirtualWall.Params()))
    flipped = bytearray(good)
    flipped[20] ^= 0x10
    bad = {"another model's": (wall, "parameters: 6 values in the state, 7 expected"),
           "truncated": (good[:30], "checksum"),
           "corrupted": (bytes(flipped), "checksum"),
           "another version": (good[:4] + b"\x02\x00" + good[6:], "layout version 2"),
           "not a state": (b"PK\x03\x04" + good[4:], "not a saved model state")}
    for what, (data, message) in bad.items():
        with pytest.raises(state.StateError, match=message):
            snapshot.load(model, data)
        assert snapshot.save(model) == before, what


def test_a_fixed_parameter_must_match():
    saved = snapshot.save(models.ZohDac(models.ZohDac.Params(bits=8)))
    with pytest.raises(state.StateError, match="parameter bits is 8 in the state, 0 in this"):
        snapshot.load(models.ZohDac(models.ZohDac.Params()), saved)
