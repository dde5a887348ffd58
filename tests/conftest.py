"""Shared fixtures: every kernel backend usable here (one fixture, ids = backend ids;
DLAC_TEST_BACKENDS=a,b narrows it), the GL context (EGL, llvmpipe) with its error state checked
around every test that uses it, an X display for the live viewer, and the golden images of
tests/golden/ through the project's own pytest plugin (explorer.regress.pytest_plugin:
--dlac-update, or --update-golden, re-renders them; failures go to tests/_failures/)."""
from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

# auto's answers on the OpenCL devices (kernels/opencl/backend.py probe_cache) kept for this run
# alone, not in the user's cache folder; the suite's `dlac` processes inherit it
if "DLAC_CACHE_DIR" not in os.environ:
    os.environ["DLAC_CACHE_DIR"] = tempfile.mkdtemp(prefix="dlac-test-cache-")
    atexit.register(shutil.rmtree, os.environ["DLAC_CACHE_DIR"], True)

from kernels import available_backends, backend_problem, get_backend

pytest_plugins = ["explorer.regress.pytest_plugin", "pytester"]
collect_ignore = ["data"]                  # scenes of the plugin's own tests, not tests of this suite
GOLDEN = Path(__file__).resolve().parent / "golden"
FAILURES = Path(__file__).resolve().parent / "_failures"


def _backend_names() -> tuple[list[str], dict[str, str]]:
    """(the backends the suite runs on, {a listed backend that cannot build a program here: why}):
    a device whose OpenCL compiler fails a trivial build (a PyPI PoCL whose LLVM does not know this
    CPU) is left out, named in the report's header, and tested for its one-line error instead."""
    names = available_backends()
    wanted = os.environ.get("DLAC_TEST_BACKENDS")
    if wanted:
        names = [n for n in names if n in {w.strip() for w in wanted.split(",")}]
    broken = {n: p for n in names if (p := backend_problem(n)) is not None}
    return [n for n in names if n not in broken], broken


BACKENDS, BROKEN_BACKENDS = _backend_names()
DEVICE_BACKENDS = [n for n in BACKENDS if n != "numpy"]


def pytest_report_header(config):
    return [f"dlac: {n} left out: its device builds no program here ({p})" for n, p in BROKEN_BACKENDS.items()]


@pytest.fixture(params=BACKENDS, ids=BACKENDS, scope="session")
def backend(request):
    """Every backend, float64."""
    return get_backend(request.param)


@pytest.fixture(params=DEVICE_BACKENDS, ids=DEVICE_BACKENDS, scope="session")
def backend32(request):
    """Every backend that has a float32 mode."""
    return get_backend(request.param, float32=True)


@pytest.fixture(scope="session")
def numpy_backend():
    return get_backend("numpy")


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", default=False,
                     help="re-render the golden PNGs under tests/golden/ instead of comparing (= --dlac-update)")


def pytest_configure(config):
    if getattr(config.option, "dist", "no") == "load":
        # pytest -n N: tests of one xdist_group run on one worker (test_wheel.py builds one wheel)
        config.option.dist = "loadgroup"
    if getattr(config, "workerinput", {}).get("dlac_loadgroup"):
        # an xdist worker read its loadgroup flag off the command line's --dist (load), not off
        # the line above: without it set here the workers send no group names, and the tests of
        # every xdist_group spread over every worker
        config.option.loadgroup = True
    if config.getoption("--update-golden"):
        config.option.dlac_update = True
    if config.getoption("dlac_output") is None:
        config.option.dlac_output = str(FAILURES)


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """pytest-xdist, on the controller: tell each worker that the run is --dist loadgroup."""
    node.workerinput["dlac_loadgroup"] = getattr(node.config.option, "dist", "no") == "loadgroup"


# Module- and session-scoped fixtures that take seconds to build (the reference's answers, a
# search): under pytest -n N the tests that use one form an xdist_group named after it, so that
# it is built once a run instead of once a worker.  pytest-xdist sends groups out before the
# single tests (--loadscope-reorder, its default), so a group never runs alone at the end.
# Each was built on both workers before; its setup (2 workers, machine at load 5, 2026-12-25):
SHARED_FIXTURES = {
    "test_spline_g2.py::searched": "31.6 s + 28.9 s",
    "test_gpu_paths.py::s_reference_all": "33.5 s + 12.6 s",
    "test_gpu_paths.py::s_reference": "5.5 s + 2.7 s",
    "test_scene_fuzz.py::fuzz_table": "10.9 s + 7.8 s",
    "test_s_solve_vec.py::batch": "11.3 s + 6.7 s (the second worker waiting on the file lock)",
    "test_kernels.py::reference_s": "3.2 s",
    "test_gpu_paths.py::s_hard_reference": "1.3 s, built for each of ~7 backends and devices before",
}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    if not getattr(config.option, "loadgroup", False):
        return
    for item in items:
        if item.get_closest_marker("xdist_group") is not None:
            continue
        here = item.path.name
        for name in getattr(item, "fixturenames", ()):
            if f"{here}::{name}" in SHARED_FIXTURES:
                item.add_marker(pytest.mark.xdist_group(f"{here}::{name}"))
                break


@pytest.fixture(scope="session")
def dlac_golden_dir(pytestconfig) -> Path:
    """The project's goldens: tests/golden/, unless --dlac-golden names another folder."""
    return Path(pytestconfig.getoption("dlac_golden") or GOLDEN)


@pytest.fixture(scope="session")
def gl_session():
    """One offscreen context for the session, from the project's one factory."""
    from explorer.model.errors import DLACError
    from explorer.figure.gl import create_context
    try:
        ctx = create_context()
    except DLACError as e:
        pytest.fail(f"no EGL context for the render tests: {e}")
    yield ctx
    ctx.release()


@pytest.fixture
def gl(gl_session):
    """The GL context; asserts the GL error state is clean before and after the test."""
    assert gl_session.error == "GL_NO_ERROR"
    yield gl_session
    assert gl_session.error == "GL_NO_ERROR"


def _free_display() -> int:
    """A free display number; each pytest-xdist worker (gw0, gw1, ...) looks in its own range of
    eight, so that two workers never start an Xvfb on the same number."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    first = 91 + 8 * (int(worker[2:]) if worker[2:].isdigit() else 0)
    for n in range(first, first + 8):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError(f"no free X display number in :{first}..:{first + 7}")


@contextlib.contextmanager
def _xvfb():
    """An Xvfb of its own (1280 x 800) on a free display, stopped afterwards: its name (":N")."""
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb) and DISPLAY is unset")
    n = _free_display()
    proc = subprocess.Popen([xvfb, f":{n}", "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sock = Path(f"/tmp/.X11-unix/X{n}")
    deadline = time.monotonic() + 15
    while not sock.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"Xvfb :{n} did not start")
        time.sleep(0.05)
    try:
        yield f":{n}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="session")
def xdisplay():
    """An X display for glfw: $DISPLAY when set, else an Xvfb started here (and stopped after)."""
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    with _xvfb() as name:
        yield name


@pytest.fixture
def private_xdisplay(xdisplay):
    """An X display of this test's own, for a test that moves the pointer: the pointer is one per
    display, and on a display shared by the workers another test's windows moved it between
    this test's warp and its press (the X server reported it at the screen's centre).  Where
    Xvfb is not installed, the shared display."""
    if shutil.which("Xvfb") is None:
        yield xdisplay
        return
    with _xvfb() as name:
        yield name
