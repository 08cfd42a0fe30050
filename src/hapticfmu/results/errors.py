"""The error of the results package (kept apart so the recording process imports little)."""


class ResultsFileError(ValueError):
    """The file is not a readable hapticfmu MCAP recording, or cannot be written."""
