"""The one batched solve: Problems (columns) -> frames -> kernels -> rows (columns).

    solve_batch(problems, backend, *, all_n=False, every_n=False, limits=Limits(), progress=None) -> Batch
    solve_s(problems, frames, rows, backend, limits, all_n, tick) -> (rows, solved)   S: s_family_solve
    solve_c(curves, backend, limits, tick) -> (rows, count)       the C kernel stage (c_kernel_calls)
    solve_problems(problems, backend="numpy", all_n=False, criterion="energy") -> [Family]
    solve(x0, y0, theta0, x1, y1, theta1, *, alpha, N, ...) -> Family

Every caller -- `dlac solve`, `sweep` (one process or Dask), `render`, `view`, `export`, the API
and `dlac bench` -- goes through solve_batch.  S problems go to the backend as problems
(backend.s_family_solve: candidates (82)-(85), roots of (80), z (79), energies (89), the
statuses, the collapse check and the choice, on the device); C problems as curves
(backend.c_solve: the roots of (72), q0 (71), energies).  Rows: one per root (S: per candidate
n, in n order, roots in bracket order; C: per root of (72)), sorted by problem then that
order; `chosen` marks the minimum-energy ok row of each problem (the end of Sec. 7.2).  The
kernels work on the unit chord; z and q0 are scaled by l = |end - start| into the world frame
(an overflow makes the row non_finite).  alpha = 1 (a = 0) problems are solved by
explorer.theory.logspiral_rows on the host, every problem at once (q_k geometric): their rows
carry `ratio`, not delta, and Batch.spiral their roots (the Solution objects are made from them).
Family/Solution objects are built from the rows only where solve_problems asks for them.
"""
from __future__ import annotations

import numpy as np

from kernels import get_backend
from kernels.reference import s_choose      # the kernel operation, run on the host (_choose)
from kernels.status import STATUS

from ..model import forms
from ..model.errors import InputError
from ..model.problem import STRAIGHT, Frame, Frames, G1Problem, collapsing
from ..model.problems import Problems, as_problems
from ..theory import logspiral_rows
from . import cshape, twosided
from .batch import ROW_FLOATS, ROW_INTS, SHAPE_C, SHAPE_S, Batch, Spiral
from .candidates import CInputs, c_inputs
from .choose import ALWAYS_TWO_SIDED
from .families import families
from .limits import (Limits, c_grid_points, c_slice_curves, estimate_batch, fixed_slices,
                     weighted_slices)

def is_spiral(a) -> np.ndarray:
    """alpha = 1 (a = 0): the discrete log spiral (explorer.theory.logspiral)."""
    return np.asarray(a) == 0.0


# ---------------------------------------------------------------------------------------------
# kernel stages
# ---------------------------------------------------------------------------------------------

def s_inputs(problems: Problems, frames: Frames, rows: np.ndarray):
    """The S problems `rows` as s_family_solve takes them, on the unit chord: theta0, theta1
    (the chord frame's), N, p = 1/a and origin = max(|x0|, |y0|) / l (the collapse check)."""
    p = problems.p[rows]
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        origin = np.maximum(np.abs(frames.ox[rows]), np.abs(frames.oy[rows])) / frames.ell[rows]
    return frames.theta0[rows], frames.theta1[rows], problems.N[rows], p, origin


def s_family_calls(problems: Problems, frames: Frames, rows: np.ndarray, backend, limits: Limits = Limits(),
                   all_n: bool = False):
    """backend.s_family_solve on the S problems `rows`, slice by slice (about
    limits.slice_count(backend) solved candidates a call): (indices into rows, SFamily)."""
    theta0, theta1, N, p, origin = s_inputs(problems, frames, rows)
    solved = np.maximum(N - 1.0, 0.0) if all_n else forms.lemma_count(theta0, theta1, N)
    weight = np.maximum(solved, 1.0)
    for idx in weighted_slices(weight, weight * (N + 1.0), limits.slice_count(backend),
                               limits.slice_segments_of(backend)):
        yield idx, backend.s_family_solve(theta0[idx], theta1[idx], N[idx], p[idx], np.ones(len(idx)),
                                          origin=origin[idx], solve_all=all_n)


SLOTS = 64                   # s_family_solve's root slots a candidate at most (order = n x SLOTS + slot)


def solve_s(problems: Problems, frames: Frames, rows: np.ndarray, backend, limits: Limits = Limits(),
            all_n: bool = False, tick=None):
    """The S problems `rows` on the backend, problems in, rows out (s_family_calls): every root
    of (80) of every candidate n inside (85) (all_n: also those violating (83)/(84)), with z
    (79), q_0 (78), the energies (89)/(87), the statuses and the minimum-energy choice (rows
    (problem, order = n x SLOTS + the root's slot), `chosen` marked); segment lengths and
    vertices are built on the host only for the roots the device could not clear of collapsing
    (SFamily.check: s_host_checks).  Returns (rows, candidates solved per problem of `rows`)."""
    solved = np.zeros(len(rows), np.int64)
    parts = []
    for idx, fam in s_family_calls(problems, frames, rows, backend, limits, all_n):
        solved[idx] = fam.solved
        pr = rows[idx][fam.problem]
        n = np.asarray(fam.n, np.int64)
        kappa, _, _ = forms.s_candidates(frames.theta0[pr], frames.theta1[pr], problems.N[pr], n)    # (82)
        chosen = np.zeros(len(n), bool)
        chosen[fam.choice[fam.choice >= 0]] = True
        parts.append(dict(problem=pr, order=n * SLOTS + fam.slot, n=n, delta=fam.delta, z=fam.z, q0=fam.q0,
                          kappa=kappa, energy=fam.energy, energy_direct=fam.energy_direct,
                          residual_91=fam.residual91, residual_80=fam.residual80, status=fam.status,
                          excess=fam.excess, chosen=chosen, check=fam.check))
        if tick:
            tick(int(np.sum(problems.N[rows[idx]] + 1)))
    out = _concat(parts, ("problem", "order", "n", "delta", "z", "q0", "kappa", "energy", "energy_direct",
                          "residual_91", "residual_80", "status", "excess", "chosen", "check"))
    s_host_checks(out, problems, frames)
    return out, solved


def s_host_checks(rows: dict, problems: Problems, frames: Frames) -> None:
    """What the device leaves to the host, S rows (unit chord): q_0 where it is not exact in logs
    (z out of the float range near alpha = 1, |p| > P_BIG: from the scaled sums,
    reference.s_unit_lengths), an ok row whose shortest segment is below MIN_SEGMENT becomes
    non_finite there, and the rows flagged `check` get their vertices (collapsed_rows)."""
    i = rows["problem"]
    p = problems.p[i]
    exact = np.isfinite(rows["q0"]) & (rows["q0"] > 0) & (np.abs(p) <= forms.P_BIG)
    need = np.flatnonzero(~exact)
    if len(need):
        k = i[need]
        theta_i = frames.theta0[k] - rows["n"][need] * rows["kappa"][need]
        with np.errstate(all="ignore"):
            q = forms.s_unit_lengths(rows["delta"][need], rows["n"][need], problems.N[k], theta_i,
                                   rows["kappa"][need], p[need])
            rows["q0"][need] = q[:, 0]
            valid = np.arange(q.shape[1])[None, :] <= problems.N[k][:, None]      # (78) for k = 0..N
            qmin = np.min(np.where(valid, q, np.inf), axis=1)                    # a NaN length: NaN
            short = (rows["status"][need] == STATUS["ok"]) & ~(qmin >= forms.MIN_SEGMENT)
        rows["status"][need[short]] = STATUS["non_finite"]
        rows["check"][need] = 1
    check = np.flatnonzero((rows["check"] != 0) & (rows["status"] == STATUS["ok"]))
    collapsed_rows(rows, problems, frames, check, np.full(len(check), SHAPE_S))


def c_kernel_calls(curves: CInputs, backend, limits: Limits = Limits()):
    """The backend's fused c_solve on the curves, per (N, a) group (the bracketing grid of (72)
    depends on a call's span: a curve's roots are the same whatever batch it is in) and slice
    (on numpy, whose grid is (B, M, N + 1) arrays, within limits.GRID_TERMS grid terms):
    (indices into curves, their CInputs, outputs).  A backend that solves on the device
    (c_on_device: GPUs) groups its grid's curves by (N, a) itself (KernelBackend._c_solve_device)
    and gets a group per N: calls of every a at once, enough work-items to fill the device."""
    for idx, c in c_call_slices(curves, backend, limits):
        yield idx, c, backend.c_solve(c.N, c.theta0, c.kappa, c.a, c.ell)


def c_call_slices(curves: CInputs, backend, limits: Limits = Limits()):
    """The calls of c_kernel_calls (and of the design map's c_cells): (indices into curves, their
    CInputs) per (N, a) group - per N on a backend with c_on_device - and slice."""
    if not len(curves):
        return
    key = np.lexsort((curves.a, curves.N))
    change = np.diff(curves.N[key]) != 0
    if not getattr(backend, "c_on_device", False):
        change |= np.diff(curves.a[key]) != 0
    for g in np.split(key, np.flatnonzero(change) + 1):
        width = int(curves.N[g[0]]) + 1
        M = np.max(c_grid_points(curves.N[g[0]], curves.a[g]))
        count = int(c_slice_curves(curves.N[g[0]], M, backend, limits))
        for sl in fixed_slices(len(g), width, count, limits.slice_segments_of(backend)):
            idx = g[sl]
            yield idx, curves.take(idx)


def solve_c(curves: CInputs, backend, limits: Limits = Limits(), tick=None):
    """Every root of (72) of the curves by the backend's fused c_solve (c_kernel_calls); rows
    (problem = curves.problem, order = root) and the count per curve."""
    count = np.zeros(len(curves), np.int64)
    parts = []
    for idx, c, (cnt, s, beta, q0, energy, e_dir, res91, status, _) in c_kernel_calls(curves, backend, limits):
        count[idx] = cnt
        bi, ri = np.nonzero(np.isfinite(s))
        sr = np.asarray(s[bi, ri], np.float64)
        st = status[bi, ri]                     # an energy beyond float64 (|s| > ~1420): non_finite
        st = np.where((st == STATUS["ok"]) & ~np.isfinite(energy[bi, ri]), STATUS["non_finite"], st)
        q0r, br = np.asarray(q0[bi, ri], np.float64), np.asarray(beta[bi, ri], np.float64)
        with np.errstate(over="ignore", invalid="ignore"):      # the shortest segment, q_0 or q_N (74)
            qmin = q0r * np.minimum(1.0, br)
        st = np.where((st == STATUS["ok"]) & ~(qmin >= cshape.MIN_SEGMENT), STATUS["non_finite"], st)
        parts.append(dict(problem=c.problem[bi], order=ri, n=np.zeros(len(sr), np.int64), s=sr, beta=beta[bi, ri], q0=q0[bi, ri],
                          kappa=c.kappa[bi], energy=energy[bi, ri], energy_direct=e_dir[bi, ri],
                          residual_91=res91[bi, ri], status=st, excess=forms.c_energy_excess(sr, c.N[bi])))
        if tick:
            tick(int(np.sum(c.N + 1)))
    return _concat(parts, ("problem", "order", "n", "s", "beta", "q0", "kappa", "energy", "energy_direct",
                           "residual_91", "status", "excess")), count


def _dtype(key):
    return bool if key == "chosen" else np.int64 if key in ROW_INTS or key == "check" else np.float64


def _concat(parts: list[dict], keys) -> dict:
    out = {}
    for k in keys:
        vals = [np.asarray(p[k]) for p in parts]
        if not vals:
            out[k] = np.zeros(0, _dtype(k))
            continue
        v = np.concatenate(vals)
        out[k] = v.astype(_dtype(k))
    return out


# ---------------------------------------------------------------------------------------------
# alpha = 1
# ---------------------------------------------------------------------------------------------

def _spiral_rows(problems: Problems, frames: Frames, rows: np.ndarray, all_n: bool):
    """alpha = 1: explorer.theory.logspiral_rows on every problem at once (numpy, every
    backend); one row per member, world lengths.  Returns (row columns, Spiral)."""
    is_s = frames.is_s[rows]
    parts = []
    for sel, make in ((rows[is_s], lambda f, N: logspiral_rows.s_rows(f, N, all_n)),
                      (rows[~is_s], logspiral_rows.c_rows)):
        if len(sel):
            m = make(frames.take(sel), problems.N[sel])
            m["problem"] = sel[m["problem"]]
            parts.append(m)
    m = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    m = {k: v[np.lexsort((m["slot"], m["n"], m["problem"]))] for k, v in m.items()}
    r = np.flatnonzero(m["row"])
    pr = m["problem"][r]
    out = dict(problem=pr, order=np.arange(len(r)) - np.searchsorted(pr, pr),
               shape=np.where(frames.is_s[pr], SHAPE_S, SHAPE_C))
    for k in ("n", "z", "ratio", "beta", "q0", "kappa", "energy", "energy_direct", "residual_91", "status", "excess"):
        out[k] = m[k][r]
    out = {k: np.asarray(v, np.float64 if k in ROW_FLOATS else np.int64) for k, v in out.items()}
    return out, Spiral(np.asarray(rows, np.int64), dict(problem=m["problem"], n=m["n"], b=m["b"]))


# ---------------------------------------------------------------------------------------------
# the batch
# ---------------------------------------------------------------------------------------------

def solve_batch(problems, backend, *, all_n: bool = False, every_n: bool = False, limits: Limits = Limits(),
                progress=None, float32: bool = False, straight: str = "raise", with_families: bool = False,
                estimate: bool = True, two_sided: str = "never") -> Batch:
    """Solve every problem of the batch (C- and S-shaped mixed).  every_n: the caller lists
    every S candidate n in 1..N-1 (the API's families): the estimate counts them (the device
    builds only the n near (85), the others cannot be ok).  estimate=False: no estimate (a
    sweep's chunks, whose plan was estimated as a whole).
    progress(fraction) after every kernel slice.  A problem whose tangents both lie along the
    chord (Frames.straight) raises DLACError, or with straight="skip" is left without rows.
    The request's memory and work are estimated first (explorer.pipeline.limits; with_families:
    the caller builds the Solution objects too): beyond limits.max_memory / max_work, DLACError
    before anything of that size is allocated.
    two_sided: "never" (the default: the paper's rows only, what explorer.spline solves with);
    "auto" keeps an S problem's two-sided row (explorer.pipeline.twosided) where it has less
    energy than every ok paper row (so where the paper's family is empty) and marks the C rows of
    inflecting data (116) `inflecting`, with their two-sided row; "always" keeps every two-sided
    row (the limit and two_sided criteria measure it): the API and the sweep use these."""
    if two_sided not in ("never", "auto", "always"):
        raise InputError(f"two_sided must be 'never', 'auto' or 'always', got {two_sided!r}")
    problems = as_problems(problems)
    be = backend if hasattr(backend, "s_solve") else get_backend(backend, float32=float32)   # a name: BackendError
    frames = problems.frames()
    if straight == "raise" and np.any(frames.straight):
        i = int(np.flatnonzero(frames.straight)[0])
        raise InputError(STRAIGHT if len(problems) == 1 else f"problem {i + 1}: {STRAIGHT}")
    if estimate:                # (a sweep's chunks: its plan was estimated as a whole)
        estimate_batch(problems, frames, be, every_n=every_n, all_n=all_n, families=with_families,
                       limits=limits).check(limits)
    spiral = is_spiral(problems.a) & ~frames.straight
    s_rows = np.flatnonzero(frames.is_s & ~spiral & ~frames.straight)
    c_rows = np.flatnonzero(~frames.is_s & ~spiral & ~frames.straight)
    curves = c_inputs(problems, frames, c_rows)
    total = max(1, int(np.sum(problems.N[s_rows] + 1)) + int(np.sum(curves.N + 1)))
    done = [0]

    def tick(w):
        done[0] += w
        if progress:
            progress(min(1.0, done[0] / total))

    S, solved = solve_s(problems, frames, s_rows, be, limits, all_n, tick)
    s_solved = np.zeros(len(problems), np.int64)
    s_solved[s_rows] = solved
    S["shape"] = np.full(len(S["problem"]), SHAPE_S, np.int64)
    C, c_cnt = solve_c(curves, be, limits, tick)
    C["shape"] = np.full(len(C["problem"]), SHAPE_C, np.int64)
    ok = np.flatnonzero(C["status"] == STATUS["ok"])
    pc = C["problem"][ok]
    clear = c_clear_of_collapse(C["q0"][ok], C["beta"][ok], problems.N[pc], frames.ell[pc],
                                np.maximum(np.abs(frames.ox[pc]), np.abs(frames.oy[pc])))
    collapsed_rows(C, problems, frames, ok[~clear], np.full(int(np.sum(~clear)), SHAPE_C))
    groups = [S, C]
    T = {"problem": np.zeros(0, np.int64)}
    if two_sided != "never":
        inflect = np.zeros(len(problems), bool)
        inflect[c_rows[twosided.inflecting(problems, frames, c_rows)]] = True
        C["status"] = np.where(inflect[C["problem"]] & (C["status"] == STATUS["ok"]), STATUS["inflecting"], C["status"])
        smooth = twosided.smooth_s_rows(problems, s_rows)
        if two_sided == "auto":                     # only where (117) could take it: the floor (180)
            smooth = twosided.may_win(problems, smooth, S)
        T = twosided.two_sided_rows(problems, frames, np.concatenate([smooth, np.flatnonzero(inflect)]))
        if two_sided == "auto":
            T = twosided.keep_least_energy(T, S, len(problems))
        groups.append(T)
    c_count = np.full(len(problems), -1, np.int64)
    c_count[c_rows] = c_cnt
    spirals = Spiral()
    if np.any(spiral):
        L, spirals = _spiral_rows(problems, frames, np.flatnonzero(spiral), all_n)
        groups.append(L)
    rows = _merge(groups)
    ell = frames.ell[rows["problem"]]
    is_s = rows["shape"] == SHAPE_S
    for key, mask in (("z", is_s), ("q0", np.ones(len(ell), bool))):   # unit chord -> world
        _to_world(rows, key, ell, mask, spirals, flag=key != "z")
    chosen = _choose(rows, len(problems), np.isin(rows["problem"], np.setdiff1d(s_rows, T["problem"])))
    del rows["chosen"]
    return Batch(problems, frames, rows, chosen, s_solved, c_count, spirals)


def _choose(rows: dict, num_problems: int, on_device: np.ndarray) -> np.ndarray:
    """`chosen` per row: the minimum-energy ok row of each problem, compared as energy - 2N
    without cancellation where finite (near alpha = 1 the energies are 2N after rounding:
    reference.choice_key).  The S problems' rows (on_device) come chosen by s_family_solve;
    where the host's checks made a chosen row non_finite since, its problem is chosen again
    (the minimum over the remaining ok rows: the others' choices stand).  C and alpha = 1 rows
    by reference.s_choose on the host: a few roots a problem, already here (a device backend's
    s_choose would cost its program's build, 0.07 s on PoCL, for a lexsort of the rows)."""
    key = forms.choice_key(rows["excess"], rows["energy"])
    chosen = rows["chosen"] & on_device
    stale = np.unique(rows["problem"][chosen & (rows["status"] != STATUS["ok"])])
    again = ~on_device | np.isin(rows["problem"], stale)
    chosen &= ~again
    sub = np.flatnonzero(again)
    if len(sub):
        choice = s_choose(rows["problem"][sub], key[sub], rows["status"][sub], num_problems)
        chosen[sub[choice[choice >= 0]]] = True
    return chosen


GEOMETRY_VALUES = 1 << 22        # unit segments and vertices of the rows checked at once


def collapsed_rows(rows: dict, problems: Problems, frames: Frames, r: np.ndarray, shape: np.ndarray) -> None:
    """The ok rows r (S or C by shape; unit chord) whose member's consecutive world vertices
    come within COLLAPSE_ULPS of their coordinates' rounding become non_finite
    (explorer.model.problem.collapsing): a segment 1e-20 of a chord at coordinates ~1, or any
    short one far from the origin.  Only the rows that their end segments cannot clear are
    given (S: SFamily.check, reference.s_root_extras; C: c_clear_of_collapse); members of
    alpha = 1 are checked by explorer.theory.logspiral_rows.  The families (explorer.pipeline.sshape,
    cshape) skip these rows, so a sweep and the API agree; their own check (representable) only
    guards what the rounding differs in."""
    r = np.asarray(r, np.int64)
    if not len(r):
        return
    P = rows["problem"]
    N = problems.N[P[r]]
    for sl in fixed_slices(len(r), int(np.max(N)) + 2, len(r), GEOMETRY_VALUES):
        rr, i, is_s = r[sl], P[r[sl]], shape[sl] == SHAPE_S
        Ni, a = problems.N[i], problems.a[i]
        k = np.arange(int(np.max(Ni)) + 1)[None, :]
        kappa = rows["kappa"][rr][:, None]
        with np.errstate(all="ignore"):
            theta_i = frames.theta0[i] - rows["n"][rr] * rows["kappa"][rr]
            q = np.full((len(rr), k.shape[1]), np.nan)
            s_ = np.flatnonzero(is_s)
            if len(s_):
                qs = forms.s_unit_lengths(rows["delta"][rr[s_]], rows["n"][rr[s_]], Ni[s_], theta_i[s_],
                                        rows["kappa"][rr[s_]], problems.p[i[s_]])
                q[s_, :qs.shape[1]] = qs
            c_ = np.flatnonzero(~is_s)
            if len(c_):
                qc, _ = forms.c_segment_lengths(rows["s"][rr[c_]], np.ones(len(c_)), Ni[c_], frames.theta0[i[c_]],
                                              rows["kappa"][rr[c_]], a[c_])
                q[c_, :qc.shape[1]] = qc
            j = np.where(is_s[:, None], np.abs(k - rows["n"][rr][:, None]), k)
            phi = np.where(is_s[:, None], theta_i[:, None] + j * kappa, frames.theta0[i][:, None] - k * kappa)
            valid = k <= Ni[:, None]
            pts = forms.polyline(np.where(valid, q, 0.0), phi)                 # (73), flat beyond each N
            bad = collapsing(frames.to_world(i, pts), valid) | ~np.all(np.where(valid, q > 0, True), axis=1)
        rows["status"][rr[bad]] = STATUS["non_finite"]


c_clear_of_collapse = forms.c_clear_of_collapse   # C rows that cannot collapse (collapsed_rows): kernels.reference


def _merge(groups: list[dict]) -> dict:
    """The row groups as one set of columns, sorted by problem, then the rows' order.  One
    non-empty group (an S chunk, in s_family_solve's order) is taken as it is, not copied."""
    n = [len(g["problem"]) for g in groups]
    live = [(g, m) for g, m in zip(groups, n) if m] or list(zip(groups, n))[:1]
    out = {}
    for k in ROW_INTS + ROW_FLOATS + ("chosen",):
        dt = _dtype(k)
        fill = False if k == "chosen" else 0 if k in ROW_INTS else np.nan
        cols = [np.asarray(g[k]) if k in g else np.full(m, fill, dt) for g, m in live]
        out[k] = (cols[0] if len(cols) == 1 else np.concatenate(cols)).astype(dt, copy=False) if cols \
            else np.zeros(0, dt)
    p, o = out["problem"], out["order"]
    if len(live) <= 1 and np.all((p[1:] > p[:-1]) | ((p[1:] == p[:-1]) & (o[1:] > o[:-1]))):
        return out                      # one group in order already (an S chunk: s_family_solve's order)
    perm = np.lexsort((o, p))
    return {k: v[perm] for k, v in out.items()}


def _to_world(rows: dict, key: str, ell: np.ndarray, mask: np.ndarray, spirals: dict, flag: bool = True) -> None:
    """Scale a unit-chord length by l where mask (the spiral rows are in world lengths already);
    an overflow makes an ok row non_finite (flag; not for z, which may lie outside the float
    range near alpha = 1 while q0 and the vertices are exact)."""
    mask = mask & ~np.isin(rows["problem"], spirals.problems) if len(spirals) else mask
    with np.errstate(over="ignore", invalid="ignore"):
        v = np.where(mask, rows[key] * ell, rows[key])
    if flag:
        bad = mask & (rows["status"] == STATUS["ok"]) & ~np.isfinite(v) & np.isfinite(rows[key])
        rows["status"] = np.where(bad, STATUS["non_finite"], rows["status"])
    rows[key] = v


# ---------------------------------------------------------------------------------------------
# the API
# ---------------------------------------------------------------------------------------------

def solve_problems(problems, *, backend="numpy", all_n: bool = False, criterion: str = "energy",
                   limits: Limits = Limits(), progress=None, two_sided: str | None = None) -> list:
    """Solve a batch of G1 problems (C- and S-shaped mixed); one Family each, in order.
    limits.max_memory / max_work bound the request (LimitError beyond them); progress(fraction)
    after every kernel slice.  A straight problem (both tangents along the chord) gets its own
    family, empty with status straight_segment; the others are solved.

    Args:
        problems: a sequence of explorer.G1Problem, or the problem columns (explorer.model.problems.Problems).
        backend: a backend id ("numpy", "warp:cpu", "opencl:...", "auto"; `dlac backends`) or a
            backend object (kernels.get_backend).
        all_n: every candidate n of (82), not only those of Lemma 7.1's window.
        criterion: the choice of each family: "energy" (minimum (87)/(89), Sec. 7.2) or "limit"
            (the member nearest the smooth LAC; explorer.pipeline.choose).
        limits: explorer.pipeline.limits.Limits (max_memory, max_work, chunk_segments).
        progress: None, or a callable(fraction) called after every kernel slice.
        two_sided: which two-sided S-dLAC members (docs/two_sided_s.md) the families keep
            (solve_batch; None: "always" for the criteria that measure them, limit and
            two_sided, else "auto"; the energy choice is the same either way).

    Returns:
        A list of explorer.Family, one per problem in order: .solutions, .chosen (None where no
        member is feasible; .reason() says why), .rejected.

    Raises:
        InputError: a problems argument that is not G1 problems, or an invalid problem.
        LimitError: the request's memory or work beyond `limits`.
        BackendError: an unknown backend id or a device that does not start.

    Example:
        >>> import math, explorer
        >>> fams = explorer.solve_problems([
        ...     explorer.G1Problem(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=-2/3, N=39),
        ...     explorer.G1Problem(0, 0, math.radians(60), 1, 0, math.radians(-30), alpha=-2/3, N=39),
        ...     explorer.G1Problem(0, 0, 0.0, 1, 0, 0.0, alpha=-2/3, N=39)])
        >>> [(f.chosen.shape if f.chosen else None, len(f.solutions)) for f in fams]
        [('S', 3), ('C', 1), (None, 0)]
        >>> fams[2].reason()[:34]
        'both tangents lie along the chord:'
    """
    batch = solve_batch(problems, backend, all_n=all_n, every_n=True, limits=limits, with_families=True,
                        progress=progress, straight="skip", two_sided=two_sided or ("always" if criterion in ALWAYS_TWO_SIDED else "auto"))
    return families(batch, all_n=all_n, criterion=criterion)


def solve(x0: float, y0: float, theta0: float, x1: float, y1: float, theta1: float, *,
          alpha: float, N: int, backend="numpy", all_n: bool = False, criterion: str = "energy"):
    """G1 Hermite interpolation by a dLAC (angles in radians; argument order as pyclothoids'
    Clothoid.G1Hermite).  Raises DLACError for bad input; an empty family is not an error
    (Family.reason() says why).

    Args:
        x0, y0, theta0: the start point and its tangent angle (radians).
        x1, y1, theta1: the end point and its tangent angle (radians).
        alpha: the LAC's shape parameter alpha (alpha = 1: the discrete log spiral).
        N: the interior vertices (N + 2 vertices, N + 1 segments), an integer >= 2.
        backend, all_n, criterion: as solve_problems.

    Returns:
        The explorer.Family of the problem: .solutions (explorer.Solution, every feasible member
        and those violating (83)/(84) with their status), .chosen (the criterion's choice, None
        where none is feasible), .rejected and .reason().

    Raises:
        InputError: a value that is not a finite number, N < 2, coinciding end points, or both
            tangents along the chord (the straight segment, no dLAC).
        LimitError: N beyond a 32-bit integer, or the request's memory or work beyond the limits.
        BackendError: an unknown backend id or a device that does not start.

    Example:
        >>> import math, explorer
        >>> fam = explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=-2/3, N=39)
        >>> fam.chosen.shape, fam.chosen.n, len(fam.solutions)
        ('S', 23, 3)
        >>> round(fam.chosen.energy, 6)
        78.260999
        >>> fam.chosen.vertices.shape
        (41, 2)
    """
    pb = G1Problem(x0, y0, theta0, x1, y1, theta1, alpha, N)
    Frame.of(pb)                                      # the straight segment: DLACError
    return solve_problems([pb], backend=backend, all_n=all_n, criterion=criterion)[0]
