"""The core: a scenario and its changes validated into a System, FMU instances, the plans of
FMI calls, the stepper that makes them from C, the master and its checkpoints. The only code
on a step's path: the benchmarks guard it, and every recorded signal must stay bit-identical
across a change here."""
