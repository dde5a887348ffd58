"""The package as its users get it: `python -m build` makes an sdist and a wheel (from the sdist);
the wheel, installed into a fresh virtual environment outside the checkout, runs `dlac` from
another directory: --version, a built-in scene by name (solve, JSON; render, PNG) and, where
OpenCL is here, a solve on it (the .cl sources are package data).

The fresh environment takes the wheel alone (pip --no-deps --no-index: offline) and finds the
dependencies in this interpreter's site-packages through a .pth file; such a path line adds the
folder but runs none of its .pth files, so the checkout's editable install stays out of sight.
DLAC_WHEEL_DEPS=1 installs the dependencies from the package index instead."""
from __future__ import annotations

import json
import os
import site
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
pytestmark = [pytest.mark.wheel, pytest.mark.xdist_group("wheel")]      # one build, on one worker


def _can_build_without_isolation() -> bool:
    """setuptools new enough for pyproject.toml (SPDX license) is here: no download needed."""
    try:
        from importlib.metadata import version
        return int(version("setuptools").split(".")[0]) >= 77
    except Exception:  # noqa: BLE001
        return False


def run(cmd, cwd, env=None, timeout=300):
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))} -> {res.returncode}\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return res


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The wheel built and installed once a test run: xdist workers share the build (the
    xdist_group holds only under --dist loadgroup), under a file lock in the run's temp folder;
    the build also writes dlac_explorer.egg-info in the checkout, which two builds at once clobber."""
    from filelock import FileLock
    from support import run_shared_dir
    shared = run_shared_dir(tmp_path_factory)
    with FileLock(str(shared / "dlac-wheel-build.lock")):
        tmp = shared / "dlac-wheel"
        if not (tmp / "installed.json").exists():
            if tmp.exists():
                import shutil
                shutil.rmtree(tmp)                  # a build that failed half-way: again
            tmp.mkdir()
            info = _build_and_install(tmp)
            (tmp / "installed.json").write_text(json.dumps({k: str(v) for k, v in info.items() if k != "env"}))
    info = {k: Path(v) for k, v in json.loads((tmp / "installed.json").read_text()).items()}
    info["env"] = _clean_env()
    return info


def _clean_env() -> dict:
    # the checkout stays off the path of pip and of the installed package (with a checkout on
    # PYTHONPATH, the build's dlac_explorer.egg-info there reads as an installed distribution)
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}


def _build_and_install(tmp: Path) -> dict:
    dist = tmp / "dist"
    cmd = [sys.executable, "-m", "build", "--outdir", str(dist), str(ROOT)]
    if _can_build_without_isolation():
        cmd.insert(3, "--no-isolation")
    run(cmd, cwd=tmp)
    wheels = list(dist.glob("dlac_explorer-*.whl"))
    assert len(wheels) == 1 and len(list(dist.glob("dlac_explorer-*.tar.gz"))) == 1
    env = _clean_env()
    venv = tmp / "venv"
    run([sys.executable, "-m", "venv", str(venv)], cwd=tmp, env=env)
    py = venv / "bin" / "python"
    if os.environ.get("DLAC_WHEEL_DEPS") == "1":
        run([py, "-m", "pip", "install", "-q", f"{wheels[0]}[all]"], cwd=tmp, env=env, timeout=1200)
    else:
        run([py, "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheels[0])], cwd=tmp, env=env)
        purelib = run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp,
                      env=env).stdout.strip()
        (Path(purelib) / "_dlac_test_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    return {"wheel": wheels[0], "bin": venv / "bin", "cwd": elsewhere, "py": py}


def test_wheel_holds_every_subpackage_the_kernel_sources_and_the_scenes(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    for pkg in ("explorer", "kernels"):
        for init in (ROOT / pkg).rglob("__init__.py"):
            assert str(init.relative_to(ROOT)) in names, init
    for src in (ROOT / "kernels" / "opencl" / "cl").iterdir():
        assert f"kernels/opencl/cl/{src.name}" in names
    for scene in (ROOT / "scenes").glob("*.toml"):
        assert f"explorer/scenes/{scene.name}" in names


def test_wheel_carries_the_licence_and_the_metadata(installed):
    """The MIT licence text in the wheel's .dist-info, and pyproject.toml's metadata in METADATA:
    the licence expression, the classifiers, the keywords, the URLs and the extras."""
    wheel = zipfile.ZipFile(installed["wheel"])
    licences = [n for n in wheel.namelist() if n.endswith(".dist-info/licenses/LICENSE")]
    assert len(licences) == 1
    assert wheel.read(licences[0]) == (ROOT / "LICENSE").read_bytes()
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    meta = wheel.read(next(n for n in wheel.namelist() if n.endswith(".dist-info/METADATA"))).decode()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "License-Expression: MIT" in meta.splitlines()
    for c in project["classifiers"]:
        assert f"Classifier: {c}" in meta.splitlines()
    assert f"Keywords: {','.join(project['keywords'])}" in meta.splitlines()
    for label, url in project["urls"].items():
        assert f"Project-URL: {label}, {url}" in meta.splitlines()
    for extra in project["optional-dependencies"]:
        assert f"Provides-Extra: {extra}" in meta.splitlines()


def test_installed_package_is_the_wheel_not_the_checkout(installed):
    out = run([installed["py"], "-c", "import explorer, kernels; print(explorer.__file__); print(kernels.__file__)"],
              cwd=installed["cwd"], env=installed["env"]).stdout.split()
    venv = str(installed["bin"].parent)
    assert all(p.startswith(venv) for p in out), out


def test_dlac_version(installed):
    from explorer import __version__
    res = run([installed["bin"] / "dlac", "--version"], cwd=installed["cwd"], env=installed["env"])
    assert res.stdout.strip() == f"dlac-explorer {__version__}"


def test_solve_builtin_scene_by_name(installed):
    res = run([installed["bin"] / "dlac", "solve", "--scene", "figure11", "--json"],
              cwd=installed["cwd"], env=installed["env"])
    doc = json.loads(res.stdout)
    assert [len(f["solutions"]) for f in doc] == [7, 3, 2]           # Fig. 11 (README)
    assert all(f["choice"] == 0 for f in doc)
    assert res.stderr == ""


def test_render_builtin_scene_by_name(installed):
    out = installed["cwd"] / "fig11.png"
    res = run([installed["bin"] / "dlac", "render", "figure11", "-o", str(out), "--size", "400x250"],
              cwd=installed["cwd"], env=installed["env"])
    from PIL import Image
    with Image.open(out) as im:
        assert im.size == (400, 250)
    assert res.stderr == ""


def test_opencl_sources_found_in_the_wheel(installed):
    from support import usable_backends
    cl = [b for b in usable_backends() if b.startswith("opencl")]
    if not cl:
        pytest.skip("no OpenCL device here")
    res = run([installed["bin"] / "dlac", "solve", "--scene", "figure11", "--json", "--backend", cl[0]],
              cwd=installed["cwd"], env=installed["env"])
    assert [len(f["solutions"]) for f in json.loads(res.stdout)] == [7, 3, 2]


def test_notebook_api_units_and_commit_from_the_wheel(installed):
    """explorer.notebook.sweep from the wheel, an SVG export in mm, and the build's commit in the
    Parquet metadata (setup.py recorded it: the wheel has no checkout to ask)."""
    code = ("import numpy as np; from explorer.notebook import sweep; "
            "t = sweep(np.radians([30, 60])[:, None], np.radians([-30, 15]), -2/3, 24, backend='numpy'); "
            "print(t.num_rows, t.filter(t['chosen']).num_rows)")
    rows, chosen = map(int, run([installed["py"], "-c", code], cwd=installed["cwd"], env=installed["env"]).stdout.split())
    assert rows >= chosen == 4
    svg = installed["cwd"] / "fig11.svg"
    run([installed["bin"] / "dlac", "export", "figure11", "-o", str(svg)], cwd=installed["cwd"], env=installed["env"])
    import xml.etree.ElementTree as ET
    assert ET.parse(svg).getroot().get("width").endswith("mm")
    out = installed["cwd"] / "s.parquet"
    run([installed["bin"] / "dlac", "sweep", "figure11", "-o", str(out), "--backend", "numpy", "--quiet"],
        cwd=installed["cwd"], env=installed["env"])
    from explorer.io.parquet import read_metadata
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    commit = read_metadata(out)["dlac.git_commit"]
    assert commit.startswith(head) if head else commit, commit
