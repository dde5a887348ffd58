"""Bitwise reproducibility (issue 28, item 4): a problem's rows are the same bits whatever its
chunk, the kernel calls' batch size and the run's resume history, on every backend.

One mixed sweep (S, C and alpha = 1 problems) is written four times per backend: in one chunk,
in a few chunks, in many small chunks with small kernel slices, and by the CLI killed after its
first durable part (explorer.io.parquet.after_part, the testing hook) and resumed in a new process.  The Parquet
tables are compared column by column on their raw bits (floats viewed as int64, so NaN, -0.0
and a 1-ulp change all count) and their null masks.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from explorer.io.parquet import write_sweep
from explorer.io.scene import load_scene
from explorer.pipeline.limits import Limits
from kernels import backend_problem, get_backend
from kernels.errors import BackendError
from support import killed_after_parts

# theta1 on both sides of the chord: S- and C-shaped problems; alpha = 1: the log spiral rows;
# alpha near 1 on either side and the design range of LACs
SCENE = """title = "bitwise: mixed S, C and alpha = 1 problems"
[sweep]
theta0 = { start = 4, stop = 86, num = {n0} }
theta1 = { start = -86, stop = 86, num = {n1} }
alpha = ["-1", "-1/2", "1/4", "0.995", "1", "1.0001", "3/2", "3"]
N = [20, 40]
"""
BACKENDS = ("numpy", "warp:cpu", "opencl:pocl:0", "opencl:pocl2:0", "opencl:nvidia:0", "warp:cuda:0")   # GPUs where present
# (chunk_segments, slice_candidates): one chunk; a few chunks; many chunks of small kernel calls
CHUNKINGS = ((1 << 25, None), (20_000, None), (4_000, 37))
# the numpy reference (slow on the alpha > 1 C problems' grids): half the angles, half the chunk sizes
SMALL = {"numpy": ((4, 6), ((1 << 25, None), (10_000, None), (2_000, 37)))}


def _backend(name):
    try:
        be = get_backend(name)
    except BackendError as e:
        pytest.skip(f"{name} not available: {e}")
    if (problem := backend_problem(name)) is not None:
        pytest.skip(f"{name}: its device builds no program here ({problem})")
    return be


def _columns(table: pa.Table) -> dict:
    """Per column: (null mask, raw values of the valid rows) as numpy; floats as their int64 bits,
    dictionaries and strings as their decoded values."""
    out = {}
    for name in table.column_names:
        col = table.column(name).combine_chunks()
        null = np.asarray(col.is_null().to_numpy(zero_copy_only=False), bool)
        if pa.types.is_dictionary(col.type):
            col = col.dictionary_decode()
        if pa.types.is_floating(col.type):
            v = col.fill_null(0.0).to_numpy(zero_copy_only=False).astype(np.float64).view(np.int64)
        elif pa.types.is_integer(col.type):
            v = col.fill_null(0).to_numpy(zero_copy_only=False)
        elif pa.types.is_boolean(col.type):
            v = col.fill_null(False).to_numpy(zero_copy_only=False)
        else:
            v = np.array(col.to_pylist(), object)
        out[name] = (null, np.where(null, 0, v) if v.dtype != object else v)
    return out


def _differences(a: pa.Table, b: pa.Table) -> dict:
    """Column -> rows whose bits (or null-ness) differ; empty: bitwise equal."""
    assert a.num_rows == b.num_rows and a.column_names == b.column_names
    ca, cb = _columns(a), _columns(b)
    diff = {}
    for name in ca:
        (na, va), (nb, vb) = ca[name], cb[name]
        rows = np.flatnonzero((na != nb) | (va != vb))
        if len(rows):
            diff[name] = rows[:10].tolist()
    return diff


def _cli(*args, killed_after: int | None = None):
    """`dlac ARGS` in a new process of this checkout; killed_after: the process dies (exit 17)
    after its resumable sweep's n-th durable part (support.killed_after_parts)."""
    root = str(Path(__file__).resolve().parents[1])           # this checkout's explorer and kernels
    cmd = killed_after_parts(killed_after) if killed_after else [sys.executable, "-m", "explorer"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=600,
                          cwd=root, env={**os.environ, "PYTHONPATH": os.pathsep.join(
                              [root] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))})


@pytest.mark.parametrize("name", BACKENDS)
def test_sweep_rows_are_the_same_bits_under_any_chunking_and_a_resume(name, tmp_path):
    be = _backend(name)
    scene_path = tmp_path / "mixed.toml"
    (n0, n1), chunkings = SMALL.get(name, ((6, 8), CHUNKINGS))
    scene_path.write_text(SCENE.replace("{n0}", str(n0)).replace("{n1}", str(n1)))
    problems = load_scene(scene_path).problems
    frames = problems.frames()
    spiral = problems.a == 0.0
    assert np.any(frames.is_s & ~spiral) and np.any(~frames.is_s & ~spiral) and np.any(spiral & frames.is_s) \
        and np.any(spiral & ~frames.is_s)                        # every kind of problem is in the sweep
    tables = []
    for k, (segments, slice_candidates) in enumerate(chunkings):
        out = tmp_path / f"chunked-{k}.parquet"
        summary = write_sweep(problems, be, out, limits=Limits(chunk_segments=segments,
                                                               slice_candidates=slice_candidates))
        tables.append((f"{summary['chunks']} chunks", pq.read_table(out)))
    counts = [int(t.split()[0]) for t, _ in tables]
    assert counts[0] == 1 and 1 < counts[1] < counts[2]          # three different chunkings
    # a resumed CLI run: killed after its first durable part, then continued in a new process
    out = tmp_path / "resumed.parquet"
    args = ("sweep", str(scene_path), "-o", str(out), "--backend", name, "--quiet", "--resume", "--chunk-segments",
            str(chunkings[1][0]))
    killed = _cli(*args, killed_after=1)
    assert killed.returncode == 17 and not out.exists(), killed.stderr
    resumed = _cli(*args)
    assert resumed.returncode == 0, resumed.stderr
    tables.append(("killed and resumed", pq.read_table(out)))
    ref_name, ref_table = tables[0]
    assert ref_table.num_rows > len(problems)
    for label, table in tables[1:]:
        assert _differences(ref_table, table) == {}, f"{name}: {label} vs {ref_name}"


def test_the_comparison_sees_one_ulp_and_a_nan_sign(tmp_path):
    """The check above can fail: one ulp in one float, or NaN against a null, is a difference."""
    t = pa.table({"x": pa.array([1.0, float("nan"), 2.0]), "s": pa.array(["a", "b", None]),
                  "b": pa.array([True, None, False])})
    assert _differences(t, t) == {}
    one_ulp = pa.table({"x": pa.array([1.0, float("nan"), np.nextafter(2.0, 3.0)]), "s": t.column("s"),
                        "b": t.column("b")})
    assert _differences(t, one_ulp) == {"x": [2]}
    null = pa.table({"x": pa.array([1.0, None, 2.0]), "s": pa.array(["a", "b", "c"]), "b": t.column("b")})
    assert _differences(t, null) == {"x": [1], "s": [2]}
