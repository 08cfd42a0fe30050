"""The one pythonfmu adapter every hapticfmu FMU uses: FMI variables from the model's signal table.

A slave script subclasses :class:`ModelSlave` and names its model class; nothing else. The
adapter holds parameters and inputs, builds the model when the parameters are final, computes
the outputs from the current inputs on demand (direct feedthrough, see hapticfmu.models.base) and
commits the sample in ``do_step``. It holds no numerics of its own.
"""

from __future__ import annotations

import sys


from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment

import hapticfmu
from hapticfmu.signals import parameter_signals

_VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CASTS = {"Real": float, "Integer": int, "Boolean": bool}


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
        self._u = [float(row.start) for row in cls.INPUTS]
        self._t0 = 0.0
        self._t = 0.0
        self._model = None
        self._y: tuple = ()
        self._y_valid = False
        for row in self._param_rows:
            self._register(row, Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Initial.exact,
                           getter=self._param_getter(row.name),
                           setter=self._param_setter(row.name, _CASTS[row.type]))
        for i, row in enumerate(cls.INPUTS):
            self._register(row, Fmi2Causality.input, Fmi2Variability.continuous, None,
                           getter=self._input_getter(i), setter=self._input_setter(i))
        for i, row in enumerate(cls.OUTPUTS):
            self._register(row, Fmi2Causality.output, Fmi2Variability.continuous,
                           Fmi2Initial.calculated, getter=self._output_getter(i), setter=None)

        by_name = {var.name: vr for vr, var in self.vars.items()}
        self._input_slot = {by_name[row.name]: i for i, row in enumerate(cls.INPUTS)}
        self._output_slot = {by_name[row.name]: i for i, row in enumerate(cls.OUTPUTS)}

    # The hot path: one dict lookup per value instead of pythonfmu's per-variable dispatch.
    def set_real(self, vrs, values):
        slots = self._input_slot
        u = self._u
        for vr, value in zip(vrs, values):
            i = slots.get(vr)
            if i is None:
                super().set_real([vr], [value])
            else:
                u[i] = value
        self._y_valid = False

    def get_real(self, vrs):
        slots = self._output_slot
        y = self._outputs()
        return [y[slots[vr]] if vr in slots else float(self.vars[vr].getter()) for vr in vrs]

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

    def _param_setter(self, name, cast):
        def set_param(value):
            self._params[name] = cast(value)
            self._model = None
        return set_param

    def _input_getter(self, i):
        return lambda: self._u[i]

    def _input_setter(self, i):
        def set_input(value):
            self._u[i] = value
            self._y_valid = False
        return set_input

    def _output_getter(self, i):
        return lambda: self._outputs()[i]

    def _ensure_model(self):
        if self._model is None:
            self._model = self.model_class(self.model_class.Params(**self._params))
            self._model.reset(self._t0)
            self._y_valid = False
        return self._model

    def _outputs(self) -> tuple:
        if not self._y_valid:
            self._y = self._ensure_model().outputs(self._t, self._u)
            self._y_valid = True
        return self._y

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        # pythonfmu 0.7.0's runtime crashes in the next fmi2Instantiate if it finds this script
        # already in sys.modules (a refcount bug in its constructor). Forget the module once the
        # constructor is done, so every instantiation imports it afresh. Every FMI 2 host calls
        # fmi2SetupExperiment first, and our module holds no state of its own.
        sys.modules.pop(type(self).__module__, None)
        self._t0 = self._t = start_time
        self._model = None

    def exit_initialization_mode(self):
        self._ensure_model()

    def do_step(self, current_time, step_size):
        self._ensure_model().advance(current_time, step_size, self._u)
        self._t = current_time + step_size
        self._y_valid = False
        return True
