"""Sweeps: many G1 problems -> the family of every problem as pyarrow Tables, in bounded chunks.

    sweep_chunk(problems, backend, *, problem_ids=None, all_n=False, limits=Limits(),
                progress=None, float32=False) -> Table
    candidates_chunk(problems, backend, delta, *, problem_ids=None, n="all", limits=Limits()) -> Table
    plan_chunks(problems, limits=Limits(), grid_size=None) -> list[range]
    sweep(problems, backend, ...) -> iterator of (family Table, candidates Table | None, chunk range)
    sweep_tables(problems, *, backend="auto", problem_offset=0, all_n=False, candidates=None,
                 float32=False, ...) -> {"family": Table, "candidates": Table | None}

`sweep_chunk` is the unit of work: whole problems in, one Table out, with the minimum-energy
choice made per problem by the backend's s_choose.  Inside, the S candidates (problem, n) go
to the backend's fused s_solve (C problems to c_bracket_roots, c_refine_roots, c_evaluate) in
slices of at most `Limits.slice_segments` candidate-segments (a candidate of N
contributes N + 1 segments, the terms of (79)/(80)), so its memory is bounded whatever the
problems.  C-shaped problems are solved per (N, alpha) group, as the bracketing grid of (72)
depends on the batch's span (reference.c_bracket_roots): a problem's rows are the same whatever
chunk it lands in.

Family table (FAMILY_SCHEMA): one row per root, S rows for every candidate n inside Lemma 7.1
(all n with all_n), C rows for every root of (72); `status` names why a row is not feasible,
`chosen` marks the minimum-energy ok row of each problem.  Angles in radians, world frame as
in the scene; z and q0 in world lengths (the kernels solve on the unit chord, the rows are
scaled by l = |end - start|); near alpha = 1 z lies outside the float range (inf or 0) while q0
stays exact, and a root with a segment below sshape.MIN_SEGMENT of the chord is non_finite, as
in solve().  alpha = 1 rows come from explorer.logspiral (q_k geometric):
delta is null there and `ratio` = q_{k+1}/q_k right of the inflection edge (S) holds instead.
Candidates table (CANDIDATE_SCHEMA): the raw grid, S candidates x delta values evaluated by
s_evaluate: residual of (80) (scaled, see kernels.reference), z from (79), energy (89), status.
"""
from __future__ import annotations

import datetime
from dataclasses import dataclass
from typing import Iterator

import numpy as np
import pyarrow as pa

from kernels import get_backend
from kernels import reference as ref
from kernels.reference import STATUS, STATUS_NAMES

from . import cshape, sshape
from .problem import G1Problem

STATUS_TYPE = pa.dictionary(pa.int8(), pa.string())
SHAPE_TYPE = pa.dictionary(pa.int8(), pa.string())

FAMILY_SCHEMA = pa.schema([
    ("problem", pa.int64()), ("name", pa.string()), ("shape", SHAPE_TYPE),
    ("alpha", pa.float64()), ("N", pa.int32()), ("theta0", pa.float64()), ("theta1", pa.float64()),
    ("x0", pa.float64()), ("y0", pa.float64()), ("x1", pa.float64()), ("y1", pa.float64()),
    ("n", pa.int32()), ("delta", pa.float64()), ("z", pa.float64()), ("ratio", pa.float64()),
    ("beta", pa.float64()),
    ("q0", pa.float64()), ("kappa", pa.float64()), ("energy", pa.float64()),
    ("energy_direct", pa.float64()), ("residual_91", pa.float64()), ("residual_80", pa.float64()),
    ("status", STATUS_TYPE), ("chosen", pa.bool_()),
])

CANDIDATE_SCHEMA = pa.schema([
    ("problem", pa.int64()), ("alpha", pa.float64()), ("N", pa.int32()), ("theta0", pa.float64()),
    ("theta1", pa.float64()), ("n", pa.int32()), ("kappa", pa.float64()), ("theta_i", pa.float64()),
    ("delta", pa.float64()), ("residual_80", pa.float64()), ("z", pa.float64()),
    ("energy", pa.float64()), ("status", STATUS_TYPE),
])


@dataclass(frozen=True)
class Limits:
    """Work per chunk (whole problems) and per kernel call (a slice of candidates).

    Host memory is bounded by the chunk limits (candidates and rows: about 100 bytes each) and,
    for the numpy backend, by the slice limits (its temporaries are (C, 384) and (C, N + 1)
    arrays); a device backend holds a slice's angle tables (16 bytes per segment) on the device.
    None: the backend's own slice_candidates / slice_segments (kernels.base.KernelBackend)."""
    chunk_segments: int = 1 << 25       # candidate-segments per chunk
    chunk_candidates: int = 1 << 18     # candidates per chunk
    chunk_rows: int = 1 << 21           # raw-grid rows per chunk (--candidates)
    slice_segments: int | None = None   # candidate-segments per kernel call (padded to max N)
    slice_candidates: int | None = None  # candidates per kernel call


def _segments(pb: G1Problem) -> int:
    return (pb.N - 1) * (pb.N + 1)


def plan_chunks(problems: list[G1Problem], limits: Limits = Limits(),
                grid_size: int | None = None) -> list[range]:
    """Consecutive ranges of whole problems within the limits (a problem too big alone is a chunk)."""
    out, start, seg, cand, rows = [], 0, 0, 0, 0
    for i, pb in enumerate(problems):
        s, c = _segments(pb), pb.N - 1
        r = c * grid_size if grid_size else 0
        if i > start and (seg + s > limits.chunk_segments or cand + c > limits.chunk_candidates
                          or rows + r > limits.chunk_rows):
            out.append(range(start, i))
            start, seg, cand, rows = i, 0, 0, 0
        seg, cand, rows = seg + s, cand + c, rows + r
    if start < len(problems):
        out.append(range(start, len(problems)))
    return out


def _slices(N: np.ndarray, max_segments: int, max_count: int) -> Iterator[slice]:
    """Consecutive slices with len <= max_count and len * max(N + 1) <= max_segments."""
    start, width = 0, 0
    for i, Ni in enumerate(N):
        w = max(width, int(Ni) + 1)
        if i > start and ((i + 1 - start) * w > max_segments or i - start >= max_count):
            yield slice(start, i)
            start, w = i, int(Ni) + 1
        width = w
    if start < len(N):
        yield slice(start, len(N))


def _slice_count(backend, limits: Limits) -> int:
    return limits.slice_candidates or getattr(backend, "slice_candidates", 1 << 14)


def _slice_segments(backend, limits: Limits) -> int:
    return limits.slice_segments or getattr(backend, "slice_segments", 1 << 22)


def _f64(v):
    return np.asarray(v, dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# S-shaped roots
# ---------------------------------------------------------------------------------------------

def _s_candidates(frames, problems, all_n: bool):
    cands = sshape.build_candidates(frames, problems)
    solvable = cands.status == STATUS["ok"]
    if all_n:
        solvable |= np.isin(cands.status, (STATUS["violates_83"], STATUS["violates_84"]))
    return cands.take(np.nonzero(solvable)[0])


def _s_rows(c, backend, limits: Limits, tick) -> dict:
    """Every root of (80) of the solvable S candidates c; `problem` indexes the S problems."""
    parts = []
    for sl in _slices(c.N, _slice_segments(backend, limits), _slice_count(backend, limits)):
        cs = c.take(np.arange(sl.start, sl.stop))
        count, delta, res, z, energy, status, e_dir, res91 = backend.s_solve(      # fused on the device
            cs.n, cs.N, cs.theta_i, cs.kappa, cs.p, cs.ell, cs.status)
        ci, ri = np.nonzero(np.isfinite(delta))
        d = _f64(delta[ci, ri])
        r = cs.take(ci)
        q0, qmin = sshape.unit_q0_and_min(d, r.n, r.N, r.theta_i, r.kappa, r.p, z[ci, ri])   # (78), k = 0
        st = status[ci, ri]
        st = np.where((st == STATUS["ok"]) & ~(qmin >= sshape.MIN_SEGMENT), STATUS["non_finite"], st)
        parts.append(dict(problem=r.problem, order=(sl.start + ci) * delta.shape[1] + ri, n=r.n, delta=d,
                          z=z[ci, ri], q0=q0, kappa=r.kappa, energy=energy[ci, ri], energy_direct=e_dir[ci, ri],
                          residual_91=res91[ci, ri], residual_80=res[ci, ri], status=st,
                          excess=ref.s_energy_excess(d, r.n, r.N)))
        tick(int(np.sum(cs.N + 1)))
    return _concat(parts)


# ---------------------------------------------------------------------------------------------
# C-shaped roots, per (N, alpha) group
# ---------------------------------------------------------------------------------------------

def _c_rows(frames, problems, backend, limits: Limits, tick) -> dict:
    N = np.array([pb.N for pb in problems], np.int64)
    a = np.array([pb.a for pb in problems])
    theta0 = np.array([fr.theta0 for fr in frames])
    ell = np.ones(len(frames))                          # the kernels work on the unit chord (_to_world)
    kappa = np.array([cshape.c_kappa(fr, pb.N) for fr, pb in zip(frames, problems)])
    parts = []
    groups: dict = {}
    for i, key in enumerate(zip(N.tolist(), a.tolist())):
        groups.setdefault(key, []).append(i)
    for idx in groups.values():
        idx = np.asarray(idx)
        for sl in _slices(N[idx], _slice_segments(backend, limits), _slice_count(backend, limits)):
            g = idx[sl]
            args = (N[g], theta0[g], kappa[g], a[g])
            lo, hi, _ = backend.c_bracket_roots(*args)
            s = backend.c_refine_roots(*args, lo, hi)
            bi, ri = np.nonzero(np.isfinite(s))
            b = g[bi]
            beta, q0, energy, e_dir, res91, status = backend.c_evaluate(
                s[bi, ri], ell[b], N[b], theta0[b], kappa[b], a[b])
            parts.append(dict(problem=b, order=ri, beta=beta, q0=q0, kappa=kappa[b], energy=energy,
                              energy_direct=e_dir, residual_91=res91, status=status,
                              excess=ref.c_energy_excess(_f64(s[bi, ri]), N[b])))
            tick(int(np.sum(N[g] + 1)))
    return _concat(parts)


def _concat(parts: list[dict]) -> dict:
    if not parts:
        return {}
    return {k: np.concatenate([_as(p[k]) for p in parts]) for k in parts[0]}


def _as(v):
    v = np.asarray(v)
    return v.astype(np.float64) if v.dtype.kind == "f" else v


# ---------------------------------------------------------------------------------------------
# chunks
# ---------------------------------------------------------------------------------------------

def _log_spiral_rows(frames, problems, all_n: bool) -> dict:
    """alpha = 1 (a = 0): the discrete log spiral, solved by explorer.logspiral on the host for
    every backend (as solve_problems does); one row per member (its roots without a member
    carry no values and have no row)."""
    from . import logspiral
    cols: dict[str, list] = {k: [] for k in ("problem", "order", "shape", "n", "z", "ratio", "beta", "q0",
                                             "kappa", "energy", "energy_direct", "residual_91", "status",
                                             "excess")}
    for i, (fr, pb) in enumerate(zip(frames, problems)):
        sols = logspiral.solve_s(fr, pb, all_n)[0] if fr.shape == "S" else logspiral.solve_c(fr, pb)[0]
        for r, sol in enumerate(sols):
            res = np.abs(np.asarray(sol.riccati_residual, float))
            vals = dict(problem=i, order=r, shape=0 if sol.shape == "S" else 1, n=sol.n if sol.n is not None else 0,
                        z=sol.z if sol.z is not None else np.nan, ratio=sol.ratio if sol.ratio is not None else np.nan,
                        beta=sol.beta if sol.beta is not None else np.nan, q0=float(sol.q[0]), kappa=sol.kappa,
                        energy=sol.energy, energy_direct=sol.energy_direct,
                        residual_91=float(np.max(res)) if res.size else 0.0, status=STATUS[sol.status],
                        excess=sol.energy - 2 * pb.N)
            for k, v in vals.items():
                cols[k].append(v)
    return {k: np.asarray(v) for k, v in cols.items()} if cols["problem"] else {}


def _to_world(rows: dict, ell: np.ndarray, key: str, flag: bool = True) -> None:
    """Scale a length computed on the unit chord by l; an overflow makes the row non_finite
    (flag; not for z, which may lie outside the float range near alpha = 1)."""
    if not rows:
        return
    with np.errstate(over="ignore", invalid="ignore"):
        v = np.asarray(rows[key], np.float64) * ell
    if flag:
        bad = (rows["status"] == STATUS["ok"]) & ~np.isfinite(v)
        rows["status"] = np.where(bad, STATUS["non_finite"], rows["status"])
    rows[key] = v


def sweep_chunk(problems: list[G1Problem], backend, *, problem_ids=None, all_n: bool = False,
                limits: Limits = Limits(), progress=None, float32: bool = False) -> pa.Table:
    """The family table (FAMILY_SCHEMA) of whole problems; problem_ids: their global indices
    (default 0..len-1).  backend: a backend object, or its id (then made here by
    kernels.get_backend(backend, float32), once per process: what a remote worker passes).
    progress(fraction) is called after every kernel slice with the share of the chunk done."""
    if isinstance(backend, str):
        backend = get_backend(backend, float32=float32)
    ids = np.arange(len(problems), dtype=np.int64) if problem_ids is None else np.asarray(problem_ids, np.int64)
    if len(ids) != len(problems):
        raise ValueError("problem_ids and problems differ in length")
    frames = [pb.frame() for pb in problems]
    ell = np.array([fr.ell for fr in frames])
    pick = lambda shape: np.array([i for i, (fr, pb) in enumerate(zip(frames, problems))  # noqa: E731
                                   if fr.shape == shape and pb.a != 0.0], np.int64)
    s_idx, c_idx = pick("S"), pick("C")
    l_idx = np.array([i for i, pb in enumerate(problems) if pb.a == 0.0], np.int64)
    cands = _s_candidates([frames[i] for i in s_idx], [problems[i] for i in s_idx], all_n) if len(s_idx) else None
    if cands is not None:
        cands.ell = np.ones(len(cands))                     # the kernels work on the unit chord
    work = [0, (int(np.sum(cands.N + 1)) if cands is not None else 0) + sum(problems[i].N + 1 for i in c_idx)]

    def tick(w):
        work[0] += w
        if progress:
            progress(work[0] / max(work[1], 1))

    groups = []                                             # (rows, local problem index of each row, shape)
    if cands is not None:
        S = _s_rows(cands, backend, limits, tick)
        if S:
            loc = s_idx[S["problem"]]
            _to_world(S, ell[loc], "z", flag=False)
            _to_world(S, ell[loc], "q0")
            groups.append((S, loc, 0))
    if len(c_idx):
        C = _c_rows([frames[i] for i in c_idx], [problems[i] for i in c_idx], backend, limits, tick)
        if C:
            loc = c_idx[C["problem"]]
            _to_world(C, ell[loc], "q0")
            groups.append((C, loc, 1))
    if len(l_idx):
        L = _log_spiral_rows([frames[i] for i in l_idx], [problems[i] for i in l_idx], all_n)
        if L:
            groups.append((L, l_idx[L["problem"]], None))
    return _table(groups, problems, ids, backend)


def _table(groups, problems, ids, backend) -> pa.Table:
    """The family table of the row groups, sorted by problem then root; choice by s_choose."""
    m = [len(loc) for _, loc, _ in groups]
    local = np.concatenate([loc for _, loc, _ in groups]) if groups else np.zeros(0, np.int64)
    order = np.concatenate([np.asarray(D["order"], np.int64) for D, _, _ in groups]) if groups else local
    perm = np.lexsort((order, local))
    local = local[perm]

    def col(key, fill=np.nan, dtype=np.float64):
        parts = [np.asarray(D[key], dtype) if key in D else np.full(k, fill, dtype) for (D, _, _), k in zip(groups, m)]
        return np.concatenate(parts)[perm] if parts else np.zeros(0, dtype)

    shape_code = np.concatenate([np.asarray(D["shape"], np.int8) if sh is None else np.full(k, sh, np.int8)
                                 for (D, _, sh), k in zip(groups, m)])[perm] if groups else np.zeros(0, np.int8)
    status = col("status", 0, np.int32)
    energy = col("energy")
    # the minimum energy by energy - 2N without cancellation (explorer.choose.energy_excess):
    # near alpha = 1 the energies are 2N after rounding
    excess = col("excess")
    choice = backend.s_choose(local, np.where(np.isfinite(excess), excess, energy), status, len(problems))
    chosen = np.zeros(len(local), bool)
    chosen[choice[choice >= 0]] = True
    is_s = shape_code == 0

    def per_problem(f, typ):
        return pa.array([f(problems[i]) for i in local], typ)

    def real(key, mask=None):
        return pa.array(col(key), pa.float64(), mask=mask)

    fields = {
        "problem": pa.array(ids[local], pa.int64()),
        "name": per_problem(lambda p: p.name, pa.string()),
        "shape": pa.DictionaryArray.from_arrays(pa.array(shape_code, pa.int8()), pa.array(["S", "C"])),
        "alpha": per_problem(lambda p: p.alpha, pa.float64()),
        "N": per_problem(lambda p: p.N, pa.int32()),
        "theta0": per_problem(lambda p: p.theta0, pa.float64()),
        "theta1": per_problem(lambda p: p.theta1, pa.float64()),
        "x0": per_problem(lambda p: p.x0, pa.float64()),
        "y0": per_problem(lambda p: p.y0, pa.float64()),
        "x1": per_problem(lambda p: p.x1, pa.float64()),
        "y1": per_problem(lambda p: p.y1, pa.float64()),
        "n": pa.array(col("n", 0, np.int64).astype(np.int32), pa.int32(), mask=~is_s),
        "delta": real("delta", ~is_s | np.isnan(col("delta"))),
        "z": real("z", ~is_s),
        "ratio": real("ratio", ~is_s | np.isnan(col("ratio"))),
        "beta": real("beta", is_s),
        "q0": real("q0"),
        "kappa": real("kappa"),
        "energy": pa.array(energy, pa.float64()),
        "energy_direct": real("energy_direct"),
        "residual_91": real("residual_91"),
        "residual_80": real("residual_80", ~is_s | np.isnan(col("residual_80"))),
        "status": pa.DictionaryArray.from_arrays(pa.array(status.astype(np.int8), pa.int8()),
                                                 pa.array(list(STATUS_NAMES))),
        "chosen": pa.array(chosen, pa.bool_()),
    }
    return pa.Table.from_pydict(fields, schema=FAMILY_SCHEMA)


def candidates_chunk(problems: list[G1Problem], backend, delta, *, problem_ids=None, n: str = "all",
                     limits: Limits = Limits()) -> pa.Table:
    """The raw grid (CANDIDATE_SCHEMA): every S candidate (problem, n) at every delta value.
    n = "all": every n in 1..N-1; "lemma": those inside (85) only.  C problems have no rows."""
    ids = np.arange(len(problems), dtype=np.int64) if problem_ids is None else np.asarray(problem_ids, np.int64)
    delta = np.asarray(delta, np.float64)
    frames = [pb.frame() for pb in problems]
    s_idx = np.array([i for i, fr in enumerate(frames) if fr.shape == "S"], np.int64)
    if len(s_idx) == 0 or len(delta) == 0:
        return CANDIDATE_SCHEMA.empty_table()
    c = sshape.build_candidates([frames[i] for i in s_idx], [problems[i] for i in s_idx])
    if n == "lemma":
        c = c.take(np.nonzero(c.status == STATUS["ok"])[0])
    M = len(delta)
    cols: dict[str, list] = {k: [] for k in ("res", "z", "energy", "status")}
    per_call = max(1, _slice_count(backend, limits) * 384 // M)      # as many points as a bracketing call
    for sl in _slices(c.N, _slice_segments(backend, limits) * 384 // M, per_call):
        cs = c.take(np.arange(sl.start, sl.stop))
        grid = np.broadcast_to(delta, (len(cs), M))
        res, z, energy, status = backend.s_evaluate(grid, cs.n, cs.N, cs.theta_i, cs.kappa, cs.p, cs.ell, cs.status)
        for k, v in zip(cols, (res, z, energy, status)):
            cols[k].append(np.asarray(v).ravel())
    rep = lambda v: np.repeat(np.asarray(v), M)  # noqa: E731
    local = s_idx[c.problem]
    pbs = [problems[i] for i in local]
    fields = {
        "problem": pa.array(rep(ids[local]), pa.int64()),
        "alpha": pa.array(rep([p.alpha for p in pbs]), pa.float64()),
        "N": pa.array(rep(c.N).astype(np.int32), pa.int32()),
        "theta0": pa.array(rep([p.theta0 for p in pbs]), pa.float64()),
        "theta1": pa.array(rep([p.theta1 for p in pbs]), pa.float64()),
        "n": pa.array(rep(c.n).astype(np.int32), pa.int32()),
        "kappa": pa.array(rep(c.kappa), pa.float64()),
        "theta_i": pa.array(rep(c.theta_i), pa.float64()),
        "delta": pa.array(np.tile(delta, len(c)), pa.float64()),
        "residual_80": pa.array(np.concatenate(cols["res"]).astype(np.float64), pa.float64()),
        "z": pa.array(np.concatenate(cols["z"]).astype(np.float64), pa.float64()),
        "energy": pa.array(np.concatenate(cols["energy"]).astype(np.float64), pa.float64()),
        "status": pa.DictionaryArray.from_arrays(
            pa.array(np.concatenate(cols["status"]).astype(np.int8), pa.int8()), pa.array(list(STATUS_NAMES))),
    }
    return pa.Table.from_pydict(fields, schema=CANDIDATE_SCHEMA)


def total_segments(problems: list[G1Problem]) -> int:
    """Candidate-segments of a sweep: sum over problems of (N - 1) candidates x (N + 1) terms."""
    return int(sum(_segments(pb) for pb in problems))


def sweep(problems: list[G1Problem], backend, *, all_n: bool = False, candidates: dict | None = None,
          limits: Limits = Limits(), progress=None) -> Iterator[tuple[pa.Table, pa.Table | None, range]]:
    """Chunk by chunk: (family table, candidates table or None, the chunk's problem range).
    candidates: {"delta": [...], "n": "all" | "lemma"} for the raw grid (scene.candidates);
    progress(done_segments, total_segments) is called after every chunk."""
    grid = len(candidates["delta"]) if candidates else None
    chunks = plan_chunks(problems, limits, grid)
    total, done = total_segments(problems), 0
    for rg in chunks:
        part = problems[rg.start:rg.stop]
        ids = np.arange(rg.start, rg.stop)
        size = sum(_segments(pb) for pb in part)
        within = (lambda frac, d=done, sz=size: progress(d + frac * sz, total)) if progress else None
        fam = sweep_chunk(part, backend, problem_ids=ids, all_n=all_n, limits=limits, progress=within)
        cand = (candidates_chunk(part, backend, candidates["delta"], problem_ids=ids,
                                 n=candidates.get("n", "all"), limits=limits) if candidates else None)
        done += size
        if progress:
            progress(done, total)
        yield fam, cand, rg


def sweep_metadata(backend, *, table: str, scene_path: str = "", scene_sha256: str = "",
                   problems: int = 0, all_n: bool = False) -> dict[str, str]:
    from . import __version__
    return {
        "dlac.table": table, "dlac.version": __version__, "dlac.backend": backend.name,
        "dlac.device": backend.device_name, "dlac.float": backend.float_type, "dlac.scene": scene_path,
        "dlac.scene_sha256": scene_sha256,
        "dlac.created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "dlac.problems": str(problems), "dlac.all_n": str(bool(all_n)).lower(),
    }


def sweep_tables(problems: list[G1Problem], *, backend="auto", problem_offset: int = 0, all_n: bool = False,
                 candidates: dict | None = None, float32: bool = False, scene_path: str = "",
                 scene_sha256: str = "", limits: Limits = Limits()) -> dict[str, pa.Table | None]:
    """{"family": Table, "candidates": Table or None} of consecutive problems numbered from
    problem_offset, each with the provenance metadata of sweep_metadata: what a distributed
    sweep runs per chunk (explorer.distributed.run_chunk)."""
    be = get_backend(backend, float32=float32) if isinstance(backend, str) else backend
    ids = np.arange(problem_offset, problem_offset + len(problems))
    meta = dict(scene_path=scene_path, scene_sha256=scene_sha256, problems=len(problems), all_n=all_n)
    fam = sweep_chunk(problems, be, problem_ids=ids, all_n=all_n, limits=limits)
    out = {"family": fam.replace_schema_metadata(sweep_metadata(be, table="family", **meta)), "candidates": None}
    if candidates:
        cand = candidates_chunk(problems, be, candidates["delta"], problem_ids=ids, n=candidates.get("n", "all"),
                                limits=limits)
        out["candidates"] = cand.replace_schema_metadata(sweep_metadata(be, table="candidates", **meta))
    return out
