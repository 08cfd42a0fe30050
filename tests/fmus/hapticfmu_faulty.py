"""A fault-injection FMU for the tests only: passes u to y, then misbehaves at fail_time.

mode 0: never fails; 1: do_step returns False (fmi2Discard); 2: do_step raises (fmi2Fatal);
3: y becomes NaN; 4: y becomes 1e12; 5: fmi2GetReal raises; 6: the process is killed (an FMU
that crashes its host, SIGKILL for no core dump); 7: a warning logged at each of the three
steps from fail_time on, and the run goes on.
"""

import math
import os
import signal
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class HapticFaulty(Fmi2Slave):
    description = "Test-only fault injection"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.fail_time = 1.0
        self.mode = 0
        self.count = 0
        self._poison = 0.0
        self._broken_get = False
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=self._y))
        self.register_variable(Integer("count", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete))

    def _y(self):
        if self._broken_get:
            raise RuntimeError("injected fault in fmi2GetReal")
        return self.u + self._poison

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        sys.modules.pop(type(self).__module__, None)  # see fmus/hapticfmu_slave.py

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_time - 1e-12:
            if self.mode == 1:
                self.log("injected discard")
                return False
            if self.mode == 2:
                raise RuntimeError(f"injected fault at t={current_time:g}")
            if self.mode == 3:
                self._poison = math.nan
            if self.mode == 4:
                self._poison = 1e12
            if self.mode == 5:
                self._broken_get = True
            if self.mode == 6:
                os.kill(os.getpid(), signal.SIGKILL)
            if self.mode == 7 and current_time < self.fail_time + 0.0025:
                self.log(f"injected warning at t={current_time:.4f}", Fmi2Status.warning)
        self.count += 1
        return True
