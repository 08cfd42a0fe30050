"""orchestrator: the co-simulation master over fmpy, its scenarios, FMU builds and CLI.

Python use::

    from orchestrator import prepare, simulate, McapRecorder
    system = prepare("paper-proposed", ["wall.K=500"])
    result = simulate(system, [McapRecorder("run.mcap")])
"""

from .core.master import RunResult, simulate
from .run_io.recorder import McapRecorder, Selection
from .runner import prepare

__all__ = ["McapRecorder", "RunResult", "Selection", "prepare", "simulate"]
