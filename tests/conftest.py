"""Shared fixtures and the slow tier: the FMUs are built once per test run into a private cache
(one for all the workers of a parallel run), and what makes a test slow."""

from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

# One BLAS thread in the tests and every process they start, as the command line has
# (orchestrator.cli.app.one_blas_thread): two workers of two BLAS threads each on two cores
# made small matrix work up to 200x slower.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(1, user_api="blas")  # the BLAS a plugin may have loaded before this file

from helpers import TESTS  # noqa: E402
from helpers.pages import PageRunner, reproduce_block  # noqa: E402

# What makes a test slow, whatever its folder: the whole command line in a subprocess (each
# start imports the stack, ~1 s), the docs' examples and the README tour (reproduce), a C host
# or the TypeScript reader built here, a test-only FMU built by pythonfmu's command line. Tests
# slow for another reason (a venv, a foreign engine, a long co-simulation) say so themselves.
SLOW_FIXTURES = frozenset({"run_cli", "recording_under_way", "page_runner", "reproduced",
                           "mcap_js", "c_host", "threads_host", "faulty_fmu"})
# A docs page runs its blocks in order in one directory: under pytest-xdist, one worker takes
# every test of a page (--dist loadgroup), so each page, the README tour and its reproduce run
# once; different pages run on different workers.


def _page_group(item) -> str | None:
    """The page whose directory the test's examples run in (README.md for reproduce)."""
    needs = set(getattr(item, "fixturenames", ()))
    if "reproduced" in needs:
        return reproduce_block()[0].id.split(":")[0]
    if "page_runner" in needs:
        block = item.callspec.params.get("block") if hasattr(item, "callspec") else None
        return block.id.split(":")[0] if block else "pages"
    return None


def pytest_collection_modifyitems(config, items):
    parallel = config.pluginmanager.hasplugin("xdist")
    for item in items:
        if set(getattr(item, "fixturenames", ())) & SLOW_FIXTURES:
            item.add_marker(pytest.mark.slow)
        group = _page_group(item) if parallel else None
        if group:
            item.add_marker(pytest.mark.xdist_group(group))


def pytest_sessionfinish(session, exitstatus):
    session.config.stash[_EXIT_STATUS] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave without the interpreter's teardown, as the CLI does (see orchestrator.cli.main):
    the tests load pythonfmu FMUs in this process, whose libraries can abort at exit after the
    summary has been printed, turning a green run red. A pytest-xdist worker leaves so too,
    its reports sent by then (pytest_sessionfinish)."""
    status = config.stash.get(_EXIT_STATUS, None)
    if status is not None:
        # A worker's controller ends the session as soon as the reports are in: execnet then
        # interrupts the worker's main thread (a KeyboardInterrupt), which cut this release
        # short and left the worker's pool folder behind. Ignored, the interrupt does nothing.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        app = sys.modules.get("orchestrator.cli.app")
        if app is not None:
            app.release_instances()  # the sweeps' workers, the kept FMUs and their files
        elif (pool := sys.modules.get("orchestrator.core.pool")) is not None:
            pool.close_pool()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)


_EXIT_STATUS = pytest.StashKey[int]()


def _shared_temp(tmp_path_factory) -> Path:
    """This run's temporary root: under pytest-xdist the one all workers share (each worker's
    own basetemp is a folder in it), else the session's basetemp."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextlib.contextmanager
def _one_worker_at_a_time(lock: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``lock`` (flock): the other workers wait for it."""
    with open(lock, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory) -> Path:
    """A build cache private to this test run, shared by in-process and CLI tests (and by the
    workers of a parallel run: a build lands by an atomic rename, see supply.build)."""
    cache = Path(os.environ.get("HAPTICFMU_TEST_CACHE") or _shared_temp(tmp_path_factory)
                 / "fmu-cache")
    cache.mkdir(parents=True, exist_ok=True)
    os.environ["HAPTICFMU_CACHE"] = str(cache)
    return cache


@pytest.fixture(scope="session")
def fmus(fmu_cache) -> dict[str, Path]:
    from orchestrator.supply.build import build_all

    with _one_worker_at_a_time(fmu_cache.parent / f"{fmu_cache.name}.lock"):  # one builds
        return build_all()


@pytest.fixture(scope="session")
def fmus3(fmus, fmu_cache) -> dict[str, Path]:
    """The FMI 3.0 twins of ``fmus``."""
    from orchestrator.supply.build import build_all

    with _one_worker_at_a_time(fmu_cache.parent / f"{fmu_cache.name}.lock"):
        return build_all(fmi=3)


@pytest.fixture(scope="session")
def run_cli(fmus, tmp_path_factory):
    """Run the real ``hapticfmu`` entry point in a subprocess, by default in a scratch
    directory: a command's default output (``stability.png``, ``paper-proposed.mcap``) must
    never land in the checkout."""
    scratch = tmp_path_factory.mktemp("cli-cwd")

    def run(*args: str, cwd: Path | None = None, timeout: float = 1200):  # a hang guard
        return subprocess.run(
            [sys.executable, "-m", "orchestrator.cli", *args],
            capture_output=True, text=True, cwd=cwd or scratch, timeout=timeout,
            env=os.environ.copy(),
        )

    return run


@pytest.fixture(scope="session")
def simulate_scenario(fmus):
    """Run a scenario in-process and return (arrays keyed comp.var, time [s], result)."""
    import numpy as np

    from orchestrator import prepare, simulate
    from orchestrator.core.master import ArrayRecorder

    def run(scenario="paper-proposed", *assignments: str, observers=(), **experiment):
        system = prepare(scenario, list(assignments), **experiment)
        recorder = ArrayRecorder()
        result = simulate(system, [recorder, *observers])
        return recorder.arrays(), np.asarray(recorder.time_ns) * 1e-9, result

    return run


HERE = TESTS


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory) -> Path:
    """The test-only fault-injection FMU, built by pythonfmu's own command line."""
    out = tmp_path_factory.mktemp("faulty-fmu")
    subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f",
         str(HERE / "fmus" / "hapticfmu_faulty.py"), "-d", str(out), "--no-external-tool"],
        check=True, capture_output=True, cwd=out,
    )
    return out / "HapticFaulty.fmu"


@pytest.fixture(scope="session")
def error_fmu(tmp_path_factory) -> Path:
    """A C FMU (compiled here with gcc) whose fmi2DoStep returns fmi2Error at fail_time."""
    import zipfile

    import fmpy

    out = tmp_path_factory.mktemp("error-fmu")
    library = out / "HapticError.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-I", str(headers), "-o", str(library),
                    str(HERE / "fmus" / "error_fmu.c")], check=True, capture_output=True)
    fmu = out / "HapticError.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.write(HERE / "fmus" / "error_fmu.xml", "modelDescription.xml")
        archive.write(library, "binaries/linux64/HapticError.so")
    return fmu


@pytest.fixture(scope="session")
def stop_fmu3(tmp_path_factory) -> Path:
    """A C FMI 3 FMU (compiled here with gcc) whose fmi3DoStep asks to terminate the
    simulation at stop_time."""
    import zipfile

    import fmpy

    out = tmp_path_factory.mktemp("stop-fmu3")
    library = out / "HapticStop.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-fvisibility=hidden", "-I", str(headers),
                    "-o", str(library), str(HERE / "fmus" / "stop_fmu3.c")],
                   check=True, capture_output=True)
    fmu = out / "HapticStop.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.write(HERE / "fmus" / "stop_fmu3.xml", "modelDescription.xml")
        archive.write(library, "binaries/x86_64-linux/HapticStop.so")
    return fmu


@pytest.fixture
def fault_scenario(tmp_path, faulty_fmu):
    """Write paper-typical with the faulty FMU between the DOB and the ZOH."""

    def write(mode: int, fail_time: float = 0.5, extra: str = "", name: str = "fault",
              fmu: Path | None = None) -> Path:
        path = tmp_path / f"{name}.toml"
        parameters = f"mode = {mode}, fail_time = {fail_time}" if fmu is None \
            else f"fail_time = {fail_time}"
        path.write_text(f"""extends = "paper-typical"
name = "{name}"

[experiment]
stop_time = 1.0
{extra}
[components.fault]
fmu = "{fmu or faulty_fmu}"
parameters = {{ {parameters} }}

[connections]
"dob.F" = ["fault.u"]
"fault.y" = ["zoh.F_in"]
""")
        return path

    return write


@pytest.fixture(scope="session")
def mcap_js(tmp_path_factory):
    """Read an MCAP file with the TypeScript implementation (@mcap/core, from the npm registry)
    and decode its messages with Foxglove's own decoders."""
    import json
    import shutil

    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("node and npm are needed for the independent MCAP reader")
    where = tmp_path_factory.mktemp("mcap-js")
    subprocess.run(["npm", "install", "--no-audit", "--no-fund", "--silent", "@mcap/core@2",
                    "@mcap/support@1", "@mcap/nodejs@1", "@foxglove/rosmsg@5",
                    "@foxglove/rosmsg-serialization@2"], cwd=where, check=True,
                   capture_output=True, timeout=600)
    script = where / "read_mcap.mjs"
    shutil.copy(HERE / "interop" / "read_mcap.mjs", script)

    def read(path: Path, step_ns: int = 1_000_000) -> dict:
        proc = subprocess.run(["node", str(script), str(path), str(step_ns)], cwd=where,
                              capture_output=True, text=True, timeout=1200)
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    return read


@pytest.fixture(scope="session")
def c_host(tmp_path_factory) -> Path:
    """A plain C FMI 2 host (tests/interop/c_host.c): no Python in its process."""
    import shutil

    import fmpy

    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the C host")
    out = tmp_path_factory.mktemp("c-host") / "c_host"
    subprocess.run(["gcc", "-O1", "-I", str(Path(fmpy.__file__).parent / "c-code"), "-o",
                    str(out), str(HERE / "interop" / "c_host.c"), "-ldl"], check=True)
    return out


@pytest.fixture(scope="session")
def threads_host(c_host) -> Path:
    """A C host that calls FMUs from several threads at once (tests/interop/threads_host.c)."""
    import fmpy

    out = c_host.parent / "threads_host"
    subprocess.run(["gcc", "-O1", "-pthread", "-I", str(Path(fmpy.__file__).parent / "c-code"),
                    "-o", str(out), str(HERE / "interop" / "threads_host.c"), "-ldl"],
                   check=True)
    return out


@pytest.fixture(scope="session")
def wait_for():
    """``wait_for(condition, directory, timeout)``: block until ``condition()`` is true,
    woken by each change in ``directory`` (Linux inotify: a file created, written, renamed or
    removed there), not by polling; False if ``timeout`` [s] (a hang guard) passed first."""
    import ctypes
    import select
    import time

    libc = ctypes.CDLL(None, use_errno=True)
    # IN_CREATE | IN_CLOSE_WRITE | IN_MODIFY | IN_MOVED_TO | IN_MOVED_FROM | IN_DELETE
    mask = 0x100 | 0x8 | 0x2 | 0x80 | 0x40 | 0x200

    def wait(condition, directory: Path, timeout: float = 300.0) -> bool:
        fd = libc.inotify_init1(os.O_CLOEXEC | os.O_NONBLOCK)
        assert fd >= 0, os.strerror(ctypes.get_errno())
        try:
            assert libc.inotify_add_watch(fd, str(directory).encode(), mask) >= 0
            deadline = time.monotonic() + timeout
            while not condition():  # (checked after the watch is set: no change is missed)
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                if select.select([fd], [], [], left)[0]:
                    os.read(fd, 65536)
            return True
        finally:
            os.close(fd)

    return wait


def chunks_in(path: Path) -> int:
    """How many complete chunks of messages the MCAP file being written at ``path`` holds
    (read with the mcap library's stream reader, up to where the writer is)."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    count = 0
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f, emit_chunks=True).records:
                count += isinstance(record, Chunk)
    except Exception:  # noqa: BLE001 - the record being written, or the file not yet there
        pass
    return count


@pytest.fixture(scope="session")
def recording_under_way(wait_for):
    """``recording_under_way(out)``: block until the run writing ``out`` has a first chunk of
    points in its ``.partial`` file (some thousand points: ~40 ms of an unpaced run, ~4 s of
    a paced one); True, or False after the hang guard."""

    def wait(out: Path, timeout: float = 300.0) -> bool:
        partial = out.with_name(out.name + ".partial")
        return wait_for(lambda: chunks_in(partial) > 0 or out.exists(), out.parent, timeout)

    return wait


@pytest.fixture(scope="session")
def page_runner(fmus, fmu_cache, tmp_path_factory) -> PageRunner:
    """Runs the examples of README.md and docs/ (helpers.pages), each page's once a session."""
    return PageRunner(tmp_path_factory.mktemp("docs"), fmu_cache)


@pytest.fixture(scope="session")
def reproduced(page_runner) -> Path:
    """The folder the README tour's ``hapticfmu reproduce -o DIR`` wrote (the paper's figures
    and report.md): the tour runs once a session, and every test of reproduce reads its DIR."""
    block, folder = reproduce_block()
    failure = page_runner.result(block)
    assert failure is None, failure
    return page_runner.directory(block.page) / folder
