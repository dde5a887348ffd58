"""Start-up: `import explorer` and `dlac --help` load no heavy package, the public names still
resolve (`from explorer import solve`), `--backend auto` leaves Warp alone without a CUDA driver,
devices are found once per process, OpenCL programs are built when a call needs them, and the
first-run notice goes to a terminal only."""
from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

import explorer

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("scipy", "warp", "pyopencl", "moderngl", "pyarrow", "PIL", "ezdxf", "dask")


def loaded_after(code: str) -> list[str]:
    """The HEAVY packages (and numpy, tqdm) in sys.modules after `code` runs in a fresh interpreter."""
    probe = (f"import sys\n{code}\n"
             f"print('\\n' + __import__('json').dumps([m for m in {(*HEAVY, 'numpy', 'tqdm')!r} if m in sys.modules]))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_import_explorer_loads_nothing_heavy():
    assert loaded_after("import explorer, kernels, kernels.errors, kernels.status") == []


CLI_HELP = """
import contextlib, io
from explorer.cli import COMMANDS, main
for argv in [["--help"]] + [[c, "--help"] for c in COMMANDS]:
    with contextlib.redirect_stdout(io.StringIO()) as out:
        try:
            main(argv)
        except SystemExit as e:
            assert e.code == 0, (argv, e.code)
    assert "usage: dlac" in out.getvalue(), argv
"""


def test_dlac_help_loads_nothing_heavy():
    """`dlac --help` and every `dlac COMMAND --help`: not even numpy."""
    assert loaded_after(CLI_HELP) == []


def test_python_m_explorer_help():
    r = subprocess.run([sys.executable, "-m", "explorer", "--help"], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0 and "usage: dlac" in r.stdout and r.stderr == ""


def test_solve_loads_what_it_uses_only():
    """`dlac solve` on the numpy reference (its default backend)."""
    got = loaded_after("from explorer.cli import main\n"
                       "assert main(['solve', '--alpha', '-2/3', '--N', '39', '--theta0', '60', '--theta1', '30',"
                       " '--json']) == 0")
    assert got == ["numpy"]         # (stdout is a pipe: no progress bar, no tqdm)


def test_public_names_resolve():
    from explorer import DLACCurve, DLACError, G1Problem, solve, solve_problems, spline   # noqa: F401
    import kernels
    fam = solve(0, 0, 1.0, 1, 0, 0.5, alpha=-2 / 3, N=39)
    assert isinstance(fam.chosen.curve(), DLACCurve) and callable(spline)
    assert issubclass(kernels.BackendError, DLACError) and "numpy" in kernels.available_backends()


def test_dir_lists_the_public_names():
    names = dir(explorer)
    for name in ("solve", "solve_problems", "solve_lac", "SmoothLAC", "spline", "sweep", "G1Problem", "Family",
                 "DLACCurve", "DLACError", "__version__"):
        assert name in names and name in explorer.__all__
    import importlib.util
    for name in explorer.__all__:
        module = explorer._LAZY.get(name, ("explorer", None))[0]
        if importlib.util.find_spec(module) is not None:      # explorer.notebook may come later
            assert getattr(explorer, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        explorer.nonsense       # noqa: B018


def test_version_is_pyproject_version():
    with open(ROOT / "pyproject.toml", "rb") as f:
        assert explorer.__version__ == tomllib.load(f)["project"]["version"]


def test_version_flag(capsys):
    from explorer.cli import main
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out == f"dlac-explorer {explorer.__version__}\n"


def test_auto_without_a_cuda_driver_leaves_warp_alone():
    """(warp:cpu, the choice where OpenCL has no device, needs Warp.)"""
    loaded_after("import kernels.registry as r\nr._probes['cuda'] = False\nname = r.auto_choice()\n"
                 "assert name == 'warp:cpu' or 'warp' not in sys.modules, name")


def test_cuda_probe_imports_no_warp():
    got = loaded_after("import kernels.registry as r\nassert r.cuda_driver_present() in (True, False)")
    assert "warp" not in got


def test_devices_are_found_once_per_process(monkeypatch):
    pytest.importorskip("pyopencl")
    import kernels.opencl.backend as ob
    import kernels.registry as reg
    calls = []
    real = ob.opencl_devices

    def counted():
        calls.append(1)
        return real()

    monkeypatch.setattr(ob, "opencl_devices", counted)
    monkeypatch.setattr(reg, "_probes", {"cuda": False})
    monkeypatch.setattr(reg, "_cache", {})
    if not reg._opencl_infos():
        pytest.skip("no OpenCL device")
    reg.auto_choice()
    reg.available_backends()
    reg.backend_infos()
    reg.get_backend(reg._opencl_infos()[0].name)
    assert len(calls) == 1


def test_opencl_programs_are_built_when_needed(monkeypatch):
    pytest.importorskip("pyopencl")
    import kernels.opencl.backend as ob
    devices = [(bid, d) for bid, d in ob.opencl_devices() if ob.has_fp64(d) and ob.compiler_problem(d) is None]
    if not devices:
        pytest.skip("no OpenCL float64 device that builds programs")
    bid, dev = devices[0]
    monkeypatch.setattr(ob, "_programs", {})
    be = ob.OpenCLBackend(bid, dev)
    assert ob._programs.get((dev.int_ptr, False), {}) == {}          # a backend alone builds nothing
    assert ("choose_min" in be._kernels) == ob._usable(dev, "choose.cl")
    assert ob._programs.get((dev.int_ptr, False), {}) == {}          # nor does asking what it has
    be._kernels["s_angle_table"]
    assert sorted(ob._programs[(dev.int_ptr, False)]) == ["s_shape.cl"]
    programs = ob._build(dev, False)                                 # the index is every kernel of SOURCES
    kernels = {k.function_name: f for f, prg in programs.items() for k in prg.all_kernels()}
    assert kernels == be._kernels.index


def test_a_device_that_builds_nothing_is_one_backend_error_and_a_broken_source_its_own(monkeypatch):
    """A build that fails on a device whose compiler also fails the trivial probe is the device's
    (BackendError naming it and the compiler's error); where the probe builds, the source's own
    error comes through unchanged (a kernel bug is not blamed on the driver)."""
    cl = pytest.importorskip("pyopencl")
    import kernels.opencl.backend as ob
    from kernels import BackendError
    devices = [d for _, d in ob.opencl_devices() if ob.compiler_problem(d) is None]
    if not devices:
        pytest.skip("no OpenCL device that builds programs")
    dev = devices[0]
    inc, sources = ob._program_sources()
    monkeypatch.setattr(ob, "_programs", {})
    monkeypatch.setattr(ob, "_program_sources", lambda: (inc, {**sources, "s_shape.cl": "__kernel void broken( {"}))
    with pytest.raises(cl.Error):
        ob._build_program(dev, False, "s_shape.cl")
    monkeypatch.setitem(ob._compiler_problems, dev.int_ptr, "unknown target CPU 'generic'")
    with pytest.raises(BackendError, match=r"builds no program here \(unknown target CPU 'generic'\); choose another"):
        ob._build_program(dev, False, "s_shape.cl")


def test_auto_passes_over_an_opencl_cpu_device_that_builds_nothing(monkeypatch, tmp_path):
    """auto skips an OpenCL CPU device whose compiler fails the probe, and keeps the answer in
    the probe cache: a second process's auto (the in-process answers forgotten) reads it and
    builds nothing."""
    pytest.importorskip("pyopencl")
    import kernels.opencl.backend as ob
    import kernels.registry as reg
    cpus = [b for b in reg._opencl_infos() if b.kind == "cpu" and b.fp64]
    if not cpus:
        pytest.skip("no OpenCL CPU device")
    first = cpus[0].name
    devices = dict(ob.opencl_devices())
    monkeypatch.setenv("DLAC_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(ob, "_compiler_problems", {})
    probed = []

    def probe(device):
        probed.append(device.int_ptr)
        return "unknown target CPU 'generic'" if device.int_ptr == devices[first].int_ptr else None
    monkeypatch.setattr(ob, "compiler_problem", probe)
    chosen = reg.auto_choice(batches="small")
    assert chosen != first
    kept = json.loads((tmp_path / ob.PROBE_FILE).read_text())
    assert kept[ob._device_key(devices[first])] == "unknown target CPU 'generic'"
    monkeypatch.setattr(ob, "compiler_problem", lambda device: pytest.fail("probed again"))
    assert reg.auto_choice(batches="small") == chosen
    assert list(tmp_path.iterdir()) == [tmp_path / ob.PROBE_FILE]          # no temporary file left


def test_the_probe_cache_is_only_not_used_where_it_cannot_be(monkeypatch, tmp_path):
    """A cache file that is not JSON, or a folder that cannot be made, leaves the probe's answer
    as it is (probed in the process)."""
    pytest.importorskip("pyopencl")
    import kernels.opencl.backend as ob
    devices = ob.opencl_devices()
    if not devices:
        pytest.skip("no OpenCL device")
    dev = devices[0][1]
    monkeypatch.setattr(ob, "_compiler_problems", {})
    monkeypatch.setattr(ob, "compiler_problem", lambda device: "stand-in")
    (tmp_path / ob.PROBE_FILE).write_text("{not json")
    assert ob.remembered_problem(dev, {"DLAC_CACHE_DIR": str(tmp_path)}) == "stand-in"
    assert json.loads((tmp_path / ob.PROBE_FILE).read_text()) == {ob._device_key(dev): "stand-in"}
    blocked = tmp_path / "file"
    blocked.write_text("")
    assert ob.remembered_problem(dev, {"DLAC_CACHE_DIR": str(blocked / "sub")}) == "stand-in"
    assert ob.probe_cache({"XDG_CACHE_HOME": "/x"}) == Path("/x/dlac-explorer") / ob.PROBE_FILE


def test_the_probe_reports_a_compiler_error_line():
    import kernels.opencl.backend as ob
    log = "Build on <Device>:\n\nerror: unknown target CPU 'generic'\nDevice failed to build the program"
    assert ob._first_error(log) == "unknown target CPU 'generic'"
    assert ob._first_error("clBuildProgram failed") == "clBuildProgram failed"
    assert ob._first_error("") == "the build failed"


def test_a_listed_device_that_builds_nothing_gets_one_line_and_exit_2(tmp_path):
    """Every listed device whose compiler fails the probe here (e.g. a PyPI PoCL whose LLVM does
    not know this CPU): `dlac backends` says so, a sweep on it is one line and exit 2."""
    from kernels import available_backends, backend_problem
    broken = [n for n in available_backends() if backend_problem(n) is not None]
    if not broken:
        pytest.skip("every listed device builds programs here (the path is tested above with a stand-in)")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    listing = subprocess.run([sys.executable, "-m", "explorer", "backends"], capture_output=True, text=True, env=env)
    assert listing.returncode == 0
    for name in broken:
        line = next(ln for ln in listing.stdout.splitlines() if f" {name} " in ln)
        assert f"no: {backend_problem(name)}" in line
        r = subprocess.run([sys.executable, "-m", "explorer", "sweep", "figure11", "--backend", name, "-o",
                            str(tmp_path / "x.parquet")], capture_output=True, text=True, env=env)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "builds no program here" in r.stderr, r.stderr
        assert not (tmp_path / "x.parquet").exists() and list(tmp_path.iterdir()) == []


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_first_run_notice_only_on_a_terminal_and_only_for_a_long_build(monkeypatch):
    import threading
    from kernels import notice
    monkeypatch.setattr(notice, "_said", threading.Event())
    quick, piped, slow = Terminal(), io.StringIO(), Terminal()
    with notice.building("dev", stream=quick, after=0.5):
        pass
    with notice.building("dev", stream=piped, after=0.0):
        time.sleep(0.2)
    assert quick.getvalue() == "" and piped.getvalue() == ""
    with notice.building("dev", stream=slow, after=0.01):
        time.sleep(0.3)
    assert slow.getvalue() == "dlac: building kernels (first run) for dev ...\n"
    again = Terminal()
    with notice.building("dev", stream=again, after=0.0):
        time.sleep(0.1)
    assert again.getvalue() == ""                                   # once per process
