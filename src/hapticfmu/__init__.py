"""hapticfmu: the component library of the haptic co-simulation (pure numerics, no FMI).

Import :mod:`hapticfmu.models` for the component models and :mod:`hapticfmu.results` for
reading recorded runs (``hapticfmu.results.read(path)``).
"""

__version__ = "0.1.0"
