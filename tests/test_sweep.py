"""Sweep tables on every backend: agreement with the numpy reference, with solve(), chunking
invariance, Parquet round trip with metadata, bounded chunk plans."""
from __future__ import annotations

import datetime
import io
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from explorer.io.progress import Progress
from explorer.io.scene import load_scene
from explorer.pipeline.solve import solve_problems
from explorer.pipeline.sweep import FAMILY_SCHEMA, Limits, plan_chunks, sweep, sweep_chunk, total_segments
from explorer.io.parquet import META_KEYS, candidates_path, read_metadata, write_sweep
from kernels import get_backend

from problems import random_problems

SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"

EXACT = ("problem", "name", "shape", "alpha", "N", "theta0", "theta1", "n", "status", "chosen")
FLOATS = ("delta", "z", "ratio", "beta", "q0", "kappa", "energy", "energy_direct")


def as_np(table, col):
    c = table.column(col)
    if pa.types.is_dictionary(c.type):
        c = c.cast(pa.string())
    return np.asarray(c.to_pylist(), dtype=object if pa.types.is_string(c.type) else None)


def assert_tables_agree(ref, got, rtol=1e-9):
    assert ref.num_rows == got.num_rows
    assert got.schema.equals(FAMILY_SCHEMA, check_metadata=False)
    for col in EXACT:
        assert as_np(ref, col).tolist() == as_np(got, col).tolist(), col
    for col in FLOATS:
        a = np.array(ref.column(col).to_pylist(), dtype=float)
        b = np.array(got.column(col).to_pylist(), dtype=float)
        assert np.array_equal(np.isnan(a), np.isnan(b)), col
        np.testing.assert_allclose(b[~np.isnan(a)], a[~np.isnan(a)], rtol=rtol, err_msg=col)
    for col, atol in (("residual_91", 1e-9), ("residual_80", 1e-12)):
        a = np.array(ref.column(col).to_pylist(), dtype=float)
        b = np.array(got.column(col).to_pylist(), dtype=float)
        np.testing.assert_allclose(b, a, atol=atol, rtol=0, err_msg=col)


@pytest.fixture(scope="module")
def scenes():
    return {name: load_scene(str(SCENE_DIR / f"{name}.toml")) for name in ("figure11", "figure8", "sweep_small")}


@pytest.fixture(scope="module")
def random_batch():
    return random_problems(1000)


_ref: dict = {}


def reference_table(key, problems):
    if key not in _ref:
        _ref[key] = sweep_chunk(problems, get_backend("numpy"))
    return _ref[key]


def test_figure11_table(backend, scenes):
    t = sweep_chunk(scenes["figure11"].problems, backend)
    ok = as_np(t, "status") == "ok"
    assert np.bincount(as_np(t, "problem")[ok].astype(int)).tolist() == [7, 3, 2]
    assert as_np(t, "chosen").sum() == 3
    assert_tables_agree(reference_table("fig11", scenes["figure11"].problems), t)


def test_random_batch_table(backend, random_batch):
    t = sweep_chunk(random_batch, backend)
    assert set(as_np(t, "shape")) == {"C", "S"} and t.num_rows > 1000
    assert_tables_agree(reference_table("random", random_batch), t)


@pytest.mark.parametrize("name", ["figure11", "figure8", "sweep_small"])
def test_table_agrees_with_solve(backend, scenes, name):
    """The sweep's rows are the families of solve_problems: members, statuses and choice."""
    problems = scenes[name].problems
    t = sweep_chunk(problems, backend, two_sided="auto")                 # the API's rows
    fams = solve_problems(problems, backend=backend)
    prob, status, chosen = as_np(t, "problem"), as_np(t, "status"), as_np(t, "chosen")
    energy = np.array(t.column("energy").to_pylist(), dtype=float)
    for i, fam in enumerate(fams):
        rows = np.nonzero(prob == i)[0]
        sols = [s for s in fam.solutions if s.status == "ok"]
        ok_rows = rows[status[rows] == "ok"]
        assert len(ok_rows) == len(sols), (name, i)
        np.testing.assert_allclose(energy[ok_rows], [s.energy for s in sols], rtol=1e-12)
        if fam.choice is None:
            assert not chosen[rows].any()
        else:
            assert energy[rows[chosen[rows]]][0] == pytest.approx(fam.chosen.energy, rel=1e-12)


def test_alpha_one_rows_are_the_log_spiral_families(backend):
    """alpha = 1 (a = 0) goes to explorer.theory.logspiral as in solve_problems, mixed with other alphas."""
    from explorer.model.problem import G1Problem
    import math
    problems = [G1Problem(0, 0, math.radians(60), 2, 0, math.radians(t1), alpha, 39)
                for t1 in (-30, 20, 45) for alpha in (1.0, -0.5)]
    t = sweep_chunk(problems, backend)
    fams = solve_problems(problems, backend=backend)
    prob, chosen = as_np(t, "problem"), as_np(t, "chosen")
    for i, fam in enumerate(fams):
        rows = np.nonzero(prob == i)[0]
        ok = [r for r in rows if as_np(t, "status")[r] == "ok"]
        assert len(ok) == sum(s.status == "ok" for s in fam.solutions)
        if problems[i].alpha == 1.0 and fam.shape == "S":
            assert all(t.column("delta")[int(r)].as_py() is None for r in rows)
            np.testing.assert_allclose([t.column("ratio")[r].as_py() for r in ok],
                                       [s.ratio for s in fam.solutions if s.status == "ok"], rtol=1e-12)
        if fam.choice is not None:
            r = rows[chosen[rows]][0]
            assert t.column("energy")[r].as_py() == pytest.approx(fam.chosen.energy, rel=1e-12)
    assert (as_np(t, "alpha") == 1.0).sum() > 0


def test_chunk_by_backend_name_and_ids(backend, scenes):
    """What a remote worker does: problems and a backend id in, the rows of those problems out."""
    problems = scenes["sweep_small"].problems
    whole = sweep_chunk(problems, backend)
    part = sweep_chunk(problems[10:30], backend.name, problem_ids=range(10, 30))
    rows = (as_np(whole, "problem") >= 10) & (as_np(whole, "problem") < 30)
    assert_tables_agree(whole.filter(pa.array(rows)), part, rtol=1e-12)


def test_chunked_equals_unchunked(backend, scenes):
    problems = scenes["sweep_small"].problems
    whole = sweep_chunk(problems, backend)
    tiny = Limits(chunk_segments=3000, chunk_candidates=50, slice_segments=400, slice_candidates=7)
    parts = list(sweep(problems, backend, limits=tiny))
    assert len(parts) > 5
    assert [rg.start for _, _, rg in parts] == sorted(rg.start for _, _, rg in parts)
    chunked = pa.concat_tables([f for f, _, _ in parts])
    assert_tables_agree(whole, chunked, rtol=1e-12)


def test_parquet_round_trip(backend, scenes, tmp_path):
    scene = scenes["sweep_small"]
    out = tmp_path / "fam.parquet"
    summary = write_sweep(scene.problems, backend, out, candidates=scene.candidates,
                          scene_path=str(SCENE_DIR / "sweep_small.toml"), scene_sha256=scene.sha256,
                          limits=Limits(chunk_segments=20000))
    assert summary["chunks"] > 1
    fam = pq.read_table(out)
    # chunks do not change a problem's rows: to the last bit, but for q0 of C rows on OpenCL CPU
    # drivers, whose (71) sum comes from the last pass of the vector of curves it shared (1 ulp)
    assert_tables_agree(sweep_chunk(scene.problems, backend), fam, rtol=4e-15)
    cands = pq.read_table(candidates_path(out))
    assert cands.num_rows == summary["candidate_rows"] > 0
    assert set(np.unique(as_np(cands, "delta").astype(float))) == set(scene.candidates["delta"])
    for path, table in ((out, "family"), (candidates_path(out), "candidates")):
        md = read_metadata(path)
        assert set(META_KEYS) <= set(md)
        assert md["dlac.table"] == table
        assert md["dlac.backend"] == backend.name and md["dlac.device"] == backend.device_name
        assert md["dlac.float"] == "float64" and md["dlac.scene_sha256"] == scene.sha256
        assert md["dlac.problems"] == str(len(scene.problems))
        assert datetime.datetime.fromisoformat(md["dlac.created"]).tzinfo is not None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fam.candidates.parquet", "fam.parquet"]


def test_float32_sweep_metadata_and_tolerance(backend32, scenes, tmp_path):
    scene = scenes["sweep_small"]
    out = tmp_path / "f32.parquet"
    write_sweep(scene.problems, backend32, out)
    assert read_metadata(out)["dlac.float"] == "float32"
    t, ref = pq.read_table(out), reference_table("small", scene.problems)
    assert as_np(t, "status").tolist() == as_np(ref, "status").tolist()
    assert as_np(t, "chosen").tolist() == as_np(ref, "chosen").tolist()
    e, e_ref = (np.array(x.column("energy").to_pylist(), dtype=float) for x in (t, ref))
    assert np.array_equal(np.isnan(e), np.isnan(e_ref))
    np.testing.assert_allclose(e[~np.isnan(e)], e_ref[~np.isnan(e)], rtol=1e-4)


def test_chunk_plan_bounds_a_billion_segments():
    """A sweep of 1e9 candidate-segments is planned in chunks within every limit."""
    from explorer.model.problem import G1Problem
    import math
    pb = G1Problem(0, 0, math.radians(60), 1, 0, math.radians(20), -0.5, 300)
    problems = [pb] * 11112
    assert total_segments(problems) >= 1e9
    lim = Limits()
    chunks = plan_chunks(problems, lim, grid_size=61)
    assert sum(len(c) for c in chunks) == len(problems)
    for c in chunks:
        part = problems[c.start:c.stop]
        assert total_segments(part) <= lim.chunk_segments
        assert sum(p.N - 1 for p in part) <= lim.chunk_candidates
        assert sum(p.N - 1 for p in part) * 61 <= lim.chunk_rows


def test_progress_bar_is_tqdm_on_a_terminal_only():
    s = io.StringIO()
    bar = Progress(100, stream=s, delay=0.0, force=True)        # force: as on a terminal
    for done in (10, 50, 100):
        bar.update(done)
    bar.close()
    out = s.getvalue()
    assert "sweep 100.0%" in out and "100/100" in out
    for kw in ({"delay": 3600.0, "force": True}, {"delay": 0.0}, {"delay": 0.0, "enabled": False, "force": True}):
        quiet = io.StringIO()                                  # too soon / not a terminal / --quiet
        bar = Progress(100, stream=quiet, **kw)
        bar.update(100)
        bar.close()
        assert quiet.getvalue() == "", kw


def test_distributed_chunk_runs_the_sweep(scenes, tmp_path):
    """explorer.io.distributed.run_chunk (one Dask task) on sweep_tables: part files with the rows."""
    from explorer.io.distributed import make_plan, run_chunk
    problems = scenes["sweep_small"].problems
    plan = make_plan(problems, target_segments=20000)
    assert len(plan.chunks) > 1
    c = plan.chunks[1]
    res = run_chunk(problems[c.start:c.stop], c, str(tmp_path), "numpy", {"dlac.scene_sha256": "x"},
                    {"candidates": {"delta": [0.5, 2.0], "n": "lemma"}})
    part = pq.read_table(tmp_path / "family" / "part-000001.parquet")
    whole = reference_table("small", problems)
    rows = (as_np(whole, "problem") >= c.start) & (as_np(whole, "problem") < c.stop)
    assert_tables_agree(whole.filter(pa.array(rows)), part, rtol=1e-12)
    assert res["rows"]["family"] == part.num_rows
    md = read_metadata(tmp_path / "family" / "part-000001.parquet")
    assert md["dlac.backend"] == "numpy" and md["dlac.scene_sha256"] == "x"
    assert pq.read_table(tmp_path / "candidates" / "part-000001.parquet").num_rows == res["rows"]["candidates"] > 0


def test_every_problem_has_a_row(backend):
    """A problem without a feasible member has one row saying why (status, reason), its root
    columns empty; a sweep solves the others when one problem is the straight segment."""
    import math
    from explorer.model.problem import G1Problem
    problems = [G1Problem(0, 0, math.radians(60), 1, 0, math.radians(30), -0.5, 39),    # S, members
                G1Problem(0, 0, math.radians(60), 1, 0, math.radians(60), 0.5, 39),     # S, kappa = 0 (alpha = 0.5: no two-sided member)
                G1Problem(0, 0, 0.0, 1, 0, 0.0, -0.5, 39),                              # straight
                G1Problem(0, 0, math.radians(60), 1, 0, math.radians(-30), -0.5, 30),   # C, members
                G1Problem(0, 0, math.radians(60), 1, 0, math.radians(30), 0.5, 3)]      # S, n = 2, no root (likewise)
    t = sweep_chunk(problems, backend)
    prob, status, reason = as_np(t, "problem"), as_np(t, "status"), t.column("reason").to_pylist()
    assert set(prob.tolist()) == {0, 1, 2, 3, 4}
    for i in range(5):
        rows = np.flatnonzero(prob == i)
        has_ok = (status[rows] == "ok").any()
        assert [reason[r] is not None for r in rows].count(True) == (0 if has_ok else 1)
    lost = {int(prob[r]): (status[r], reason[r]) for r in range(t.num_rows) if reason[r] is not None}
    assert lost[1][0] == "no_candidate" and "(85)" in lost[1][1]
    assert lost[2][0] == "straight_segment" and "chord" in lost[2][1]
    assert lost[4][0] == "no_root" and "(80)" in lost[4][1] and set(lost) == {1, 2, 4}
    for col in ("n", "delta", "z", "energy", "q0"):
        assert all(t.column(col)[r].as_py() is None for r in range(t.num_rows) if reason[r] is not None)


def test_provenance_metadata(tmp_path):
    """The command line, the commit of a checkout, the driver and the library versions."""
    import json
    import subprocess
    import sys
    out = tmp_path / "p.parquet"
    r = subprocess.run([sys.executable, "-m", "explorer", "sweep", str(SCENE_DIR / "figure11.toml"), "--out", str(out),
                        "--backend", "numpy", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    md = read_metadata(out)
    assert md["dlac.command"] == f"dlac sweep {SCENE_DIR / 'figure11.toml'} --out {out} --backend numpy --quiet"
    assert md["dlac.driver"].startswith("numpy ")
    assert {"numpy", "pyarrow"} <= set(json.loads(md["dlac.libraries"]))
    assert len(md["dlac.git_commit"].split("+")[0]) in (0, 40)
