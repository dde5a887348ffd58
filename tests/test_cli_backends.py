"""`dlac sweep`, `dlac backends`, `dlac solve --backend`: outputs, one-line errors (exit 2),
no partial files."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import explorer.io.parquet
from explorer.cli import main
from explorer.io.parquet import read_metadata
from kernels import BackendError, available_backends, get_backend
from kernels.errors import InputError

SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, err):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dlac: error: "), err
    return lines[0]


@pytest.mark.parametrize("name", ["nonsense", "warp:cuda:17", "opencl:nosuchplatform:0", "opencl:pocl:99", "warp:gpu"])
def test_bad_backend_is_one_line(capsys, tmp_path, name):
    out = tmp_path / "x.parquet"
    line = one_line_error(*run(capsys, "sweep", str(SCENE_DIR / "figure11.toml"), "--backend", name, "--out", str(out))[::2])
    assert "available: numpy" in line and name in line
    assert not out.exists() and list(tmp_path.iterdir()) == []
    line = one_line_error(*run(capsys, "solve", "--scene", str(SCENE_DIR / "figure11.toml"), "--backend", name)[::2])
    assert "available: numpy" in line


def test_get_backend_errors_name_the_available():
    with pytest.raises(BackendError, match="available: numpy"):
        get_backend("warp:cuda:17")
    with pytest.raises(BackendError):
        get_backend("numpy", float32=True)


def test_numpy_float32_is_one_line(capsys, tmp_path):
    line = one_line_error(*run(capsys, "sweep", str(SCENE_DIR / "figure11.toml"), "--backend", "numpy", "--float32",
                               "--out", str(tmp_path / "x.parquet"))[::2])
    assert "float64 only" in line


def test_missing_scene(capsys, tmp_path):
    out = tmp_path / "x.parquet"
    line = one_line_error(*run(capsys, "sweep", str(tmp_path / "nope.toml"), "--out", str(out))[::2])
    assert "nope.toml" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("where", ["missing_folder", "folder"])
def test_unwritable_out(capsys, tmp_path, where):
    out = tmp_path / "no" / "x.parquet" if where == "missing_folder" else tmp_path
    line = one_line_error(*run(capsys, "sweep", str(SCENE_DIR / "figure11.toml"), "--backend", "numpy", "--out", str(out))[::2])
    assert "cannot write" in line
    assert list(tmp_path.iterdir()) == []


def test_failure_mid_sweep_leaves_nothing(tmp_path, monkeypatch):
    """An error after the first chunk was written: no family file, no candidates file, no temp."""
    from explorer.io.scene import load_scene
    from explorer.pipeline.sweep import Limits
    real, seen = explorer.io.parquet.sweep, []

    def failing(*a, **k):
        for i, item in enumerate(real(*a, **k)):
            if i == 1:
                seen.extend(p.name for p in tmp_path.iterdir())        # the first chunk is on disk
                raise InputError("simulated failure")
            yield item

    monkeypatch.setattr(explorer.io.parquet, "sweep", failing)
    out = tmp_path / "x.parquet"
    with pytest.raises(InputError):        # the error itself, not a wrapper
        explorer.io.parquet.write_sweep(load_scene(str(SCENE_DIR / "sweep_small.toml")).problems, get_backend("numpy"), out,
                                       candidates={"delta": [1.0], "n": "all"}, limits=Limits(chunk_segments=5000))
    assert len(seen) == 2 and all(name.endswith(".parquet.tmp") for name in seen)
    assert list(tmp_path.iterdir()) == []


def test_sweep_cli_writes_and_reports(capsys, tmp_path, backend):
    out = tmp_path / "fam.parquet"
    code, stdout, err = run(capsys, "sweep", str(SCENE_DIR / "figure11.toml"), "--backend", backend.name,
                            "--out", str(out), "--candidates")
    # stderr: nothing but the progress bar, which a run longer than a second draws (a first
    # call that compiles the kernels)
    assert code == 0 and all(line.startswith("sweep ") and "%" in line for line in err.splitlines())
    assert stdout.startswith(f"wrote {out}: 12 rows (12 ok), 3 problems, 3 with a chosen dLAC")
    assert read_metadata(out)["dlac.backend"] == backend.name
    assert pq.read_table(tmp_path / "fam.candidates.parquet").num_rows > 0


def test_sweep_quiet_and_auto(capsys, tmp_path):
    out = tmp_path / "fam.parquet"
    code, stdout, err = run(capsys, "sweep", str(SCENE_DIR / "figure11.toml"), "--out", str(out))
    assert code == 0
    picked = read_metadata(out)["dlac.backend"]
    assert picked in available_backends()
    said = [line for line in err.splitlines() if not line.startswith("sweep ")]    # less the progress bar
    assert said == [f"dlac: backend auto -> {picked} ({get_backend(picked).device_name})"]
    code, stdout, err = run(capsys, "sweep", str(SCENE_DIR / "figure11.toml"), "--out", str(out), "--quiet")
    assert code == 0 and stdout == "" and err == ""


def test_backends_lists_everything(capsys):
    code, out, err = run(capsys, "backends")
    assert code == 0
    for name in available_backends():
        assert name in out
    assert "auto (CUDA > OpenCL GPU > OpenCL CPU > warp:cpu > numpy)" in out
    code, out, err = run(capsys, "backends", "--json")
    doc = json.loads(out)
    assert [b["name"] for b in doc["backends"]] == available_backends()
    assert doc["auto"] in available_backends() and doc["auto_small_batches"] in available_backends()
    assert all(isinstance(b["fp64"], bool) for b in doc["backends"])


def fake_machine(monkeypatch, *infos):
    """kernels.registry seeing these OpenCL devices and no CUDA driver (no backend made)."""
    import kernels.registry as reg
    monkeypatch.setattr(reg, "_probes", {"cuda": False, "opencl": list(infos), "warp": []})
    return reg


def test_auto_for_small_batches_takes_the_hosts_opencl_cpu_device(monkeypatch):
    """A GPU host with PoCL on its cores: sweeps and maps (large batches) go to the GPU, the
    spline search and the viewer's one problem (small batches in sequence, each a launch and a
    copy) to the CPU device; a float32-only device is no float64 choice."""
    from kernels import BackendInfo
    gpu = BackendInfo("opencl:nvidia:0", "GPU", "gpu", True, "opencl")
    cpu = BackendInfo("opencl:pocl:0", "CPU", "cpu", True, "opencl")
    reg = fake_machine(monkeypatch, gpu, cpu)
    assert reg.auto_choice() == "opencl:nvidia:0" and reg.auto_choice(batches="small") == "opencl:pocl:0"
    reg = fake_machine(monkeypatch, gpu, BackendInfo("opencl:pocl:0", "CPU", "cpu", False, "opencl"))
    assert reg.auto_choice(batches="small") == "opencl:nvidia:0"
    assert reg.auto_choice(True, batches="small") == "opencl:pocl:0"
    reg = fake_machine(monkeypatch, gpu)                      # no CPU device: the GPU for both
    assert reg.auto_choice(batches="small") == reg.auto_choice() == "opencl:nvidia:0"
    with pytest.raises(BackendError, match="batches must be one of large, small"):
        reg.auto_choice(batches="tiny")


def test_the_spline_paths_ask_auto_for_small_batches(monkeypatch, capsys, tmp_path):
    """`dlac spline --backend auto`, explorer.splines.solve("auto") and the viewer's race use the
    small-batch choice (here faked as numpy beside a GPU-first large choice that would fail)."""
    import kernels.registry as reg
    from explorer import splines
    from explorer.viewer.solver import race_candidates
    asked = []
    real = reg.auto_choice

    def choice(float32=False, batches="large"):
        asked.append(batches)
        return "numpy" if batches == "small" else "opencl:nonesuch:0"
    monkeypatch.setattr(reg, "auto_choice", choice)
    spec = splines.SplineSpec.make(np.array([[0, 0], [1, 0.5], [2, 0.2]]), alpha=-1.0, N=8)
    assert splines.solve(spec, "auto", splines.SearchOptions(search="direct")).backend == "numpy"
    scene = tmp_path / "row.toml"
    scene.write_text('title = "a row"\n[[spline]]\npoints = [[0, 0], [1, 0.5], [2, 0.2]]\nalpha = -1\nN = 8\n')
    code, out, err = run(capsys, "spline", str(scene), "--backend", "auto", "--search", "direct")
    assert code == 0 and "dlac: backend auto -> numpy" in err, err
    monkeypatch.setattr(reg, "auto_choice", real)
    import explorer.viewer.solver as vs
    monkeypatch.setattr(vs, "auto_choice", choice)
    assert race_candidates()[:2] == ["opencl:nonesuch:0", "numpy"]
    assert asked.count("small") >= 3


def test_solve_on_the_kernels(capsys, backend):
    code, out, err = run(capsys, "solve", "--scene", str(SCENE_DIR / "figure11.toml"), "--json", "--backend", backend.name)
    assert code == 0
    code, ref, err = run(capsys, "solve", "--scene", str(SCENE_DIR / "figure11.toml"), "--json", "--backend", "numpy")
    got, want = json.loads(out), json.loads(ref)
    assert [len(f["solutions"]) for f in got] == [len(f["solutions"]) for f in want] == [7, 3, 2]
    for fg, fw in zip(got, want):
        assert fg["choice"] == fw["choice"]
        for sg, sw in zip(fg["solutions"], fw["solutions"]):
            assert sg["n"] == sw["n"] and sg["status"] == sw["status"]
            np.testing.assert_allclose([sg["delta"], sg["z"], sg["energy"]], [sw["delta"], sw["z"], sw["energy"]],
                                       rtol=1e-9)
            np.testing.assert_allclose(sg["vertices"], sw["vertices"], rtol=1e-9, atol=1e-12)


def test_numpy_solve_imports_no_device_library():
    import subprocess
    import sys
    code = ("import sys; from explorer.cli import main; "
            "rc = main(['solve', '--alpha', '-2/3', '--N', '39', '--theta0', '60', '--theta1', '30']); "
            "assert rc == 0; assert 'warp' not in sys.modules and 'pyopencl' not in sys.modules, 'imported'")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_short_ids_resolve_to_full_ids():
    names = available_backends()
    opencl = [n for n in names if n.startswith("opencl:")]
    if not opencl:
        pytest.skip("no OpenCL device here")
    platform = opencl[0].split(":")[1]
    assert get_backend(f"opencl:{platform}").name == f"opencl:{platform}:0"
    assert get_backend("opencl").name in opencl
    if "warp:cpu" in names:
        assert get_backend("warp").name == "warp:cpu"
    assert get_backend("auto").name in names


def test_candidates_table_in_scene(tmp_path):
    from explorer.io.scene import DEFAULT_CANDIDATES, parse_scene
    base = {"defaults": {"alpha": -0.5, "N": 10, "theta0": 30, "theta1": 20}}
    assert parse_scene(base).candidates == DEFAULT_CANDIDATES
    sc = parse_scene({**base, "candidates": {"delta": {"start": 0.01, "stop": 100, "num": 5}, "n": "lemma"}})
    np.testing.assert_allclose(sc.candidates["delta"], [0.01, 0.1, 1, 10, 100])
    assert sc.candidates["n"] == "lemma"
    for bad, msg in (({"delta": [0.0, 1.0]}, "> 0"), ({"n": "some"}, "'n'"), ({"grid": 3}, "unknown candidates key"),
                     ({"delta": {"start": -1, "stop": 1, "num": 3}}, "> 0")):
        with pytest.raises(InputError, match=msg):
            parse_scene({**base, "candidates": bad})


def test_opencl_device_without_fp64_is_refused_clearly():
    pytest.importorskip("pyopencl")
    from kernels.opencl.backend import OpenCLBackend

    class NoDouble:
        name = "Tiny GPU"
        extensions = "cl_khr_global_int32_base_atomics cl_khr_byte_addressable_store"

    with pytest.raises(BackendError, match=r"opencl:tiny:0 \(Tiny GPU\) does not support float64 \(no cl_khr_fp64\)"):
        OpenCLBackend("opencl:tiny:0", NoDouble())


def test_pocl_workers_pinned_only_where_every_cpu_is_allowed():
    """pin_pocl_workers sets POCL_AFFINITY=1 where this process may run on every CPU 0..n-1,
    never where a cpuset leaves one out (PoCL would pin worker i to CPU i, which it may not
    use), never under a limit on PoCL's threads, and never over the environment's own value."""
    from kernels.opencl.backend import pin_pocl_workers
    env = {}
    assert pin_pocl_workers(env, allowed={0, 1}, cpus=2) and env == {"POCL_AFFINITY": "1"}
    env = {}
    assert not pin_pocl_workers(env, allowed={2, 3}, cpus=4) and env == {}
    assert not pin_pocl_workers(env, allowed={0}, cpus=2) and env == {}
    env = {"POCL_AFFINITY": "0"}
    assert not pin_pocl_workers(env, allowed={0, 1}, cpus=2) and env == {"POCL_AFFINITY": "0"}
    env = {"POCL_MAX_PTHREAD_COUNT": "1"}                    # one worker a process: all on CPU 0
    assert not pin_pocl_workers(env, allowed={0, 1}, cpus=2) and env == {"POCL_MAX_PTHREAD_COUNT": "1"}
