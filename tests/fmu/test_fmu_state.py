"""FMU state of every component FMU, through fmpy: fmi2GetFMUstate & co.

For each of the 17 FMUs, with some of its parameters set: drive its inputs, save at t1,
continue to t2 recording the outputs, restore, repeat, and the outputs are identical to the
bit; serialized, deserialized into a new instance, it continues identically too; a tunable
parameter changed after the save is back to its saved value after the restore; bad bytes
(another FMU's, another build's, truncated, corrupted, another layout version) are refused
with fmi2Error and a logged message naming what is wrong.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from orchestrator.supply.build import BUILTIN_FMUS

H = 1e-3
T0 = 0.25  # a start time other than 0: the state holds it
# Parameters set before initialization, so more of each model's memory is exercised.
SETTINGS = {"zoh": {"Ts": 3e-3, "delay": 2, "bits": 10}, "plant": {"f_coulomb": 0.3},
            "dob": {"velocity_from_position": True, "velocity_cutoff": 50.0},
            "wall": {"velocity_from_position": True}, "controller": {"Bc": 3.0},
            "operator": {"waveform": 1}, "operator6": {"waveform_y": 3},
            "zoh6": {"Ts_x": 2e-3, "delay_z": 1, "jitter_y": 3, "jitter_seed_y": 5},
            "hand": {"drive": 1, "waveform": 1},
            "coupling": {"velocity_from_position": True}, "plant6": {"f_coulomb": 0.1},
            "tdpa": {"mode": 2, "velocity_from_position": True},
            "tdpa6": {"port": 1, "velocity_from_position_ry": True}}
TUNABLE = {"wall": "K", "controller": "Bc", "dob": "cutoff", "wall6": "B_y",
           "controller6": "Bc_rx", "dob6": "cutoff_z", "tdpa": "alpha_max",
           "tdpa6": "alpha_max_x"}


class Host:
    """One instance of an FMU in fmpy, its log kept."""

    def __init__(self, path: Path, workdir: Path, name: str, settings=None, start=T0):
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log: list[str] = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self.log.append(msg.decode()))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path), workdir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=False)
        self.fmu.setupExperiment(startTime=start)
        for var, value in (settings or {}).items():
            self.set(var, value)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.inputs = [v.valueReference for v in self.md.modelVariables
                       if v.causality == "input"]
        self.outputs = [v.valueReference for v in self.md.modelVariables
                        if v.causality == "output"]

    def set(self, name: str, value) -> None:
        var = self.vars[name]
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                  "Boolean": self.fmu.setBoolean}[var.type]
        setter([var.valueReference], [value])

    def get(self, name: str) -> float:
        return self.fmu.getReal([self.vars[name].valueReference])[0]

    def read(self) -> bytes:
        values = self.fmu.getReal(self.outputs)
        return struct.pack(f"<{len(values)}d", *values)

    def drive(self, k0: int, steps: int, seed: int) -> list[bytes]:
        """Random inputs from step k0 on (time T0 + k h); the outputs' bits at every point."""
        rng = np.random.default_rng(seed)
        seen = []
        for k in range(k0, k0 + steps):
            if self.inputs:
                self.fmu.setReal(self.inputs, list(0.2 * rng.normal(size=len(self.inputs))))
            seen.append(self.read())
            self.fmu.doStep(T0 + k * H, H)
        return seen

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture
def host(fmus, tmp_path):
    made: list[Host] = []

    def make(key: str, name: str = "a", path: Path | None = None, **options) -> Host:
        made.append(Host(path or fmus[key], tmp_path / f"{name}{len(made)}", name,
                         SETTINGS.get(key), **options))
        return made[-1]

    yield make
    for h in made:
        h.close()


@pytest.mark.parametrize("key", sorted(BUILTIN_FMUS))
def test_a_restored_fmu_repeats_its_continuation_to_the_bit(host, key):
    a = host(key)
    assert a.md.coSimulation.canGetAndSetFMUstate and a.md.coSimulation.canSerializeFMUstate
    tunable = TUNABLE.get(key)
    a.drive(0, 120, seed=1)
    if tunable:
        a.set(tunable, 7.5)  # a live tuning before the save: the state keeps it
    a.drive(120, 80, seed=2)
    at_save = a.read()  # outputs at t1 (with the inputs last set)
    saved = a.fmu.getFMUstate()
    first = a.drive(200, 150, seed=3)
    if tunable:
        a.set(tunable, 31.0)  # after the save: the restore reverts it
    a.drive(350, 20, seed=4)

    a.fmu.setFMUstate(saved)
    assert a.read() == at_save  # the inputs last set and the outputs they give, not reused
    if tunable:
        assert a.get(tunable) == 7.5
    assert a.drive(200, 150, seed=3) == first

    blob = a.fmu.serializeFMUstate(saved)
    a.fmu.freeFMUstate(saved)
    b = host(key, "b", start=0.0)  # another instance, another start: the state sets it
    b.drive(0, 3, seed=9)
    restored = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(restored)
    b.fmu.freeFMUstate(restored)
    assert b.read() == at_save
    if tunable:
        assert b.get(tunable) == 7.5
    assert b.drive(200, 150, seed=3) == first
    assert not [m for m in a.log + b.log if "rror" in m]


def test_get_overwrites_a_state_it_is_given(host):
    import ctypes

    a = host("plant")
    a.drive(0, 50, seed=1)
    saved = a.fmu.getFMUstate()
    a.drive(50, 20, seed=2)
    given = ctypes.c_void_p(saved.value)
    assert a.fmu.fmi2GetFMUstate(a.fmu.component, ctypes.byref(given)) == 0  # FMI 2: reused
    first = a.drive(70, 30, seed=3)
    a.fmu.setFMUstate(given)
    assert a.drive(70, 30, seed=3) == first
    a.fmu.freeFMUstate(given)


def _refused(b: Host, blob: bytes, message: str) -> None:
    with pytest.raises(Exception, match="status 3"):
        b.fmu.deSerializeFMUstate(blob)
    assert any("fmi2DeSerializeFMUstate: StateError: " in m and message in m for m in b.log), \
        b.log
    b.log.clear()


def test_bad_bytes_are_refused_with_a_logged_error_and_change_nothing(host, tmp_path, fmus):
    from orchestrator.exchange.variants import with_start_values

    dob = host("dob")
    dob.drive(0, 30, seed=1)
    good = dob.fmu.serializeFMUstate(dob.fmu.getFMUstate())
    before = dob.read()
    plant = host("plant", "p")
    copy = with_start_values(fmus["dob"], {"cutoff": 12.0}, tmp_path / "dob-copy.fmu")
    other_build = host("dob", "c", path=copy)
    flipped_version = bytearray(good)
    flipped_version[8] ^= 0x01
    corrupted = bytearray(good)
    corrupted[len(good) // 2] ^= 0x40
    _refused(dob, plant.fmu.serializeFMUstate(plant.fmu.getFMUstate()),
             "the state of another FMU: its model identifier is 'HapticPlant', this FMU's is "
             "'HapticDob'")
    _refused(dob, other_build.fmu.serializeFMUstate(other_build.fmu.getFMUstate()),
             f"its GUID is '{other_build.md.guid}', this FMU's is '{dob.md.guid}'")
    _refused(dob, good[:-5], "corrupted or truncated")
    _refused(dob, bytes(corrupted), "corrupted or truncated")
    _refused(dob, bytes(flipped_version), "layout version 0; this code reads version 1")
    _refused(dob, b"", "not a hapticfmu FMU state")
    _refused(dob, b"\x80\x04\x95" + good[3:], "not a hapticfmu FMU state")  # a pickle's start
    assert dob.read() == before
    restored = dob.fmu.deSerializeFMUstate(good)  # and the good one still goes in
    dob.fmu.setFMUstate(restored)
    assert dob.read() == before
