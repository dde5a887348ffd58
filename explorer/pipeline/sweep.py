"""Sweeps: many G1 problems -> the family of every problem as Arrow tables, in bounded chunks.

    sweep_chunk(problems, backend, *, problem_ids=None, all_n=False, limits=Limits(),
                progress=None, float32=False) -> Table
    candidates_chunk(problems, backend, delta, *, problem_ids=None, n="all", limits=Limits()) -> Table
    plan_chunks(problems, limits=Limits(), grid_size=None) -> list[range]
    sweep_plan(problems, backend, ...) -> list[range]          the chunks of sweep()
    sweep_estimate(problems, backend, ...) -> Estimate         its memory and work (check before writing)
    sweep(problems, backend, ..., skip=()) -> iterator of (family Table, candidates Table | None, chunk range)
    sweep_tables(problems, *, backend="auto", problem_offset=0, all_n=False, candidates=None,
                 float32=False, ...) -> {"family": Table, "candidates": Table | None}

`sweep_chunk` is the unit of work: whole problems (explorer.model.problems.Problems, or a list
of G1Problem) in, one Table out, from the one batched solve (explorer.pipeline.solve.solve_batch)
with the minimum-energy choice made per problem.  A problem's rows are the same whatever chunk
it lands in.

Family table (FAMILY_SCHEMA): one row per root, S rows for every candidate n inside Lemma 7.1
(all n with all_n), C rows for every root of (72); `status` names why a row is not feasible,
`chosen` marks the minimum-energy ok row of each problem.  Angles in radians, world frame as
in the scene; z and q0 in world lengths; log_z the log of z (S members), and where z lies
outside float64 (near alpha = 1) z is null and z_note says so (explorer.model.family.Z_NOTE).
alpha = 1 rows come from explorer.theory.logspiral (q_k geometric): delta is null there and
`ratio` = q_{k+1}/q_k right of the inflection edge (S) holds instead.
Candidates table (CANDIDATE_SCHEMA): the raw grid, S candidates x delta values evaluated by
s_evaluate: residual of (80) (scaled, see kernels.reference), z from (79), energy (89), status.
"""
from __future__ import annotations

import datetime
import functools
import json
import shlex
import subprocess
import sys
from importlib import metadata
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Iterator

import numpy as np
import pyarrow as pa

from kernels import get_backend
from kernels.status import STATUS, STATUS_NAMES

from ..model import forms
from ..model.family import Z_NOTE
from ..model.problems import Problems, as_problems
from .candidates import n_ranges, s_candidates
from .limits import Estimate, Limits, estimate_chunks, fixed_slices
from . import arrow, sshape
from .batch import SHAPE_S
from .solve import is_spiral, solve_batch

STATUS_TYPE = pa.dictionary(pa.int8(), pa.string())
SHAPE_TYPE = pa.dictionary(pa.int8(), pa.string())

FAMILY_SCHEMA = pa.schema([
    ("problem", pa.int64()), ("name", pa.string()), ("shape", SHAPE_TYPE),
    ("alpha", pa.float64()), ("N", pa.int32()), ("theta0", pa.float64()), ("theta1", pa.float64()),
    ("x0", pa.float64()), ("y0", pa.float64()), ("x1", pa.float64()), ("y1", pa.float64()),
    ("n", pa.int32()), ("delta", pa.float64()), ("z", pa.float64()), ("log_z", pa.float64()),
    ("z_note", pa.string()), ("ratio", pa.float64()),
    ("beta", pa.float64()),
    ("q0", pa.float64()), ("kappa", pa.float64()), ("energy", pa.float64()),
    ("energy_direct", pa.float64()), ("residual_91", pa.float64()), ("residual_80", pa.float64()),
    ("status", STATUS_TYPE), ("chosen", pa.bool_()), ("reason", pa.string()),
    ("two_sided", pa.bool_()), ("kappa_r", pa.float64()), ("delta_r", pa.float64()),
])

CANDIDATE_SCHEMA = pa.schema([
    ("problem", pa.int64()), ("alpha", pa.float64()), ("N", pa.int32()), ("theta0", pa.float64()),
    ("theta1", pa.float64()), ("n", pa.int32()), ("kappa", pa.float64()), ("theta_i", pa.float64()),
    ("delta", pa.float64()), ("residual_80", pa.float64()), ("z", pa.float64()),
    ("energy", pa.float64()), ("status", STATUS_TYPE),
])

_STATUS_DICT = arrow.strings(STATUS_NAMES)
_SHAPE_DICT = arrow.strings(["S", "C"])
# the row of a problem without a feasible member: its status (shape S = 0, C = 1) -> why
REASONS = {
    (STATUS["no_candidate"], 0): "no inflection edge n inside Lemma 7.1 (85) (kappa (82) > 0, (83), (84))",
    (STATUS["no_root"], 0): "(80) has no root delta in (0, inf) for any n inside (85)",
    (STATUS["no_root"], 1): "(72) has no root beta in (0, inf)",
    (STATUS["z_nonpositive"], 0): "every root of (80) gives z <= 0 (79)",
    (STATUS["q0_nonpositive"], 1): "every root of (72) gives q_0 <= 0 (71)",
    (STATUS["non_finite"], 0): "every member overflows float64 (extreme alpha or N)",
    (STATUS["non_finite"], 1): "every member overflows float64 (extreme alpha or N)",
    (STATUS["violates_83"], 0): "only members violating (83) (theta_I < -pi/2), solved with all_n",
    (STATUS["violates_84"], 0): "only members violating (84) (theta_I > 0), solved with all_n",
    (STATUS["straight_segment"], 0): "both tangents lie along the chord: the straight segment, no dLAC",
    (STATUS["straight_segment"], 1): "both tangents lie along the chord: the straight segment, no dLAC",
    (STATUS["inflecting"], 1): "C-shaped data whose smooth LAC inflects (116): no C-shaped LAC solves them",
}
REASON_TEXTS = sorted(set(REASONS.values()))
# (status, shape) -> the index of its reason text; a status without one reads as no_root's
_REASON_CODES = np.array([[REASON_TEXTS.index(REASONS.get((st, sh), REASONS[(STATUS["no_root"], sh)]))
                           for sh in (0, 1)] for st in range(len(STATUS_NAMES))], np.int32)


def total_segments(problems) -> int:
    """Candidate-segments of a sweep, an upper bound: sum over problems of (N - 1) candidates x
    (N + 1) terms."""
    N = as_problems(problems).N
    return int(np.sum((N - 1) * (N + 1)))


def problem_work(problems: Problems, grid_size: int | None = None, all_n: bool = False):
    """(candidates, candidate-segments, raw-grid rows) per problem, what a chunk holds: an S
    problem's candidates near (85) (every n with all_n or a raw grid), a C problem one curve;
    a candidate of N has N + 1 terms.  Kept with the problems (a sweep's plan and its progress
    read it: computed once)."""
    cache = problems.__dict__.setdefault("_work", {})
    key = (grid_size, bool(all_n))
    if key not in cache:
        cache[key] = _problem_work(problems, grid_size, all_n)
    return cache[key]


def _problem_work(problems: Problems, grid_size: int | None, all_n: bool):
    frames = problems.frames()
    N = problems.N
    cand = np.ones(len(N), np.int64)
    s = np.flatnonzero(frames.is_s)
    lo, hi = n_ranges(problems, frames, s, every_n=bool(grid_size or all_n))
    cand[s] = np.maximum(hi - lo, 1)
    rows = np.zeros(len(N), np.int64)
    if grid_size:
        rows[s] = (N[s] - 1) * grid_size
    return cand, cand * (N + 1), rows


def plan_chunks(problems, limits: Limits = Limits(), grid_size: int | None = None, all_n: bool = False) -> list[range]:
    """Consecutive ranges of whole problems within the limits (a problem too big alone is a
    chunk); greedy, in the problems' order."""
    problems = as_problems(problems)
    cand, seg, rows = problem_work(problems, grid_size, all_n)
    out, start = [], 0
    total = len(problems)
    cs, cc, cr = np.cumsum(seg), np.cumsum(cand), np.cumsum(rows)
    while start < total:
        base = (cs[start - 1] if start else 0, cc[start - 1] if start else 0, cr[start - 1] if start else 0)
        stop = min(np.searchsorted(cs, base[0] + limits.chunk_segments, "right"),
                   np.searchsorted(cc, base[1] + limits.chunk_candidates, "right"),
                   np.searchsorted(cr, base[2] + limits.chunk_rows, "right") if grid_size else total)
        stop = max(int(stop), start + 1)
        out.append(range(start, stop))
        start = stop
    return out


def _names(problems: Problems, local: np.ndarray) -> pa.Array:
    return arrow.take_strings(problems.name_code[local], problems.names)


def sweep_chunk(problems, backend, *, problem_ids=None, all_n: bool = False, limits: Limits = Limits(),
                progress=None, float32: bool = False, estimate: bool = True, two_sided: str = "never") -> pa.Table:
    """The family table (FAMILY_SCHEMA) of whole problems; problem_ids: their global indices
    (default 0..len-1).  backend: a backend object, or its id (then made here by
    kernels.get_backend(backend, float32), once per process: what a remote worker passes).
    progress(fraction) is called after every kernel slice with the share of the chunk done.
    two_sided: which two-sided rows are kept (solve_batch: "never", the paper's rows only, the
    default of sweeps: the two-sided rows are solved on the host, about 2 ms a problem; "auto"
    or "always")."""
    problems = as_problems(problems)
    if isinstance(backend, str):
        backend = get_backend(backend, float32=float32)
    ids = np.arange(len(problems), dtype=np.int64) if problem_ids is None else np.asarray(problem_ids, np.int64)
    if len(ids) != len(problems):
        raise ValueError("problem_ids and problems differ in length")
    batch = solve_batch(problems, backend, all_n=all_n, limits=limits, progress=progress, straight="skip",
                        estimate=estimate, two_sided=two_sided)
    return family_table(batch, ids)


def problem_rows(batch) -> dict:
    """One row for every problem of the batch without a feasible (ok) member: its shape and the
    status that says why (REASONS), the root columns empty."""
    rows, problems, frames = batch.rows, batch.problems, batch.frames
    P = len(problems)
    feasible = np.zeros(P, bool)
    feasible[rows["problem"][rows["status"] == STATUS["ok"]]] = True
    lost = np.flatnonzero(~feasible)
    first = np.searchsorted(rows["problem"], lost)
    has_rows = np.zeros(len(lost), bool)
    if len(rows["problem"]):
        has_rows = (first < len(rows["problem"])) & (rows["problem"][np.minimum(first, len(rows["problem"]) - 1)] == lost)
    status = np.full(len(lost), STATUS["no_root"], np.int64)
    status[has_rows] = rows["status"][first[has_rows]]
    solved = batch.s_solved if batch.s_solved is not None else np.zeros(P, np.int64)
    none = frames.is_s[lost] & (solved[lost] == 0) & ~has_rows & ~np.isin(lost, batch.spiral.problems)
    status[none] = STATUS["no_candidate"]               # S: no candidate n solved at all
    status[frames.straight[lost]] = STATUS["straight_segment"]
    shape = np.where(frames.is_s[lost], SHAPE_S, 1)
    return dict(problem=lost, shape=shape, status=status)


def family_table(batch, ids: np.ndarray) -> pa.Table:
    """The rows of a Batch as a FAMILY_SCHEMA table, with a row for every problem without a
    feasible member (`reason` says why; null on the members' rows); ids: the problems' global
    indices."""
    problems = batch.problems
    extra = problem_rows(batch)
    m, k = len(batch.rows["problem"]), len(extra["problem"])
    # each problem's extra row after its members' (both sorted by problem): the members' places
    # in the table, then every column written once into them and the others
    extra_at = np.arange(k) + np.searchsorted(batch.rows["problem"], extra["problem"], side="right")
    at = np.ones(m + k, bool)
    at[extra_at] = False
    rows = {}
    for key, v in batch.rows.items():
        col = np.empty(m + k, v.dtype)
        col[at] = v
        col[extra_at] = extra[key] if key in extra else (0 if v.dtype.kind in "iu" else np.nan)
        rows[key] = col
    chosen = np.zeros(m + k, bool)
    chosen[at] = batch.chosen
    reason_code = np.full(m + k, -1, np.int32)
    reason_code[extra_at] = _REASON_CODES[np.minimum(extra["status"], len(STATUS_NAMES) - 1), extra["shape"]]
    inflecting = np.flatnonzero(at & (rows["status"] == STATUS["inflecting"]))     # a member's own reason
    reason_code[inflecting] = REASON_TEXTS.index(REASONS[(STATUS["inflecting"], 1)])
    member = at
    local = rows["problem"]
    is_s = rows["shape"] == SHAPE_S
    log_z, no_z = row_log_z(rows, problems.a[local], is_s & member)
    real = lambda k, mask=None: arrow.numeric(rows[k], pa.float64(), mask)  # noqa: E731
    per = lambda col, typ: arrow.numeric(col[local], typ)  # noqa: E731
    fields = {
        "problem": arrow.numeric(ids[local], pa.int64()),
        "name": _names(problems, local),
        "shape": arrow.dictionary(rows["shape"], _SHAPE_DICT),
        "alpha": per(problems.alpha, pa.float64()),
        "N": arrow.numeric(problems.N[local], pa.int32()),
        "theta0": per(problems.theta0, pa.float64()),
        "theta1": per(problems.theta1, pa.float64()),
        "x0": per(problems.x0, pa.float64()),
        "y0": per(problems.y0, pa.float64()),
        "x1": per(problems.x1, pa.float64()),
        "y1": per(problems.y1, pa.float64()),
        "n": arrow.numeric(rows["n"], pa.int32(), ~is_s | ~member),
        "delta": real("delta", ~is_s | np.isnan(rows["delta"])),
        "z": real("z", ~is_s | ~member | no_z),
        "log_z": arrow.numeric(log_z, pa.float64(), ~(is_s & member) | np.isnan(log_z)),
        "z_note": arrow.take_strings(np.zeros(len(local), np.int64), [Z_NOTE], ~no_z),
        "ratio": real("ratio", ~is_s | np.isnan(rows["ratio"])),
        "beta": real("beta", is_s | ~member),
        "q0": real("q0", ~member),
        "kappa": real("kappa", ~member),
        "energy": real("energy", ~member),
        "energy_direct": real("energy_direct", ~member),
        "residual_91": real("residual_91", ~member | (rows["two_sided"] != 0)),   # no (91) row for two-sided members
        "residual_80": real("residual_80", ~is_s | np.isnan(rows["residual_80"])),
        "status": arrow.dictionary(rows["status"], _STATUS_DICT),
        "chosen": arrow.boolean(chosen),
        "reason": arrow.take_strings(reason_code, REASON_TEXTS, reason_code < 0),
        "two_sided": arrow.boolean(rows["two_sided"] != 0),
        "kappa_r": real("kappa_r", np.isnan(rows["kappa_r"])),
        "delta_r": real("delta_r", np.isnan(rows["delta_r"])),
    }
    return pa.Table.from_pydict(fields, schema=FAMILY_SCHEMA)


def row_log_z(rows: dict, a: np.ndarray, s_member: np.ndarray):
    """log z of the S member rows (world lengths): log q_0 - p log(n + delta) (78), alpha = 1
    (no delta: z = q_n) log z; and where z itself is not representable (inf or 0 from (79)
    near alpha = 1, its log finite): those rows' z is null, z_note says why (Z_NOTE)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        spiral = np.isnan(rows["delta"])
        log_z = np.where(spiral, np.log(rows["z"]), sshape.s_log_z(rows["q0"], rows["n"], rows["delta"], forms.p_of(a)))
    log_z = np.where(s_member & np.isfinite(log_z), log_z, np.nan)
    no_z = s_member & np.isfinite(log_z) & ~((rows["z"] > 0) & (rows["z"] < np.inf))
    return log_z, no_z


def candidates_chunk(problems, backend, delta, *, problem_ids=None, n: str = "all",
                     limits: Limits = Limits()) -> pa.Table:
    """The raw grid (CANDIDATE_SCHEMA): every S candidate (problem, n) at every delta value.
    n = "all": every n in 1..N-1; "lemma": those inside (85) only.  C problems have no rows."""
    problems = as_problems(problems)
    ids = np.arange(len(problems), dtype=np.int64) if problem_ids is None else np.asarray(problem_ids, np.int64)
    delta = np.asarray(delta, np.float64)
    frames = problems.frames()
    s_idx = np.flatnonzero(frames.is_s & ~frames.straight & ~is_spiral(problems.a))
    if len(s_idx) == 0 or len(delta) == 0:
        return CANDIDATE_SCHEMA.empty_table()
    c = s_candidates(problems, frames, s_idx, every_n=(n != "lemma"))
    if n == "lemma":
        c = c.take(np.flatnonzero(c.status == STATUS["ok"]))
    M = len(delta)
    cols: dict[str, list] = {k: [] for k in ("res", "z", "energy", "status")}
    per_call = max(1, limits.slice_count(backend) * 384 // M)          # as many points as a bracketing call
    width = int(np.max(c.N, initial=0)) + 1
    for sl in fixed_slices(len(c), width, per_call, limits.slice_segments_of(backend) * 384 // M):
        cs = c.take(sl)
        grid = np.broadcast_to(delta, (len(cs), M))
        res, z, energy, status = backend.s_evaluate(grid, cs.n, cs.N, cs.theta_i, cs.kappa, cs.p, cs.ell, cs.status)
        for k, v in zip(cols, (res, z, energy, status)):
            cols[k].append(np.asarray(v).ravel())
    rep = lambda v: np.repeat(np.asarray(v), M)  # noqa: E731
    local = c.problem
    fields = {
        "problem": arrow.numeric(rep(ids[local]), pa.int64()),
        "alpha": arrow.numeric(rep(problems.alpha[local]), pa.float64()),
        "N": arrow.numeric(rep(c.N), pa.int32()),
        "theta0": arrow.numeric(rep(problems.theta0[local]), pa.float64()),
        "theta1": arrow.numeric(rep(problems.theta1[local]), pa.float64()),
        "n": arrow.numeric(rep(c.n), pa.int32()),
        "kappa": arrow.numeric(rep(c.kappa), pa.float64()),
        "theta_i": arrow.numeric(rep(c.theta_i), pa.float64()),
        "delta": arrow.numeric(np.tile(delta, len(c)), pa.float64()),
        "residual_80": arrow.numeric(np.concatenate(cols["res"]), pa.float64()),
        "z": arrow.numeric(np.concatenate(cols["z"]), pa.float64()),
        "energy": arrow.numeric(np.concatenate(cols["energy"]), pa.float64()),
        "status": arrow.dictionary(np.concatenate(cols["status"]), _STATUS_DICT),
    }
    return pa.Table.from_pydict(fields, schema=CANDIDATE_SCHEMA)


def sweep_plan(problems, backend, *, all_n: bool = False, candidates: dict | None = None,
               limits: Limits = Limits()) -> list[range]:
    """The chunks of sweep() on this backend (plan_chunks within limits.for_sweep)."""
    grid = len(candidates["delta"]) if candidates else None
    return plan_chunks(as_problems(problems), limits.for_sweep(backend), grid, all_n)


def sweep_estimate(problems, backend, *, all_n: bool = False, candidates: dict | None = None,
                   limits: Limits = Limits(), chunks: list[range] | None = None) -> Estimate:
    """The memory and work of sweep() (explorer.pipeline.limits.estimate_chunks): check it with
    .check(limits) before anything is written."""
    problems = as_problems(problems)
    chunks = sweep_plan(problems, backend, all_n=all_n, candidates=candidates, limits=limits) if chunks is None else chunks
    grid = len(candidates["delta"]) if candidates else 0
    return estimate_chunks(problems, problems.frames(), backend, chunks, all_n=all_n, grid_size=grid, limits=limits)


def sweep(problems, backend, *, all_n: bool = False, candidates: dict | None = None,
          limits: Limits = Limits(), progress=None, skip=(), check: bool = True,
          chunks: list[range] | None = None, two_sided: str = "never") -> Iterator[tuple[pa.Table, pa.Table | None, range]]:
    """Chunk by chunk: (family table, candidates table or None, the chunk's problem range).
    candidates: {"delta": [...], "n": "all" | "lemma"} for the raw grid (scene.candidates);
    progress(done_segments, total_segments) is called after every kernel slice.  skip: indices
    of chunks (of sweep_plan) not to solve (done before: a resumed sweep).  check: first the
    estimate (sweep_estimate) against limits.max_memory / max_work (DLACError).  two_sided: as
    sweep_chunk."""
    problems = as_problems(problems)
    grid = len(candidates["delta"]) if candidates else None
    chunks = sweep_plan(problems, backend, all_n=all_n, candidates=candidates, limits=limits) if chunks is None else chunks
    if check:
        sweep_estimate(problems, backend, all_n=all_n, candidates=candidates, limits=limits, chunks=chunks).check(limits)
    seg = problem_work(problems, grid, all_n)[1]
    skip = set(skip)
    total = int(np.sum(seg))
    todo = [rg for i, rg in enumerate(chunks) if i not in skip]
    done = [int(sum(np.sum(seg[rg.start:rg.stop]) for i, rg in enumerate(chunks) if i in skip))]

    def solve(rg):
        """The kernels' half of a chunk (a second thread: the next chunk is solved while this
        one's table is built and the one before is written); progress is called from here only."""
        part = problems.take(np.arange(rg.start, rg.stop))
        ids = np.arange(rg.start, rg.stop)
        size = int(np.sum(seg[rg.start:rg.stop]))
        within = (lambda frac, d=done[0], sz=size: progress(d + frac * sz, total)) if progress else None
        batch = solve_batch(part, backend, all_n=all_n, limits=limits, progress=within, straight="skip",
                            estimate=False, two_sided=two_sided)
        cand = (candidates_chunk(part, backend, candidates["delta"], problem_ids=ids,
                                 n=candidates.get("n", "all"), limits=limits) if candidates else None)
        done[0] += size
        if progress:
            progress(done[0], total)
        return batch, cand, ids

    pool = ThreadPoolExecutor(1, thread_name_prefix="dlac-solve")
    try:
        ahead = pool.submit(solve, todo[0]) if todo else None
        for j, rg in enumerate(todo):
            batch, cand, ids = ahead.result()
            ahead = pool.submit(solve, todo[j + 1]) if j + 1 < len(todo) else None
            yield family_table(batch, ids), cand, rg
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def sweep_metadata(backend, *, table: str, scene_path: str = "", scene_sha256: str = "",
                   problems: int = 0, all_n: bool = False) -> dict[str, str]:
    from .. import __version__
    return {
        "dlac.table": table, "dlac.version": __version__, "dlac.backend": backend.name,
        "dlac.device": backend.device_name, "dlac.float": backend.float_type, "dlac.scene": scene_path,
        "dlac.scene_sha256": scene_sha256,
        "dlac.created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "dlac.problems": str(problems), "dlac.all_n": str(bool(all_n)).lower(),
        "dlac.command": shlex.join(["dlac"] + sys.argv[1:]) if _is_cli() else "",
        "dlac.git_commit": _git_commit(), "dlac.driver": getattr(backend, "driver", ""),
        "dlac.libraries": json.dumps(_library_versions(), sort_keys=True),
    }


def _is_cli() -> bool:
    return bool(sys.argv) and (sys.argv[0].endswith(("dlac", "__main__.py")) or "explorer" in sys.argv[0])


@functools.lru_cache(maxsize=1)
def _git_commit() -> str:
    """The commit of the checkout this package runs from, where it runs from one; an installed
    package's is the one setup.py recorded at build time (explorer/_build_info.py), else the
    release's version ("dlac-explorer X.Y.Z")."""
    here = Path(__file__).resolve().parents[2]
    if not (here / ".git").exists():
        return _built_commit()
    try:
        r = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True,
                           timeout=5)
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""
    return (r.stdout.strip() + ("+dirty" if dirty else "")) if r.returncode == 0 else _built_commit()


def _built_commit() -> str:
    try:
        from .._build_info import GIT_COMMIT
    except ImportError:
        GIT_COMMIT = ""
    if GIT_COMMIT:
        return GIT_COMMIT
    from .. import __version__
    return f"dlac-explorer {__version__}"


@functools.lru_cache(maxsize=1)
def _library_versions() -> dict:
    out = {}
    for dist in ("numpy", "pyarrow", "warp-lang", "pyopencl"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


def sweep_tables(problems, *, backend="auto", problem_offset: int = 0, all_n: bool = False,
                 candidates: dict | None = None, float32: bool = False, scene_path: str = "",
                 scene_sha256: str = "", limits: Limits = Limits()) -> dict[str, pa.Table | None]:
    """{"family": Table, "candidates": Table or None} of consecutive problems numbered from
    problem_offset, each with the provenance metadata of sweep_metadata: what a distributed
    sweep runs per chunk (explorer.io.distributed.run_chunk)."""
    problems = as_problems(problems)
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
