"""The one error root of hapticfmu and the orchestrator.

It lives here, not in the orchestrator, because the models ship inside FMUs (which carry
``hapticfmu`` but never the orchestrator). Every leaf also subclasses a builtin
(``ValueError``, ``RuntimeError``, ...) so that code catching those keeps working, and builds a
message naming its culprit. ``exit_code`` is the command line's (docs/commands.md).
"""


class HapticFmuError(Exception):
    """Root of every error hapticfmu and the orchestrator raise on purpose."""

    exit_code = 1
