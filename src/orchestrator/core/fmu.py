"""One FMU instance, loaded through fmpy, with the raw FMI calls the master's hot path uses.

Lifecycle: ``FmuInstance(component, workdir)`` extracts and loads the binary;
``initialize(start, stop)`` instantiates, applies parameters and start values and leaves
initialization mode; then the master's hot path makes the raw calls of ``hot`` (FMI 2:
``fmi2SetReal``, ``fmi2GetReal``, ``fmi2DoStep``; FMI 3: ``fmi3SetFloat64``,
``fmi3GetFloat64``, ``fmi3DoStep``) on ``real_port`` buffers (see :mod:`orchestrator.core.plans`),
turning a bad status into ``failure(...)``; ``close()`` terminates and frees, whatever state
it is in. Every error names the component, the call, the status and the simulation time.
FMI 2.0 and FMI 3.0 co-simulation FMUs both; the version is the model description's.
"""

from __future__ import annotations

import ctypes
import functools
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from fmpy import calloc, free, platform_tuple
from fmpy import platform as host_platform
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)

from ..errors import FmuError
from ..supply.archive import safe_extract
from . import stepper
from .system import Component

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
LogSink = Callable[[str, int, str, str], None]  # (component, status, category, message)
# fmu-manipulation-toolbox 2.0's container runtime (`hapticfmu export-fmu`) logs these notes on
# every load, the second at error level: recorded as what they are, information.
CONTAINER_NOTES = frozenset({"FMUContainer 'V2.0'", "Solver configure....",
                             "Container use PARALLEL mode with MONO thread."})


class RealPort:
    """Pre-built value-reference and value arrays for a fixed list of Real variables."""

    def __init__(self, names: Sequence[str], vrs: Sequence[int], buffer=None, offset: int = 0):
        """With ``buffer``, the values live in that ctypes array from ``offset`` on."""
        self.names = tuple(names)
        self.n = len(vrs)
        self.vr = (fmi2ValueReference * self.n)(*vrs)
        if buffer is None:
            self.values = (fmi2Real * self.n)()
        else:
            self.values = (fmi2Real * self.n).from_buffer(buffer, offset * ctypes.sizeof(fmi2Real))


def _fmi3():
    """fmpy's FMI 3 module, imported when an FMI 3 FMU is loaded (~1 ms a run saved)."""
    import fmpy.fmi3

    return fmpy.fmi3


class HotCalls(NamedTuple):
    """The raw ctypes functions of the hot path, each returning an FMI status, and their
    names for errors. FMI 2: (handle, vr array, n, value array) and (handle, t, h,
    noSetFMUStatePriorToCurrentPoint); FMI 3 adds nValues to the first and the step's four
    output pointers to the second (:meth:`FmuInstance.value_args`, ``step_args``)."""

    get_reals: Any
    set_reals: Any
    do_step: Any
    names: tuple[str, str, str]  # get, set, step


class FmuInstance:
    def __init__(self, component: Component, workdir: Path, log_sink: LogSink) -> None:
        self.component = component
        self.name = component.name
        md = component.model_description
        self.fmi = 3 if md.fmiVersion.startswith("3") else 2
        unzipdir = workdir / component.name
        safe_extract(component.fmu_path, unzipdir, platform_tuple if self.fmi == 3
                     else host_platform)
        self._log_sink = log_sink
        self.last_problem = ""  # the last warning or error the FMU logged, on one line
        self._callbacks = self._make_callbacks() if self.fmi == 2 else self._make_logger()
        try:
            self.fmu = (FMU2Slave if self.fmi == 2 else _fmi3().FMU3Slave)(
                guid=md.guid,
                unzipDirectory=str(unzipdir),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=component.name,
            )
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exception for a bad binary
            raise FmuError(f"component '{self.name}': cannot load {component.fmu_path}: {exc}") \
                from None
        self._instantiated = False
        self._worst_status = 0
        dll = self.fmu.dll
        self.hot = HotCalls(dll.fmi2GetReal, dll.fmi2SetReal, dll.fmi2DoStep,
                            ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep")) if self.fmi == 2 \
            else HotCalls(dll.fmi3GetFloat64, dll.fmi3SetFloat64, dll.fmi3DoStep,
                          ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep"))
        # What fmi3DoStep returns besides its status, where the step plans point it to:
        # eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime.
        self.step_outputs: tuple[ctypes.c_bool | ctypes.c_double, ...] = () if self.fmi == 2 \
            else (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
        self._step_pointers = tuple(ctypes.byref(out) for out in self.step_outputs)
        self.time = 0.0
        self.pool_key: tuple | None = None  # set by the InstancePool that made it

    def value_args(self, port: RealPort) -> tuple:
        """The arguments of a hot get or set of ``port``."""
        if self.fmi == 2:
            return self.handle, port.vr, port.n, port.values
        return self.handle, port.vr, port.n, port.values, port.n

    def step_args(self, now: ctypes.c_double, h: float) -> tuple:
        """The arguments of a hot step of ``h`` [s] from the time in ``now``."""
        if self.fmi == 2:
            return self.handle, now, h, 1
        return self.handle, now, h, True, *self._step_pointers

    def _log(self, status: int, category: bytes | None, text: str) -> None:
        if status >= 1 and text in CONTAINER_NOTES:
            status = 0
        if status >= 1:
            self.last_problem = " ".join(text.split())
        self._log_sink(self.name, status, (category or b"").decode(errors="replace"), text)

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        def unformatted(env, instance, status, category, message):
            # The printf format as is (ctypes cannot read its arguments). Ours pass none and
            # double their '%', as a format must.
            self._log(status, category,
                      (message or b"").decode(errors="replace").replace("%%", "%"))

        callbacks = fmi2CallbackFunctions()
        formatter = stepper.log_formatter()  # formats in C, then calls this instance's logger
        if formatter is None:
            callbacks.logger = fmi2CallbackLoggerTYPE(unformatted)
        else:
            self._text_logger = stepper.TextLogger(
                lambda instance, status, category, text:
                self._log(status, category, (text or b"").decode(errors="replace")))
            callbacks.logger = fmi2CallbackLoggerTYPE(formatter)
            callbacks.componentEnvironment = ctypes.cast(self._text_logger, ctypes.c_void_p)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        return callbacks

    def _make_logger(self):
        def logger(env, status, category, message):  # FMI 3: the message as it is
            self._log(status, category, (message or b"").decode(errors="replace"))

        return _fmi3().fmi3LogMessageCallback(logger)

    @property
    def handle(self):
        """The fmi2Component or fmi3Instance of the instance (None before it is made)."""
        return self.fmu.component

    def failure(self, call: str, status: int, t: float | None = None) -> FmuError:
        """The error for ``call`` having returned ``status`` at time ``t`` [s] (default: the
        instance's time); the instance remembers it (see ``reusable``, ``close``)."""
        if t is not None:
            self.time = t
        self._worst_status = max(self._worst_status, status)
        label = _STATUS[status] if 0 <= status < len(_STATUS) else "illegal status"
        if call == "fmi3DoStep" and self.step_outputs[1].value:
            label += " and asked to terminate the simulation"
        said = f": {self.last_problem[:300]}" if self.last_problem else ""
        return FmuError(
            f"component '{self.name}': {call} returned {label} at t = {self.time:.9g} s{said}"
        )

    def _guard(self, call: str, fn: Callable[[], object]) -> None:
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - fmpy's FMICallException and ctypes errors
            status = getattr(exc, "status", 3)
            raise self.failure(call, status) from None
        if self.fmu.component is None and call == "fmi2Instantiate":
            raise self.failure(call, 3)

    def initialize(self, start_time: float, stop_time: float) -> None:
        """Instantiate (or, for an instance kept from an earlier run, reset), then set up,
        apply parameters and start values and leave initialization mode."""
        self.time = start_time
        if self.fmi == 3:
            self._initialize3(start_time, stop_time)
            return
        c = self.component
        if self._instantiated:
            self._guard("fmi2Reset", self.fmu.reset)
        else:
            self._guard("fmi2Instantiate", lambda: self.fmu.instantiate(
                callbacks=self._callbacks, loggingOn=True))
            self._instantiated = True
            self._forget_slave_module()
        self._guard("fmi2SetupExperiment",
                    lambda: self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time))
        self._apply(c.parameters)
        self._guard("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        self._apply(c.input_starts)
        self._guard("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def _initialize3(self, start_time: float, stop_time: float) -> None:
        """FMI 3: parameters before initialization mode, which takes the start time."""
        if self._instantiated:
            self._guard("fmi3Reset", self.fmu.reset)
        else:
            self._guard("fmi3InstantiateCoSimulation", lambda: self.fmu.instantiate(
                loggingOn=True, logMessage=self._callbacks))
            self._instantiated = True
        self._apply(self.component.parameters)
        self._guard("fmi3EnterInitializationMode", lambda: self.fmu.enterInitializationMode(
            startTime=start_time, stopTime=stop_time))
        self._apply(self.component.input_starts)
        self._guard("fmi3ExitInitializationMode", self.fmu.exitInitializationMode)

    def _forget_slave_module(self) -> None:
        """pythonfmu 0.7.0 crashes in fmi2Instantiate when its script module is already
        imported; our slaves drop it in setupExperiment, this covers other pythonfmu FMUs and
        hosts that instantiate several before setting any up."""
        marker = Path(self.fmu.unzipDirectory) / "resources" / "slavemodule.txt"
        if marker.is_file():
            sys.modules.pop(marker.read_text().strip(), None)

    def _apply(self, values: dict[str, bool | int | float]) -> None:
        for name, value in values.items():
            var = self.component.variables[name]
            setter = getattr(self.fmu, f"set{var.type}")  # setReal ... setFloat64, setInt32
            self._guard(f"fmi{self.fmi}Set{var.type}({name})",
                        functools.partial(setter, [var.valueReference], [value]))

    def tune(self, values: dict[str, float]) -> None:
        """Set tunable parameters between two steps (variability="tunable" may be set in step
        mode); an error status raises the FMU's error."""
        self._apply(values)

    def get_state(self) -> bytes:
        """The instance's whole state, serialized (fmi2GetFMUstate, fmi2SerializeFMUstate;
        FMI 3: fmi3GetFMUState, fmi3SerializeFMUState)."""
        self._can_save_state()
        state = self._guarded(*self._state_call("GetFMUstate"))
        try:
            call, serialize = self._state_call("SerializeFMUstate")
            return bytes(self._guarded(call, lambda: serialize(state)))
        finally:
            call, free = self._state_call("FreeFMUstate")
            self._guard(call, lambda: free(state))

    def set_state(self, data: bytes) -> None:
        """Restore ``get_state``'s bytes (fmi2DeSerializeFMUstate, fmi2SetFMUstate; FMI 3:
        fmi3DeserializeFMUState, fmi3SetFMUState); bytes the FMU refuses raise its error,
        which names what is wrong with them."""
        self._can_save_state()
        call, deserialize = self._state_call("DeSerializeFMUstate")
        state = self._guarded(call, lambda: deserialize(data))
        try:
            call, restore = self._state_call("SetFMUstate")
            self._guard(call, lambda: restore(state))
        finally:
            call, free = self._state_call("FreeFMUstate")
            self._guard(call, lambda: free(state))

    def _state_call(self, fmi2_name: str) -> tuple[str, Callable]:
        """(the call's name in this FMU's version, fmpy's method): FMI 3 spells them
        FMUState and Deserialize."""
        name = fmi2_name if self.fmi == 2 else \
            fmi2_name.replace("FMUstate", "FMUState").replace("DeSerialize", "Deserialize")
        return f"fmi{self.fmi}{name}", getattr(self.fmu, name[0].lower() + name[1:])

    def _can_save_state(self) -> None:
        cs = self.component.model_description.coSimulation
        if not (cs is not None and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate):
            raise FmuError(f"component '{self.name}': its FMU {self.component.fmu_path} cannot "
                           "save its state (its model description does not declare "
                           "canGetAndSetFMUstate and canSerializeFMUstate)")

    def _guarded(self, call: str, fn: Callable[[], object]):
        result: list = []
        self._guard(call, lambda: result.append(fn()))
        return result[0]

    def real_port(self, names: Sequence[str], buffer=None, offset: int = 0) -> RealPort:
        vrs = [self.component.variables[n].valueReference for n in names]
        return RealPort(names, vrs, buffer, offset)

    @property
    def reusable(self) -> bool:
        """Instantiated and never failed: a reset can bring it back for another run."""
        return self._instantiated and self._worst_status < 2

    def rebind(self, component: Component, log_sink: LogSink) -> None:
        """Serve another run's component of the same FMU (its parameters, its log)."""
        self.component = component
        self.name = component.name
        self._log_sink = log_sink
        self.last_problem = ""

    def close(self) -> None:
        """Terminate and free the instance and unload the library; never raises.

        FMI allows no call at all after a Fatal status (pythonfmu has then released its Python
        object, and fmi2Terminate would crash the process), and only freeing after an Error:
        such an instance is left as it is, its library loaded.
        """
        if self._worst_status >= 4:
            return
        try:
            if self._instantiated:
                if self._worst_status < 3:
                    try:
                        self.fmu.terminate()
                    except Exception:  # noqa: BLE001 - an instance that failed may refuse
                        pass
                self._instantiated = False
                self.fmu.freeInstance()  # also unloads the library
            else:
                self.fmu.freeLibrary()
        except Exception:  # noqa: BLE001
            pass
