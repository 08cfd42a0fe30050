"""hapticfmu: the component library of the haptic co-simulation.

:mod:`hapticfmu.models` (the component models) and :mod:`hapticfmu.analysis` (the loop's
theory) are pure numerics, with no FMI and no I/O. :mod:`hapticfmu.results` is the I/O of a
recording: the MCAP layout, its writer and reader (``hapticfmu.results.read(path)``), and the
recording process with its live WebSocket server.
"""

__version__ = "0.1.0"
