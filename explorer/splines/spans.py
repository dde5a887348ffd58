"""The spans of a spline as G1 problems, solved as one batch: cost and end curvatures per pair.

For span i and candidate angles A (at its start point) and B (at its end point), every pair
(A[a], B[b]) is one G1 problem; all spans' pairs are one Problems (columns, no object per
problem) and one call of explorer.pipeline.solve.solve_batch.  From the chosen row of each
problem (Batch.choice(): the minimum-energy feasible member, Sec. 7.2):

  excess   the fairing energy above its least value: (89) minus 2N for S members, and
           (8/N) sinh^2(s/2) = its C analogue minus 2N for C members.  Both are >= 0 and 0
           exactly for a circular arc (q_k constant); infeasible pairs cost inf.
  c0, c1   the discrete curvature (Remark 5.1) (2/q) tan(kappa/2) on the first segment q_0
           and on the last segment q_N, signed counter-clockwise positive in the world frame.
  ci       S members: |curvature| on the segments beside the inflection edge n (q_(n-1) =
           q_(n+1) = z (1 + delta)^(1/a)); the curvature jumps by 2 ci across that edge.

End segments from the rows: S members q_k = z (|k - n| + delta)^(1/a) (78), so q_0 = z (n +
delta)^(1/a) (the row's q0) and q_N = z (N - n + delta)^(1/a); C members q_N = beta q_0.
The sign: in the paper frame a C member turns clockwise by kappa at every vertex ((71), the
tangent theta0 - k kappa), an S member by -kappa before its inflection edge n and by +kappa
after it (Sec. 7.2); the frame mirrors the world across the chord where frames_of sets
`mirror`, which flips every turn.  With s = -1 where mirrored, +1 else:
  C:  c0 = -s (2/q_0) tan(kappa/2),  c1 = -s (2/q_N) tan(kappa/2)
  S:  c0 = -s (2/q_0) tan(kappa/2),  c1 = +s (2/q_N) tan(kappa/2)
as explorer.pipeline.sshape / cshape sign Solution.curvature.

A pair whose tangent lies along its chord (normalised angle 0: no C member exists, and with
both along it the straight segment) is infeasible without being solved.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kernels.status import STATUS

from ..model.problem import frames_of
from ..model.problems import Problems
from ..pipeline.solve import SHAPE_S, solve_batch

CHORD_TOL = 1e-12          # |normalised tangent| below this: along the chord (infeasible, not solved)


@dataclass
class Pairs:
    """Per span j of a request: tables over its candidate pairs, shape (len(A_j), len(B_j))."""
    excess: list            # float, inf where infeasible
    c0: list                # curvature on q_0 (world, 1/length), 0 where infeasible
    c1: list                # curvature on q_N
    branch: list            # int64 code of the chosen member's branch (shape, n, root, end signs), -1 infeasible
    param: list             # the member's smooth parameter: s = a log(beta) (C), log(delta) (S)
    ci: list                # S: |curvature| beside the inflection edge (0 for C)
    solved: int             # problems sent to the pipeline
    branches: list | None = None    # per span: the branches feasible at every pair, or None (see below)


@dataclass
class Branch:
    """One branch (shape, n, root rank, end signs) of a span with a member at every candidate
    pair: its member's tables (the chosen member is the valid branch of least excess)."""
    code: int
    excess: np.ndarray
    c0: np.ndarray
    c1: np.ndarray
    param: np.ndarray
    ci: np.ndarray

    @property
    def shape(self) -> int:
        return self.code >> 42

    @property
    def n(self) -> int:
        return (self.code >> 22) & ((1 << 20) - 1)


def pair_columns(points: np.ndarray, span_start: np.ndarray, span_end: np.ndarray, N: np.ndarray,
                 A: list, B: list):
    """Columns of every (span, a, b) pair, spans in order, a slowest: (span, a, b, x0, y0, t0, x1, y1, t1, N)."""
    la = np.array([len(a) for a in A], np.int64)
    lb = np.array([len(b) for b in B], np.int64)
    sizes = la * lb
    span = np.repeat(np.arange(len(A)), sizes)
    if not len(A):
        ai, bi, t0, t1 = np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0)
    else:                                   # pair k of span j: a = k // len(b), b = k % len(b)
        k = np.arange(len(span)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
        width = lb[span]
        ai, bi = k // width, k % width
        t0 = np.concatenate([np.asarray(a, float).ravel() for a in A])[np.repeat(np.cumsum(la) - la, sizes) + ai]
        t1 = np.concatenate([np.asarray(b, float).ravel() for b in B])[np.repeat(np.cumsum(lb) - lb, sizes) + bi]
    p0, p1 = points[span_start[span]], points[span_end[span]]
    return span, ai, bi, sizes, p0, p1, t0, t1, N[span]


def root_rank(rows: dict) -> np.ndarray:
    """Each row's rank among the roots of its problem's candidate (S: its n; C: the problem)."""
    m = len(rows["problem"])
    if not m:
        return np.zeros(0, np.int64)
    new = np.ones(m, bool)
    new[1:] = (rows["problem"][1:] != rows["problem"][:-1]) | (rows["n"][1:] != rows["n"][:-1])
    first = np.maximum.accumulate(np.where(new, np.arange(m), 0))
    return np.arange(m) - first


def end_curvatures(batch, rows_idx: np.ndarray, problem: np.ndarray):
    """(excess, c0, c1, branch, param, ci) of the rows `rows_idx` of `problem` (see the module
    doc).  The branch code: shape, S's n, the root's order, the signs of c0 and c1.  ci: an S
    member's |curvature| on the segments n - 1 and n + 1 beside its inflection edge (q = z (1 +
    delta)^(1/a), (78)); its curvature jumps by 2 ci across the edge (0 for C members)."""
    r = batch.rows
    shape = r["shape"][rows_idx]
    N = batch.problems.N[problem]
    a = batch.problems.a[problem]
    kappa, q0, z, n, delta, beta = (r[k][rows_idx] for k in ("kappa", "q0", "z", "n", "delta", "beta"))
    is_s = shape == SHAPE_S
    sg = batch.frames.sign[problem]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        qN = np.where(is_s, z * (N - n + delta) ** (1.0 / a), beta * q0)
        t = 2.0 * np.tan(0.5 * kappa)
        c0 = -sg * t / q0
        c1 = np.where(is_s, sg, -sg) * t / qN
        excess = r["energy"][rows_idx] - 2.0 * N
        ci = np.where(is_s, t / (z * (1.0 + delta) ** (1.0 / a)), 0.0)
    branch = ((shape * (1 << 20) + np.where(is_s, n, 0)) * (1 << 20) + root_rank(r)[rows_idx]) * 4 \
        + 2 * (c0 > 0) + (c1 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        param = np.where(is_s, np.log(delta), r["s"][rows_idx])
    return excess, c0, c1, branch, param, ci


def solve_pairs(points: np.ndarray, span_start: np.ndarray, span_end: np.ndarray, N: np.ndarray,
                alpha: float, A: list, B: list, backend, branches: bool = False) -> Pairs:
    """Every candidate pair of every span, one batch.  branches: also every branch of a span
    with a feasible member at all its pairs (Pairs.branches[j]; None where the chosen member of
    some pair is on a branch that is not)."""
    span, ai, bi, sizes, p0, p1, t0, t1, Ns = pair_columns(points, span_start, span_end, N, A, B)
    total = len(span)
    excess = np.full(total, np.inf)
    c0, c1 = np.zeros(total), np.zeros(total)
    branch = np.full(total, -1, np.int64)
    param = np.full(total, np.nan)
    ci = np.zeros(total)
    every = None
    send, batch, got = _solve_chosen(p0, p1, t0, t1, alpha, Ns, backend)
    if len(send):
        dst, e, k0, k1, br, pa, kin = got[:7]
        excess[dst], c0[dst], c1[dst], branch[dst] = np.maximum(e, 0.0), k0, k1, br
        param[dst] = pa
        ci[dst] = kin
        if branches:
            every = _branches(batch, send, span, sizes, branch)
    ends = np.cumsum(sizes).tolist()
    shapes = [(len(a), len(b)) for a, b in zip(A, B)]
    split = lambda v: [v[e - n:e].reshape(s) for e, n, s in zip(ends, sizes.tolist(), shapes)]  # noqa: E731
    return Pairs(split(excess), split(c0), split(c1), split(branch), split(param), split(ci), len(send),
                 None if every is None else [
                     None if b is None else [Branch(k, *(v.reshape(sh) for v in vals)) for k, vals in b]
                     for b, sh in zip(every, shapes)])


def _branches(batch, send, span, sizes, chosen_code):
    """Per span: [(code, (excess, c0, c1, param, ci))] of the branches with a feasible member at
    every pair, flat in pair order; None where a pair's chosen branch is not among them.  (S
    members outside Lemma 7.1's range (85) are not solved: their roots need the bracketing grid,
    some hundred times the work of the others, so a branch that leaves (85) inside the window
    makes the span not smooth.)"""
    r = batch.rows
    rows = np.flatnonzero(r["status"] == STATUS["ok"])
    prob = r["problem"][rows]
    e, k0, k1, br, pa, kin = end_curvatures(batch, rows, prob)
    good = (np.isfinite(e) & np.isfinite(k0) & np.isfinite(k1) & np.isfinite(pa) & (k0 != 0) & (k1 != 0)
            & np.isfinite(kin) & ((br >> 42 != SHAPE_S) | (kin > 0)))
    rows, prob, e, k0, k1, br, pa, kin = (v[good] for v in (rows, prob, e, k0, k1, br, pa, kin))
    pair = send[prob]
    first = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    K = len(sizes)
    codes, ci = np.unique(br, return_inverse=True)          # (span, branch) keys, every span at once
    nc = max(len(codes), 1)
    key = span[pair] * nc + ci
    order = np.argsort(key, kind="stable")
    ukey, start, count = np.unique(key[order], return_index=True, return_counts=True)
    full = count == sizes[ukey // nc]                        # a member at every pair of its span
    at = np.minimum(np.searchsorted(codes, chosen_code), nc - 1)
    mine = (codes[at] == chosen_code) if len(codes) else np.zeros(len(chosen_code), bool)
    mine &= np.isin(span * nc + at, ukey[full])              # the chosen branch is one of them
    smooth = np.bincount(span[~mine], minlength=K) == 0
    out = [[] if smooth[j] else None for j in range(K)]
    e = np.maximum(e, 0.0)
    take = np.flatnonzero(full & smooth[ukey // nc])
    if not len(take):
        return out
    js, cnt = ukey[take] // nc, count[take]         # every taken branch's rows at once: its table
    at0 = np.cumsum(cnt) - cnt                      # u fills big[at0[u]:at0[u] + count[u]]
    idx = order[np.repeat(start[take] - at0, cnt) + np.arange(int(cnt.sum()))]
    dest = np.repeat(at0 - first[js], cnt) + pair[idx]
    big = np.empty((5, int(cnt.sum())))
    for r, v in enumerate((e, k0, k1, pa, kin)):
        big[r, dest] = v[idx]
    for t, (j, u) in enumerate(zip(js.tolist(), take)):
        out[j].append((int(codes[ukey[u] % nc]), list(big[:, at0[t]:at0[t] + cnt[t]])))
    return out


def end_ratios(batch, rows_idx: np.ndarray, problem: np.ndarray):
    """(u0, u1) = ((q_1 / q_0)^a, (q_(N-1) / q_N)^a) of the rows: C members by (74), q_n^a =
    ((N - n) q_0^a + n q_N^a) / N with q_N = beta q_0; S members by (78), q_k^a = z^a (|k - n| +
    delta).  docs/spline.md (141): the end is natural where u = 3."""
    r = batch.rows
    N = batch.problems.N[problem].astype(float)
    a = batch.problems.a[problem]
    is_s = r["shape"][rows_idx] == SHAPE_S
    n, delta, beta = (r[k][rows_idx] for k in ("n", "delta", "beta"))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        ba = beta ** a
        u0 = np.where(is_s, (np.abs(1 - n) + delta) / (n + delta), (N - 1 + ba) / N)
        u1 = np.where(is_s, (np.abs(N - 1 - n) + delta) / (N - n + delta), (1 + (N - 1) * ba) / (N * ba))
    return u0, u1


def solve_flat(points: np.ndarray, span_start: np.ndarray, span_end: np.ndarray, N: np.ndarray, alpha: float,
               span: np.ndarray, t0: np.ndarray, t1: np.ndarray, backend, ratios: bool = False):
    """Problems given flat: problem k is span span[k] with tangents (t0[k], t1[k]); one batch.
    Returns (excess, c0, c1, ci, branch), flat (excess inf, branch -1 and the others 0 where
    infeasible), as solve_pairs makes its tables, without a per-span list; ratios: also (u0, u1)
    of end_ratios (nan where infeasible)."""
    p0, p1 = points[span_start[span]], points[span_end[span]]
    total = len(span)
    excess, c0, c1, ci = np.full(total, np.inf), np.zeros(total), np.zeros(total), np.zeros(total)
    code = np.full(total, -1, np.int64)
    u0, u1 = np.full(total, np.nan), np.full(total, np.nan)
    send, batch, got = _solve_chosen(p0, p1, t0, t1, alpha, N[span], backend)
    if not len(send):
        return (excess, c0, c1, ci, code) + ((u0, u1) if ratios else ())
    dst, e, k0, k1, br, _, kin = got[:7]
    excess[dst], c0[dst], c1[dst], ci[dst] = np.maximum(e, 0.0), k0, k1, kin
    code[dst] = br >> 2                         # shape, n, root (the end signs dropped)
    if ratios:
        u0[dst], u1[dst] = end_ratios(batch, got[7], got[8])
        return excess, c0, c1, ci, code, u0, u1
    return excess, c0, c1, ci, code


def solve_coded(points: np.ndarray, span_start: np.ndarray, span_end: np.ndarray, N: np.ndarray, alpha: float,
                span: np.ndarray, t0: np.ndarray, t1: np.ndarray, backend, want: np.ndarray):
    """As solve_flat(..., ratios=True), each problem's member the one on branch want[k] (shape,
    n, root: solve_flat's code), not the chosen one, where want[k] >= 0 (infeasible where the
    problem has no ok member on that branch).  Returns (excess, c0, c1, ci, code, u0, u1)."""
    p0, p1 = points[span_start[span]], points[span_end[span]]
    total = len(span)
    out = [np.full(total, np.inf)] + [np.zeros(total) for _ in range(3)] + [np.full(total, -1, np.int64)] \
        + [np.full(total, np.nan) for _ in range(2)]
    send, batch, got = _solve_chosen(p0, p1, t0, t1, alpha, N[span], backend)
    if not len(send):
        return tuple(out)
    r = batch.rows
    rows = np.flatnonzero(r["status"] == STATUS["ok"])
    prob = r["problem"][rows]
    e, k0, k1, br, _, kin = end_curvatures(batch, rows, prob)
    code = br >> 2
    w = want[send][prob]
    chosen = np.zeros(len(r["problem"]), bool)
    chosen[got[7]] = True
    pick = np.where(w >= 0, code == w, chosen[rows])
    pick &= np.isfinite(e) & np.isfinite(k0) & np.isfinite(k1) & (k0 != 0) & (k1 != 0) & np.isfinite(kin)
    sel = np.flatnonzero(pick)
    _, first = np.unique(prob[sel], return_index=True)
    sel = sel[first]
    dst = send[prob[sel]]
    u0, u1 = end_ratios(batch, rows[sel], prob[sel])
    for arr, v in zip(out, (np.maximum(e[sel], 0.0), k0[sel], k1[sel], kin[sel], code[sel], u0, u1)):
        arr[dst] = v
    return tuple(out)


def coded_choice(batch, codes: np.ndarray) -> np.ndarray:
    """Per problem the row of its member on branch codes[i] (solve_flat's code) where codes[i] >= 0
    and one is ok, else the chosen row (Batch.choice())."""
    out = batch.choice()
    r = batch.rows
    rows = np.flatnonzero(r["status"] == STATUS["ok"])
    if not len(rows):
        return out
    prob = r["problem"][rows]
    _, _, _, br, _, _ = end_curvatures(batch, rows, prob)
    hit = (br >> 2) == np.asarray(codes)[prob]
    sel = rows[hit]
    _, first = np.unique(prob[hit], return_index=True)
    out[prob[hit][first]] = sel[first]
    return out


def _solve_chosen(p0, p1, t0, t1, alpha, Ns, backend):
    """The problems p0 (t0) -> p1 (t1) whose tangents both leave the chord, one solve_batch:
    (their indices `send`, the Batch, (dst, excess, c0, c1, branch, param, ci) of those whose
    chosen member is ok with finite, nonzero end curvatures; dst indexes the inputs))."""
    fr = frames_of(p0[:, 0], p0[:, 1], t0, p1[:, 0], p1[:, 1], t1)
    send = np.flatnonzero((np.abs(fr.theta0) > CHORD_TOL) & (np.abs(fr.theta1) > CHORD_TOL))
    if not len(send):
        return send, None, None
    pb = Problems.of(x0=p0[send, 0], y0=p0[send, 1], theta0=t0[send], x1=p1[send, 0], y1=p1[send, 1],
                     theta1=t1[send], alpha=alpha, N=Ns[send], validate=False)
    batch = solve_batch(pb, backend)
    choice = batch.choice()
    has = np.flatnonzero(choice >= 0)
    e, k0, k1, br, pa, kin = end_curvatures(batch, choice[has], has)
    ok = (np.isfinite(e) & np.isfinite(k0) & np.isfinite(k1) & np.isfinite(pa) & (k0 != 0) & (k1 != 0)
          & np.isfinite(kin) & (batch.rows["status"][choice[has]] == STATUS["ok"]))
    return send, batch, (send[has[ok]], e[ok], k0[ok], k1[ok], br[ok], pa[ok], kin[ok], choice[has[ok]], has[ok])
