"""The ``hapticfmu`` command line.

Errors the user can fix are reported as one line on stderr, naming the culprit, with the exit
codes of :data:`orchestrator.errors.EXIT_CODES`; ``--debug`` shows the traceback instead.
"""

# They register their commands, in this order.
from . import commands, exchange, sweep, analysis, passivity, tdpa  # noqa: F401, I001
from . import coupling_design, workspace, jitter  # noqa: F401, I001
from .app import app, main

__all__ = ["app", "main"]
