"""The error of the results package (kept apart so the recording process imports little)."""

from ..errors import HapticFmuError


class ResultsFileError(HapticFmuError, ValueError):
    """The file is not a readable hapticfmu MCAP recording, or cannot be written."""

    exit_code = 2


class ResultsWriteError(ResultsFileError):
    """Writing a recording failed part-way (disk full, I/O error): the file was finalized with
    what was written before. ``exit_code``: the command line's (orchestrator.errors)."""

    exit_code = 5
