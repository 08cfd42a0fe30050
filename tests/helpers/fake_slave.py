"""A fake slave for the master's unit tests: the calls an ``orchestrator.core.fmu.FmuInstance``
offers the master (hot get/set/step, state, tuning), over models whose arithmetic is exact.

Its hot calls are real C function pointers (ctypes callbacks into Python), so the C stepper
calls them as it calls an FMU's, and the Python reference calls the same objects. Every call
is written to a shared journal as (component, call, k) so a test can assert the order.
Only the master's unit tests use it: every claim about the FMUs is tested with real ones.

Models (each output a float holding an integer, so every value is exact):

- ``source``: output ``y`` = the number of steps it has made, ``t`` = the end of its last step;
- ``gain``: input ``u``, output ``y`` = ``k`` u (direct feedthrough; ``k`` tunable, 2);
- ``acc``: input ``u``, output ``y`` = its state s, s += u at every step (no feedthrough).
"""

from __future__ import annotations

import ctypes
import struct
import types
from collections.abc import Callable, Sequence

from orchestrator.core.fmu import HotCalls, RealPort
from orchestrator.core.scenario import ExperimentSpec
from orchestrator.core.system import Component, Connection, System
from orchestrator.errors import FmuError

VALUES = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint),
                          ctypes.c_size_t, ctypes.POINTER(ctypes.c_double))
STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                        ctypes.c_int)
MODELS = {"source": ((), ("y", "t")), "gain": (("u",), ("y",)), "acc": (("u",), ("y",))}
ERROR = 3  # fmi2Error


class FakeSlave:
    """One fake instance of ``component`` (its model: the component's name up to a digit)."""

    fmi = 2
    step_outputs: tuple = ()

    def __init__(self, component: Component, journal: list, base_step: float,
                 fail_at: int | None = None, log_at: Sequence[int] = (),
                 log_sink: Callable[[str, int, str, str], None] | None = None) -> None:
        self.component, self.name = component, component.name
        self.model = component.name.rstrip("0123456789")
        inputs, outputs = MODELS[self.model]
        self.names = (*inputs, *outputs)  # value reference = index
        self.values = {name: 0.0 for name in self.names}
        self.gain = 2.0
        self.steps = 0
        self.journal, self.base_step = journal, base_step
        self.fail_at, self.log_at, self.log_sink = fail_at, tuple(log_at), log_sink
        self.time = 0.0
        self.handle = ctypes.c_void_p(id(self))
        # kept alive here: the C side holds their addresses
        self.hot = HotCalls(VALUES(self._get), VALUES(self._set), STEP(self._step),
                            ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep"))

    def _k(self, t: float) -> int:
        return round(t / self.base_step)

    def _get(self, _handle, vr, n, values) -> int:
        self.journal.append((self.name, "get", tuple(self.names[vr[i]] for i in range(n))))
        for i in range(n):
            name = self.names[vr[i]]
            if self.model == "gain" and name == "y":
                values[i] = self.gain * self.values["u"]
            else:
                values[i] = self.values[name]
        return 0

    def _set(self, _handle, vr, n, values) -> int:
        self.journal.append((self.name, "set", tuple(self.names[vr[i]] for i in range(n))))
        for i in range(n):
            self.values[self.names[vr[i]]] = values[i]
        return 0

    def _step(self, _handle, t: float, h: float, _no_prior: int) -> int:
        k = self._k(t)
        self.journal.append((self.name, "step", k))
        if k == self.fail_at:
            return ERROR
        if k in self.log_at and self.log_sink is not None:
            self.log_sink(self.name, 1, "fake", f"stepping from k = {k}")
        self.steps += 1
        if self.model == "source":
            self.values["y"] = float(self.steps)
            self.values["t"] = t + h
        elif self.model == "acc":
            self.values["y"] += self.values["u"]
        return 0

    # the rest of FmuInstance's face the master uses
    def initialize(self, start_time: float, stop_time: float) -> None:
        self.time = start_time

    def real_port(self, names: Sequence[str], buffer=None, offset: int = 0) -> RealPort:
        return RealPort(names, [self.names.index(n) for n in names], buffer, offset)

    def value_args(self, port: RealPort) -> tuple:
        return self.handle, port.vr, port.n, port.values

    def step_args(self, now: ctypes.c_double, h: float) -> tuple:
        return self.handle, now, h, 1

    def failure(self, call: str, status: int, t: float | None = None) -> FmuError:
        return FmuError(f"component '{self.name}': {call} returned {status} at t = {t:.9g} s")

    def tune(self, values: dict[str, float]) -> None:
        self.gain = values.get("k", self.gain)

    def get_state(self) -> bytes:
        return struct.pack(f"=qd{len(self.names)}d", self.steps, self.gain,
                           *(self.values[n] for n in self.names))

    def set_state(self, data: bytes) -> None:
        self.steps, self.gain, *values = struct.unpack(f"=qd{len(self.names)}d", data)
        self.values = dict(zip(self.names, values))


class FakePool:
    """What ``simulate(pool=...)`` takes: fake instances, made on ``take``."""

    def __init__(self, system: System, **faults) -> None:
        self.journal: list = []
        self.made: dict[str, FakeSlave] = {}
        self._step = system.experiment.step
        self._faults = faults  # component -> {"fail_at": k, "log_at": (k, ...)}

    def take(self, component: Component, log_sink) -> FakeSlave:
        inst = FakeSlave(component, self.journal, self._step, log_sink=log_sink,
                         **self._faults.get(component.name, {}))
        self.made[component.name] = inst
        return inst

    def give_back(self, inst: FakeSlave) -> None:
        pass


def fake_system(connections: Sequence[str] = ("source.y->gain.u", "gain.y->acc.u"), *,
                order: Sequence[str] = ("source", "gain", "acc"), decimation=None,
                stop_steps: int = 10, step: float = 0.001, master: str = "gauss-seidel",
                bound: float = 1e6, bounds: Sequence[tuple[str, str, float]] = ()) -> System:
    """A System of fake components (one per name of ``order``) wired by ``connections``."""
    decimation = decimation or {}
    components = {}
    for name in order:
        inputs, outputs = MODELS[name.rstrip("0123456789")]
        variables = {n: types.SimpleNamespace(type="Real") for n in (*inputs, *outputs)}
        components[name] = Component(
            name=name, fmu_path=None, model_description=None,  # type: ignore[arg-type]
            variables=variables, parameters={}, input_starts={},  # type: ignore[arg-type]
            outputs=outputs, inputs=inputs,
            feedthrough=frozenset(inputs) if name.startswith("gain") else frozenset(),
            decimation=decimation.get(name, 1))
    wires = []
    for text in connections:
        src, dst = text.split("->")
        wires.append(Connection(*src.split("."), *dst.split(".")))
    experiment = ExperimentSpec(stop_time=stop_steps * step, step=step, master=master,
                                divergence_bound=bound)
    scenario = types.SimpleNamespace(spec=types.SimpleNamespace(experiment=experiment),
                                     name="fake", text="", overridden={})
    return System(scenario, components, tuple(wires), tuple(order),  # type: ignore[arg-type]
                  tuple(bounds))
