"""The command line as users meet it: built-in scenes by name from any directory, one output
flag spelling (-o/--output, --out kept), `solve --render`, clean stderr, a missing extra named
with its pip command, the OpenCL build log only when asked for."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import pytest

from explorer.cli import build_parser, main
from explorer.io.builtin import builtin_scenes, resolve_scene

ROOT = Path(__file__).resolve().parent.parent


def dlac(*args, cwd=None, env=None, prelude=""):
    """`python -m explorer ARGS` with this checkout's package, from any directory."""
    code = f"import sys\n{prelude}\nfrom explorer.cli import main\nsys.exit(main(sys.argv[1:]))"
    e = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=cwd, env=e)


def test_builtin_scenes_are_the_repository_scenes():
    found = builtin_scenes()
    assert set(found) == {p.stem for p in (ROOT / "scenes").glob("*.toml")}
    for name, path in found.items():
        assert path.read_bytes() == (ROOT / "scenes" / f"{name}.toml").read_bytes()
    assert resolve_scene("figure11") == found["figure11"] == resolve_scene("figure11.toml")


def test_a_path_wins_over_a_builtin_name(tmp_path, monkeypatch):
    (tmp_path / "figure11.toml").write_text('title = "mine"\n[[problem]]\nalpha = -0.5\nN = 6\ntheta0 = 60\ntheta1 = -30\n')
    monkeypatch.chdir(tmp_path)
    assert resolve_scene("figure11.toml") == Path("figure11.toml")
    assert resolve_scene("figure11") == builtin_scenes()["figure11"]     # a name without the file: built-in


def test_builtin_scene_by_name_from_another_directory(tmp_path):
    r = dlac("solve", "--scene", "figure11", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert [len(f["solutions"]) for f in json.loads(r.stdout)] == [7, 3, 2] and r.stderr == ""
    r = dlac("solve", "--scene", str(ROOT / "scenes" / "figure8.toml"), "--json", cwd=tmp_path)   # a path still works
    assert r.returncode == 0 and len(json.loads(r.stdout)) == 8


@pytest.mark.parametrize("args", [
    ["render", "figure8", "-o", "{tmp}/a.png", "--size", "400x250"],
    ["export", "figure6", "--format", "csv", "-o", "{tmp}/a.csv"],
    ["sweep", "figure11", "-o", "{tmp}/a.parquet", "--backend", "numpy", "--quiet"],
    ["flow", "flow", "--steps", "2", "-o", "{tmp}/flow"],
])
def test_every_command_takes_a_builtin_scene(args, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([a.format(tmp=tmp_path) for a in args]) == 0, capsys.readouterr().err
    assert any(tmp_path.iterdir())


def test_view_takes_a_builtin_scene(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["view", "figure11", "--problem", "9"]) == 2               # the scene was found and read
    assert "the scene has 3 problem(s)" in capsys.readouterr().err


def test_unknown_scene_lists_the_builtin_ones(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "--scene", "figure99"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dlac: error: cannot read scene figure99")
    assert "figure11" in err[0] and "flow" in err[0]
    assert main(["render", "nope/figure11.toml", "-o", str(tmp_path / "x.png")]) == 2    # a path is not a name


@pytest.mark.parametrize("command, dest", [
    (["render", "figure11"], "output"), (["export", "figure11", "--format", "svg"], "out"),
    (["sweep", "figure11"], "out"), (["flow", "flow", "--steps", "1"], "out"),
    (["view", "figure11"], "screenshot"), (["solve", "--scene", "figure11"], "output"),
])
@pytest.mark.parametrize("flag", ["-o", "--output", "--out"])
def test_one_output_flag_spelling(command, dest, flag):
    if flag == "--out" and command[0] in ("view", "solve"):
        pytest.skip("--out is the older spelling of render, sweep, export and flow only")
    args = build_parser().parse_args(command + [flag, "x.png"])
    assert getattr(args, dest) == "x.png"
    help_text = build_parser()._subparsers._group_actions[0].choices[command[0]].format_help()
    assert "-o" in help_text and "--output" in help_text


def test_solve_render_prints_the_png_path_and_writes_it(tmp_path):
    png = tmp_path / "out" / "figure11.png"                  # its folder does not exist yet
    r = dlac("solve", "--scene", "figure11", "--render", str(png), "--size", "480x300", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.rstrip().splitlines()[-1] == f"rendered {png}"
    assert "theta1 = 15 deg: S-shaped dLAC" in r.stdout and r.stderr == ""
    from PIL import Image
    with Image.open(png) as im:
        assert im.size == (480, 300)
    r = dlac("solve", "--alpha", "-0.5", "--N", "10", "--theta0", "60", "--theta1", "-30", "--json",
             "--render", str(tmp_path / "one.png"), "--size", "400x250", "-o", str(tmp_path / "one.json"))
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "one.json").read_text())["shape"] == "C"
    assert r.stdout.splitlines() == [f"wrote {tmp_path / 'one.json'}", f"rendered {tmp_path / 'one.png'}"]
    r = dlac("solve", "--scene", "figure11", "--render", str(tmp_path / "x.jpg"))
    assert r.returncode == 2 and "must end with .png" in r.stderr and not (tmp_path / "x.jpg").exists()


def test_normal_runs_leave_stderr_empty(tmp_path):
    """figure10 solved every n (it once warned from numpy on roots with z <= 0), the S family on
    each backend (OpenCL's build log once came as pyopencl's CompilerWarning)."""
    from support import usable_backends
    r = dlac("solve", "--scene", "figure10", "--all-n", prelude="import warnings; warnings.simplefilter('error')")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    one_each = {}                                            # one backend of each framework
    for name in usable_backends():
        one_each.setdefault(name.split(":")[0], name)
    for name in one_each.values():
        r = dlac("solve", "--scene", "figure11", "--backend", name, "--json")
        assert r.returncode == 0 and r.stderr == "", (name, r.stderr)
    r = dlac("render", "figure10", "-o", str(tmp_path / "f10.png"), "--size", "400x250")
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_missing_dask_names_the_extra(tmp_path):
    r = dlac("sweep", "figure11", "-o", str(tmp_path / "d"), "--distributed",
             prelude="sys.modules['distributed'] = None")
    assert r.returncode == 2
    assert r.stderr.strip() == ("dlac: error: --distributed needs distributed, the 'dask' extra: "
                                'pip install "dlac-explorer[dask]"')
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("module, extra, argv, out", [
    ("ezdxf", "cad", ["export", "figure11", "--format", "dxf"], "f.dxf"),
    ("moderngl", "render", ["render", "figure10", "--size", "400x250"], "f.png"),
    ("warp", "warp", ["solve", "--scene", "figure11", "--backend", "warp:cpu", "--render"], "f.png"),
    ("pyopencl", "opencl", ["solve", "--scene", "figure11", "--backend", "opencl", "--render"], "f.png"),
    ("glfw", "view", ["view", "figure11", "--frames", "1"], "f.png"),
])
def test_a_missing_optional_library_names_its_extra(tmp_path, module, extra, argv, out):
    """Each optional library missing (None in sys.modules: its import fails): one line that names
    the extra and its pip command, exit 2, no output file (pyproject.toml's extras)."""
    target = tmp_path / out
    args = [*argv, str(target)] if argv[0] == "solve" else [*argv, "-o", str(target)]
    r = dlac(*args, prelude=f"sys.modules[{module!r}] = None")
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert "\n" not in line and line.startswith("dlac: error: ")
    assert line.endswith(f"needs {module}, the '{extra}' extra: pip install \"dlac-explorer[{extra}]\""), line
    assert not target.exists()


def test_opencl_build_log_only_when_verbose(monkeypatch, capsys):
    """kernels/opencl/backend._build: -w and no CompilerWarning by default; with DLAC_VERBOSE
    (dlac -v) no -w, and the log on stderr."""
    import kernels.opencl.backend as ob

    class CompilerWarning(UserWarning):
        pass

    seen = []

    class Program:
        def __init__(self, ctx, src):
            pass

        def build(self, options):
            seen.append(list(options))
            warnings.warn("Non-empty compiler output encountered", CompilerWarning)
            return self

        def get_build_info(self, device, what):
            return "warning: a remark of the compiler"

    class FakeCL:
        pass

    fake = FakeCL()
    fake.Program, fake.CompilerWarning = Program, CompilerWarning
    fake.program_build_info = type("I", (), {"LOG": 0})

    class Device:
        int_ptr, extensions, name = 12345, "cl_khr_fp64", "fake device"

    monkeypatch.setattr(ob, "load_opencl", lambda: fake)
    monkeypatch.setattr(ob, "_context", lambda device: (None, None))
    monkeypatch.setattr(ob, "_programs", {})
    for verbose in (False, True):
        monkeypatch.setattr(ob, "_programs", {})
        if verbose:
            monkeypatch.setenv("DLAC_VERBOSE", "1")
        else:
            monkeypatch.delenv("DLAC_VERBOSE", raising=False)
            monkeypatch.delenv("DLAC_DEBUG", raising=False)
        seen.clear()
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            ob._build(Device(), False)
        err = capsys.readouterr().err
        assert seen and all(("-w" in o) != verbose for o in seen)
        assert ("OpenCL build log of" in err and "a remark of the compiler" in err) == verbose
        assert (err == "") != verbose


def test_verbose_flag_sets_the_environment(monkeypatch, capsys):
    monkeypatch.setenv("DLAC_VERBOSE", "")          # recorded, so that the teardown drops what main sets
    monkeypatch.delenv("DLAC_VERBOSE")
    assert main(["-v", "backends", "--json"]) == 0
    assert os.environ.get("DLAC_VERBOSE") == "1"
    capsys.readouterr()


def test_gallery_is_a_loop_over_dlac_commands(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "gallery.py"), "--out", str(tmp_path), "--size", "400x250"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in tmp_path.iterdir())
    made_elsewhere = {"regress_diff.png", "viewer_drag.png", "live_map.png"}    # scripts/doc_pictures.py's
    assert names == sorted(p.name for p in (ROOT / "docs" / "gallery").iterdir() if p.name not in made_elsewhere)
    commands = [ln for ln in r.stdout.splitlines() if ln.startswith("dlac ")]
    assert len(commands) == len(names)                      # one command per picture (flow: its frames)
    kinds = set()
    for line in commands:          # each kind of command reproduces its picture from the shell
        args = line.split()[1:]    # (render: one scene of five; test_render_scenes draws them all)
        if args[0] == "flow" or args[0] in kinds:
            continue
        kinds.add(args[0])
        flag = "--render" if "--render" in args else "-o"
        out = Path(args[args.index(flag) + 1])
        again = tmp_path / f"again-{out.name}"
        args[args.index(flag) + 1] = str(again)
        assert main(args) == 0
        assert again.read_bytes() == out.read_bytes(), line
    assert kinds == {"render", "export", "spline"}


def test_readme_commands_are_what_ci_and_the_quick_start_run(tmp_path):
    """The README's test command is the one .ci/run runs; its first command sets up and then
    solves Fig. 11 on the best backend, prints the table and renders the PNG whose path it
    prints (run here with this checkout's package instead of .venv/bin/dlac)."""
    import re
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```sh\n(.*?)```", readme, re.S)
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1]
    assert ci == ("bash scripts/setup.sh && .venv/bin/ruff check . && .venv/bin/lint-imports"
                  " && xvfb-run -a .venv/bin/python -m pytest -q -n auto")
    assert blocks[1].strip() == ci
    first = blocks[0].strip()
    setup, main_job = first.split(" && ")
    assert "-n auto" in ci and "pytest-xdist" in " ".join(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["test"])
    assert setup == "bash scripts/setup.sh" and main_job.startswith(".venv/bin/dlac solve --scene figure11 --backend auto")
    args = main_job.split()[1:]
    png = args[args.index("--render") + 1]
    r = dlac(*args[:args.index("--render") + 1], str(tmp_path / png), "--size", "480x300", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "theta1 = 15 deg: S-shaped dLAC" in r.stdout and r.stdout.rstrip().endswith(f"rendered {tmp_path / png}")
    assert (tmp_path / png).stat().st_size > 0
    assert "\n## Architecture\n" in readme
