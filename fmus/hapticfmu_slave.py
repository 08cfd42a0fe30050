"""The one pythonfmu adapter every hapticfmu FMU uses: FMI variables from the model's signal table.

A slave script subclasses :class:`ModelSlave` and names its model class; nothing else. The
adapter holds parameters and inputs, builds the model when the parameters are final, computes
the outputs from the current inputs on demand (direct feedthrough, see hapticfmu.models.base) and
commits the sample in ``do_step``. It holds no numerics of its own.

Under hapticfmu's FMU runtime (fmus/runtime) this module is imported privately, as a submodule
of the FMU's own package (see fmus/runtime/hapticfmu_loader.py), and shares its input and
output buffers with the runtime (``_fast_io``).
"""

from __future__ import annotations

import json
import re
import struct
import sys
from array import array
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

import hapticfmu
from hapticfmu.models import snapshot, state
from hapticfmu.signals import parameter_signals

START_VALUES = "hapticfmu_start.json"
_VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CASTS = {"Real": float, "Integer": int, "Boolean": bool}
_ALL = object()
_UNRESOLVED = object()


_VALUE_CODES = {"r": "d", "i": "i", "b": "i"}  # fmi2Real, fmi2Integer, fmi2Boolean (int)
_STATE_KINDS = {"Real": "d", "Integer": "q", "Boolean": "?"}  # hapticfmu.models.state tags


class ModelSlave(Fmi2Slave):
    """Base of the hapticfmu slaves; subclasses set ``model_class``."""

    model_class: type = type(None)
    author = "hapticfmu"
    version = hapticfmu.__version__
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=5.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = self.model_class
        self.description = cls.DESCRIPTION
        self._param_rows = parameter_signals(cls.Params)
        self._params = {row.name: row.start for row in self._param_rows}
        starts = self._start_values()
        for row in self._param_rows:
            if row.name in starts:
                self._params[row.name] = _CASTS[row.type](starts[row.name])
        # Fixed-size arrays our runtime reads and writes in place. Each is pinned by a
        # memoryview: an array exporting its buffer cannot be resized (BufferError), so the
        # addresses the runtime holds never dangle.
        self._u = array("d", [float(starts.get(row.name, row.start)) for row in cls.INPUTS])
        self._y_shared = array("d", bytes(8 * len(cls.OUTPUTS)))
        # [0]: _y and _y_shared hold the current outputs; [1]: log messages are waiting.
        self._valid = array("b", [0, 0])
        self._pins = (memoryview(self._u), memoryview(self._y_shared), memoryview(self._valid))
        self._pack_y = struct.Struct(f"={len(cls.OUTPUTS)}d").pack_into
        self._t0 = 0.0
        self._t = 0.0
        self._model = None
        self._commit = None
        self._memo = None
        self._y: tuple = ()
        for row in self._param_rows:
            variability = Fmi2Variability.tunable if row.tunable else Fmi2Variability.fixed
            self._register(row, Fmi2Causality.parameter, variability, Fmi2Initial.exact,
                           getter=self._param_getter(row.name),
                           setter=self._param_setter(row.name, _CASTS[row.type], row.tunable))
        for i, row in enumerate(cls.INPUTS):
            self._register(row, Fmi2Causality.input, Fmi2Variability.continuous, None,
                           getter=self._input_getter(i), setter=self._input_setter(i))
        for i, row in enumerate(cls.OUTPUTS):
            self._register(row, Fmi2Causality.output, Fmi2Variability.continuous,
                           Fmi2Initial.calculated, getter=self._output_getter(i), setter=None)

        by_name = {var.name: vr for vr, var in self.vars.items()}
        self._input_slot = {by_name[row.name]: i for i, row in enumerate(cls.INPUTS)}
        self._output_slot = {by_name[row.name]: i for i, row in enumerate(cls.OUTPUTS)}
        self._set_plans: dict = {}
        self._get_plans: dict = {}

    # The hot path. A host sends the same value-reference lists every step, so each list is
    # resolved once into input/output slots; pythonfmu's own dispatch is per variable.
    def set_real(self, vrs, values):
        slots = self._slots(vrs, self._input_slot, self._set_plans)
        if slots is None:
            self._set_each(vrs, values)
        elif slots is _ALL:
            self._pins[0][:] = array("d", values)  # in place: a memoryview never resizes
        else:
            u = self._u
            for i, value in zip(slots, values):
                u[i] = value
        self._valid[0] = 0

    def _set_each(self, vrs, values):
        for vr, value in zip(vrs, values):
            i = self._input_slot.get(vr)
            if i is None:
                super().set_real([vr], [value])
            else:
                self._u[i] = value

    def get_real(self, vrs):
        slots = self._slots(vrs, self._output_slot, self._get_plans)
        if slots is None:
            return [float(self.vars[vr].getter()) if vr not in self._output_slot
                    else self._outputs()[self._output_slot[vr]] for vr in vrs]
        y = self._outputs()
        # pythonfmu's runtime reads the result with PyList_GetItem: it must be a list.
        return list(y) if slots is _ALL else [y[i] for i in slots]

    @staticmethod
    def _slots(vrs, slot_of, plans):
        """The slots of ``vrs`` (``_ALL``: every slot in order; None: not all are slots)."""
        key = tuple(vrs)
        plan = plans.get(key, _UNRESOLVED)
        if plan is _UNRESOLVED:
            if len(plans) > 64:  # a host that varies its lists: do not grow without bound
                plans.clear()
            slots = [slot_of.get(vr) for vr in key]
            plan = (None if None in slots else
                    _ALL if slots == list(range(len(slot_of))) else tuple(slots))
            plans[key] = plan
        return plan

    # --- the protocol of hapticfmu's runtime (fmus/runtime): values and logs as bytes ------
    def _get_values(self, kind: str, vrs: bytes) -> bytes:
        refs = array("I", vrs).tolist()
        get = {"r": self.get_real, "i": self.get_integer, "b": self.get_boolean}[kind]
        return array(_VALUE_CODES[kind], [int(v) if kind != "r" else v
                                          for v in get(refs)]).tobytes()

    def _set_values(self, kind: str, vrs: bytes, values: bytes) -> None:
        refs = array("I", vrs).tolist()
        data = array(_VALUE_CODES[kind], values).tolist()
        if kind == "r":
            self.set_real(refs, data)
        elif kind == "i":
            self.set_integer(refs, data)
        else:
            self.set_boolean(refs, [bool(v) for v in data])

    def log(self, msg, status=Fmi2Status.ok, category=None, debug=None):
        super().log(msg, status, category, debug)
        self._valid[1] = 1

    def _take_log(self, logging_on: int) -> bytes:
        """Queued messages as "status\\x1fcategory\\x1ftext\\x1e" records (fmi2OK ones only
        with logging on), and the queue emptied."""
        records = [f"{int(m.status)}\x1f{m.category or ''}\x1f{m.msg}\x1e"
                   for m in self.log_queue if logging_on or int(m.status) > 0]
        self.log_queue.clear()
        self._valid[1] = 0
        return "".join(records).encode()

    def _register(self, row, causality, variability, initial, getter, setter):
        var_type = _VARIABLE_TYPES[row.type]
        if row.type != "Real":
            variability = Fmi2Variability.fixed if causality == Fmi2Causality.parameter \
                else Fmi2Variability.discrete
        start = row.start if initial != Fmi2Initial.calculated else None
        self.register_variable(var_type(row.name, start=start, causality=causality,
                                        variability=variability, initial=initial,
                                        description=row.description,
                                        getter=getter, setter=setter))

    # Closures instead of attributes: names such as "x" or "range" would shadow slave members.
    def _param_getter(self, name):
        return lambda: self._params[name]

    def _param_setter(self, name, cast, tunable=False):
        def set_param(value):
            self._params[name] = cast(value)
            if tunable and self._model is not None:  # between steps: the state is kept
                self._model.retune(self.model_class.Params(**self._params))
            else:
                self._model = None
            self._valid[0] = 0  # the outputs of the model to come are not known yet
        return set_param

    def _input_getter(self, i):
        return lambda: self._u[i]

    def _input_setter(self, i):
        def set_input(value):
            self._u[i] = value
            self._valid[0] = 0
        return set_input

    def _output_getter(self, i):
        return lambda: self._outputs()[i]

    def _start_values(self) -> dict:
        """Start values an exported copy of the FMU carries (resources/hapticfmu_start.json,
        written with its model description's start attributes; see
        orchestrator.exchange.variants)."""
        if self.resources is None:
            return {}
        path = Path(self.resources) / START_VALUES
        return json.loads(path.read_text()) if path.is_file() else {}

    def _model_options(self) -> dict:
        """The FMU's own compiled kernel, by path: in a Python host ``hapticfmu`` may be the
        host's installed package rather than the copy in resources/, which has no kernel."""
        kernel = getattr(self.model_class, "KERNEL", None)
        if kernel is None or self.resources is None:
            return {}
        path = Path(self.resources) / "hapticfmu" / "models" / kernel.LIBRARY.name
        return {"kernel": path} if path.is_file() else {}

    def _ensure_model(self):
        if self._model is None:
            self._install(self._new_model(self._params, self._t0))
        return self._model

    def _new_model(self, params, t0):
        model = self.model_class(self.model_class.Params(**params), **self._model_options())
        model.reset(t0)
        bind = getattr(model, "bind_inputs", None)
        if bind is not None:  # _u is pinned: the model may keep views on it
            bind(self._u)
        return model

    def _install(self, model):
        self._model = model
        # evaluate/commit (hapticfmu.models.base): the step reuses what the outputs at the
        # same inputs and state computed; _valid[0] says they still are.
        self._commit = getattr(model, "commit", None) if hasattr(model, "evaluate") else None
        self._memo = None
        self._valid[0] = 0

    def _outputs(self) -> tuple:
        if not self._valid[0]:
            model = self._model
            if model is None:
                model = self._ensure_model()
            if self._commit is None:
                y = model.outputs(self._t, self._u)
            else:  # what the step can reuse: valid while _valid[0] is
                y, self._memo = model.evaluate(self._t, self._u)
            try:  # pack_into checks the count; the message says whose mistake it is
                self._pack_y(self._pins[1], 0, *y)
            except struct.error:
                if len(y) != len(self._y_shared):
                    raise ValueError(f"{self.model_class.__name__}.outputs returned {len(y)} "
                                     f"values; its signal table declares "
                                     f"{len(self._y_shared)}") from None
                raise
            self._y = y
            self._valid[0] = 1
        return self._y

    # Our runtime's call when its outputs are stale: _outputs itself, one call fewer.
    _refresh = _outputs

    def _time(self) -> bytes:
        """For our runtime's FMI 3 layer, the independent variable: the FMU's time (the start
        time, then the end of the last step; a restored state's), one double."""
        return struct.pack("=d", self._t)

    def _fast_io(self) -> bytes:
        """For our runtime: buffer addresses, and the value references of inputs and outputs
        in slot order (int64: u, y, valid, n_in, n_out, n_map, input vrs, output vrs)."""
        ins, outs = sorted(self._input_slot, key=self._input_slot.get), \
            sorted(self._output_slot, key=self._output_slot.get)
        n_map = max([*ins, *outs], default=-1) + 1
        return struct.pack(f"<{6 + len(ins) + len(outs)}q", self._u.buffer_info()[0],
                           self._y_shared.buffer_info()[0], self._valid.buffer_info()[0],
                           len(ins), len(outs), n_map, *ins, *outs)

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        # pythonfmu 0.7.0's runtime (the Windows binary) crashes in the next fmi2Instantiate if
        # it finds this script already in sys.modules (a refcount bug in its constructor).
        # Forget the module once the constructor is done, so every instantiation imports it
        # afresh. Every FMI 2 host calls fmi2SetupExperiment first, and our module holds no
        # state of its own. Under our runtime the script is a private submodule: left alone.
        if "." not in type(self).__module__:
            sys.modules.pop(type(self).__module__, None)
        self._t0 = self._t = start_time
        self._model = None

    def exit_initialization_mode(self):
        self._ensure_model()

    def do_step(self, current_time, step_size):
        model = self._model
        if model is None:
            model = self._ensure_model()
        if self._valid[0] and self._commit is not None and current_time == self._t:
            self._commit(current_time, step_size, self._u, self._memo)  # the outputs' work
        else:
            model.advance(current_time, step_size, self._u)
        self._t = current_time + step_size
        self._valid[0] = 0
        return True

    # --- FMU state: fmi2GetFMUstate & co. (our runtime) and pythonfmu's hooks ---------------
    # The state is the bytes of hapticfmu.models.snapshot.save_host: this FMU's identity, its
    # start time and time, every parameter, the inputs last set and the model's declared
    # state. Get/Set and Serialize/DeSerialize are the same bytes.
    def _get_state(self) -> bytes:
        return snapshot.save_host(self._identity(), (self._t0, self._t),
                                  [self._params[row.name] for row in self._param_rows],
                                  self._u, self._model)

    def _set_state(self, data) -> None:
        """Restore ``_get_state``'s bytes, checked whole before anything changes; the
        shared buffers are written in place, and the outputs are computed afresh."""
        saved, params, model = self._read_state(data)
        if model is not None and model is self._model and not all(
                state.same(params[name], value) for name, value in self._params.items()):
            model.retune(self.model_class.Params(**params))  # tunables only (_read_state)
        self._params = params
        self._t0, self._t = saved.host
        self._pins[0][:] = array("d", saved.inputs)
        self._install(model)
        if model is not None:
            state.restore(model, saved.model)

    def _check_state(self, data) -> None:
        """Raise StateError unless ``_set_state`` would take ``data`` (fmi2DeSerializeFMUstate
        refuses bad bytes at once)."""
        self._read_state(data)

    def _read_state(self, data):
        """(the saved state, its parameters, the model to restore into: this one if it has
        the same fixed parameters, else a new one), everything checked."""
        rows = self._param_rows
        saved = snapshot.read_host(data, self._identity(), "dd",
                                   [_STATE_KINDS[row.type] for row in rows], len(self._u))
        params = {row.name: value for row, value in zip(rows, saved.params)}
        if saved.model is None:
            return saved, params, None
        model = self._model
        if model is None or any(not row.tunable and not state.same(params[row.name],
                                                                   self._params[row.name])
                                for row in rows):
            model = self._new_model(params, saved.host[0])
        state.check(model, saved.model, type(self).__name__)
        return saved, params, model

    def _identity(self):
        """(model identifier, GUID, build) that a state must carry; the GUID is the
        manifest's (our runtime), else the model description's, else unknown ("")."""
        if getattr(self, "_identity_known", None) is None:
            guid = ""
            if self.resources is not None:
                manifest = Path(self.resources) / "hapticfmu_runtime.txt"
                description = Path(self.resources).parent / "modelDescription.xml"
                if manifest.is_file():
                    found = re.search(r"^guid (\S+)", manifest.read_text(), re.M)
                elif description.is_file():
                    found = re.search(r'\sguid="([^"]+)"', description.read_text())
                else:
                    found = None
                guid = found.group(1) if found else ""
            self._identity_known = (type(self).__name__, guid, f"hapticfmu {self.version}")
        return self._identity_known

    # pythonfmu's runtime (the Windows binary) keeps what _get_fmu_state returns as the
    # FMUstate and serializes it with _fmu_state_to_bytes: here, the same bytes.
    def _get_fmu_state(self):
        return self._get_state()

    def _set_fmu_state(self, saved):
        self._set_state(saved)

    @staticmethod
    def _fmu_state_to_bytes(saved):
        return bytes(saved)

    @staticmethod
    def _fmu_state_from_bytes(data):
        return bytes(data)
