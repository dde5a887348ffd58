"""Distributed sweeps on a real Dask LocalCluster: same rows, resume, worker loss, bad scheduler."""
import os
import signal
import socket
import subprocess
import sys
import time

import pyarrow as pa
import pyarrow.dataset as ds
import pytest

pytest.importorskip("distributed")

from explorer.io.distributed import make_plan, read_dataset
from explorer.io.scene import load_scene
from explorer.pipeline.sweep import sweep_tables

# 112 S-shaped problems, N = 39, with the raw grid of 61 delta values: 1.05e7 candidate-segments
SCENE = """title = "distributed test"
[defaults]
alpha = "-2/3"
N = 39
theta0 = 60
[sweep]
theta1 = {{ start = 5, stop = 55, num = {num} }}
alpha = [-1.0, -0.5]
"""

KEY = ["problem", "n", "delta"]


def write_scene(tmp_path, num=56):
    f = tmp_path / "scene.toml"
    f.write_text(SCENE.format(num=num))
    return f


def dlac(*args, **kw):
    return subprocess.run([sys.executable, "-m", "explorer", *args], capture_output=True, text=True,
                          timeout=kw.pop("timeout", 600), **kw)


def rows(table: pa.Table, name: str):
    cols = [c for c in table.column_names]
    t = table.select(cols).to_pylist()
    return sorted(tuple(r[c] for c in cols) for r in t)


def single_process(scene_file, candidates=True):
    scene = load_scene(scene_file)
    out = sweep_tables(scene.problems, backend="numpy",
                       candidates=scene.candidates if candidates else None)
    return scene, out


def test_local_cluster_same_rows_as_single_process(tmp_path):
    scene_file = write_scene(tmp_path)
    scene, ref = single_process(scene_file)
    plan = make_plan(scene.problems, 2e6, len(scene.candidates["delta"]))
    assert plan.segments >= 1e7 and len(plan.chunks) >= 4
    out = tmp_path / "out"
    r = dlac("sweep", str(scene_file), "--out", str(out), "--distributed", "--workers", "2",
             "--backend", "numpy", "--candidates", "--chunk-segments", "2e6", "--quiet")
    assert r.returncode == 0, r.stderr
    for name in ("family", "candidates"):
        got = read_dataset(out, name)
        assert got.num_rows == ref[name].num_rows
        assert rows(got, name) == rows(ref[name].select(got.column_names), name)
        # provenance metadata on every part, readable as one dataset
        md = ds.dataset(out / name, format="parquet").schema.metadata
        assert md[b"dlac.scene_sha256"].decode() == scene.sha256
        assert md[b"dlac.backend"] == b"numpy"
    dd = pytest.importorskip("dask.dataframe")
    assert len(dd.read_parquet(str(out / "family"))) == ref["family"].num_rows


def test_terminated_then_resumed_gives_exactly_the_same_rows(tmp_path):
    scene_file = write_scene(tmp_path, num=24)
    scene, ref = single_process(scene_file, candidates=False)
    out = tmp_path / "out"
    args = [sys.executable, "-m", "explorer", "sweep", str(scene_file), "--out", str(out), "--distributed",
            "--workers", "1", "--backend", "numpy", "--chunk-segments", "3e3", "--quiet"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    parts = out / "family"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list(parts.glob("part-*.parquet"))) < 3:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)                  # the driver and its cluster die mid-run
    proc.wait()
    done_before = len(list(parts.glob("part-*.parquet")))
    plan = make_plan(scene.problems, 3e3)
    assert 3 <= done_before < len(plan.chunks)
    r = subprocess.run(args[:-1], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    # every part on disk at the kill is complete (written atomically) and adopted: exactly those
    # chunks are skipped, the others run
    assert f" in {len(plan.chunks)} chunks ({done_before} resumed)" in r.stdout, r.stdout
    got = read_dataset(out, "family")
    assert got.num_rows == ref["family"].num_rows                              # none doubled
    assert rows(got, "family") == rows(ref["family"].select(got.column_names), "family")  # none lost
    assert len(list(parts.glob("part-*.parquet"))) == len(plan.chunks)


def test_worker_killed_mid_task_loses_no_row(tmp_path):
    scene_file = write_scene(tmp_path, num=12)
    scene, ref = single_process(scene_file, candidates=False)
    out = tmp_path / "out"
    # explorer.io.distributed.CHUNK_FAULT, the testing hook, set in the `dlac` process: a function of
    # its __main__, which Dask pickles by value into the task
    code = ("import os, sys; from pathlib import Path; import explorer.io.distributed as D\n"
            "def kill_chunk_1(chunk, out_dir):\n"
            "    marker = Path(out_dir) / f'.killed-{chunk.index}'\n"
            "    if chunk.index == 1 and not marker.exists():\n"
            "        marker.touch()\n"
            "        os._exit(17)                            # the worker dies mid-task, once\n"
            "D.CHUNK_FAULT = kill_chunk_1\n"
            "from explorer.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    r = subprocess.run([sys.executable, "-c", code, "sweep", str(scene_file), "--out", str(out), "--distributed",
                        "--workers", "2", "--backend", "numpy", "--chunk-segments", "3e3", "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (out / ".killed-1").exists()                 # the worker really died in chunk 1
    got = read_dataset(out, "family")
    assert rows(got, "family") == rows(ref["family"].select(got.column_names), "family")


def test_scheduler_that_does_not_answer_is_one_line_error_in_bounded_time(tmp_path):
    scene_file = write_scene(tmp_path, num=2)
    with socket.socket() as s:                           # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    r = dlac("sweep", str(scene_file), "--out", str(tmp_path / "o"), "--distributed",
             "--scheduler", f"tcp://127.0.0.1:{port}", "--timeout", "3", timeout=60)
    assert time.monotonic() - t0 < 30
    assert r.returncode == 2
    line = r.stderr.strip()
    assert "\n" not in line and line.startswith("dlac: error: no Dask scheduler answers"), r.stderr


def test_plan_prints_without_running(tmp_path):
    scene_file = write_scene(tmp_path)
    r = dlac("sweep", str(scene_file), "--out", str(tmp_path / "o"), "--plan", "--candidates",
             "--chunk-segments", "2e6")
    assert r.returncode == 0, r.stderr
    assert "chunks" in r.stdout and "candidate-segments" in r.stdout and "estimated peak" in r.stdout
    scene = load_scene(scene_file)
    assert f" {len(scene.problems)} problems, " in r.stdout, r.stdout      # the problem count is in the plan
    assert "MiB for its chunks" in r.stdout or "KiB for its chunks" in r.stdout
    assert not (tmp_path / "o").exists()


def test_rerun_of_a_finished_sweep_does_nothing_and_other_scene_is_refused(tmp_path):
    scene_file = write_scene(tmp_path, num=3)
    out = tmp_path / "out"
    base = ["sweep", str(scene_file), "--out", str(out), "--distributed", "--workers", "1",
            "--backend", "numpy", "--chunk-segments", "3e3"]
    assert dlac(*base, "--quiet").returncode == 0
    mtimes = {p: p.stat().st_mtime_ns for p in (out / "family").iterdir()}
    r = dlac(*base)
    assert r.returncode == 0 and "resumed" in r.stdout
    assert {p: p.stat().st_mtime_ns for p in (out / "family").iterdir()} == mtimes
    other = write_scene(tmp_path / ".." / tmp_path.name, num=4)
    r = dlac("sweep", str(other), "--out", str(out), "--distributed", "--backend", "numpy")
    assert r.returncode == 2 and "another scene or plan" in r.stderr
