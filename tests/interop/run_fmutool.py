"""fmu-manipulation-toolbox's ``fmutool -input FMU -check``, for several FMUs in one process.

``python run_fmutool.py A.fmu B.fmu ...`` prints one JSON line: for each FMU, the exit code of
the tool's own entry point (``fmutool()``, called with the arguments its command line would
get) and what it said. Its logger writes to the stdout of the moment, which is each FMU's own
here; its checkers are made anew by every call. One process saves starting Python, importing
the tool and building its schemas again for each FMU (17 FMUs: 14.5 s of CPU in 17 processes,
2.1 s in one).
"""

import contextlib
import io
import json
import logging
import sys

from fmu_manipulation_toolbox.cli.fmutool import fmutool


def check(path: str) -> tuple[int, str]:
    sys.argv = ["fmutool", "-input", path, "-check"]
    said = io.StringIO()
    code = 0
    with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
        try:
            fmutool()
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else 1
    logger = logging.getLogger("fmu_manipulation_toolbox")
    for handler in list(logger.handlers):  # any its exit left behind: not the next FMU's
        logger.removeHandler(handler)
    return code, said.getvalue()


def main() -> None:
    print(json.dumps({path: check(path) for path in sys.argv[1:]}), flush=True)


if __name__ == "__main__":
    main()
