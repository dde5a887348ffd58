"""The G2 polish: the joints' curvature jumps, and the natural ends' conditions, driven to zero.

After the search (which weighs the jumps by w, explorer.spline.search) the tangents are moved
by Newton's method on the equations (docs/spline.md (140)-(144))

    F_j(phi) = L (c0_(j) - c1_(j-1)) = 0             every joint j            (140)
    F_s(phi) = (3 - u0) / 2 = 0                      a natural start          (142)
    F_e(phi) = (3 - u1) / 2 = 0                      a natural end            (143)

with u0 = (q_1 / q_0)^a of the first span and u1 = (q_(N-1) / q_N)^a of the last
(explorer.spline.spans.end_ratios).  Clamped ends are fixed tangents; with natural or clamped
ends the system is square (one equation a free tangent), with a free end it has fewer equations
than unknowns and each step is the least-norm one (144), so the tangents move as little as G2
needs and the energy stays at the search's minimum to second order.  Every span's residual
inputs at its pair and its four neighbours (step eps: central differences, one-sided beside a
branch's edge) are one batch with the line
search's trials (t = 1, 1/4, ..., 1/1024): one solve_batch call an iteration.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..model.problem import wrap_angles
from .spans import solve_coded, solve_flat

STEPS = 0.25 ** np.arange(6)
STALL = 4                   # a start stops after this many iterations in a row that cut |F| by < 10 %
STENCIL = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def _diff(T, ok, p: int, m: int, eps: float) -> np.ndarray:
    """d/dx at column 0 from columns p (+eps) and m (-eps): central where both are feasible,
    one-sided where one is (a span at the edge of its branch), nan where neither."""
    with np.errstate(invalid="ignore"):
        central = (T[:, p] - T[:, m]) / (2 * eps)
        fwd = (T[:, p] - T[:, 0]) / eps
        bwd = (T[:, 0] - T[:, m]) / eps
    return np.where(ok[:, p] & ok[:, m], central, np.where(ok[:, p], fwd, np.where(ok[:, m], bwd, np.nan)))


class State:
    """F and its Jacobian (sparse, equations x points) at one set of tangents."""

    def __init__(self, spec, phi, vals, eps: float, ends: tuple):
        ex, c0, c1, u0, u1 = vals                       # each (K, 5): the stencil's columns
        K = spec.span_count
        s0, s1 = spec.span_points()
        L = float(np.mean(spec.chords()))
        self.phi = phi
        j = np.arange(spec.point_count) if spec.closed else np.arange(1, spec.point_count - 1)
        into, out = (j - 1) % K, j % K
        ok = np.isfinite(ex)
        d = lambda T: (_diff(T, ok, 1, 2, eps), _diff(T, ok, 3, 4, eps))  # noqa: E731
        self.finite = bool(np.all(ok[:, 0]))
        (c0a, c0b), (c1a, c1b) = d(c0), d(c1)
        F = [L * (c0[out, 0] - c1[into, 0])]
        rows = np.arange(len(j))
        R = [rows, rows, rows]
        C = [s0[into], j, s1[out]]
        V = [-L * c1a[into], L * (c0a[out] - c1b[into]), L * c0b[out]]
        m = len(j)
        if not spec.closed:
            if ends[0] == "natural":
                (ua, ub) = d(u0)
                F.append([(3.0 - u0[0, 0]) / 2.0])
                R += [[m], [m]]
                C += [[s0[0]], [s1[0]]]
                V += [[-ua[0] / 2.0], [-ub[0] / 2.0]]
                m += 1
            if ends[1] == "natural":
                (ua, ub) = d(u1)
                F.append([(3.0 - u1[-1, 0]) / 2.0])
                R += [[m], [m]]
                C += [[s0[-1]], [s1[-1]]]
                V += [[-ua[-1] / 2.0], [-ub[-1] / 2.0]]
                m += 1
        self.F = np.concatenate([np.asarray(f, float) for f in F])
        self.jac = sp.csr_matrix((np.concatenate([np.asarray(v, float) for v in V]),
                                  (np.concatenate([np.asarray(r) for r in R]),
                                   np.concatenate([np.asarray(c) for c in C]))), shape=(m, spec.point_count))
        good = self.finite and np.all(np.isfinite(self.F)) and np.all(np.isfinite(self.jac.data))
        self.norm = float(np.linalg.norm(self.F)) if good else math.inf
        self.energy = float(np.sum(ex[:, 0]))


def probe(spec, be, phis: np.ndarray, eps: float, ends: tuple, codes=None):
    """The States of T sets of tangents (phis (T, P)), one batch; (states, problems).  codes:
    (T, K) each span's branch (explorer.spline.spans.solve_coded; -1: the chosen member), None:
    the chosen members."""
    T, K = len(phis), spec.span_count
    s0, s1 = spec.span_points()
    t0 = phis[:, s0][:, :, None] + eps * STENCIL[None, None, :, 0]
    t1 = phis[:, s1][:, :, None] + eps * STENCIL[None, None, :, 1]
    span = np.broadcast_to(np.arange(K)[None, :, None], t0.shape).ravel()
    a, b = wrap_angles(t0.ravel()), wrap_angles(t1.ravel())
    if codes is None:
        ex, c0, c1, _, code, u0, u1 = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, span, a, b, be, ratios=True)
    else:
        want = np.broadcast_to(np.asarray(codes)[:, :, None], t0.shape).ravel()
        ex, c0, c1, _, code, u0, u1 = solve_coded(spec.points, s0, s1, spec.N, spec.alpha, span, a, b, be, want)
    vals = [v.reshape(T, K, len(STENCIL)) for v in (ex, c0, c1, u0, u1)]
    code = code.reshape(T, K, len(STENCIL))
    states = [State(spec, phis[t], [v[t] for v in vals], eps, ends) for t in range(T)]
    for t, st in enumerate(states):
        st.codes = code[t, :, 0]
    return states, len(span)


def _step(st, fi: np.ndarray, max_step: float):
    """Newton's step for the free tangents fi: J dx = -F, least norm (144) where J is wide."""
    A = st.jac[:, fi]
    try:
        if A.shape[0] == A.shape[1]:
            dx = -spsolve(A.tocsc(), st.F)
        else:
            AAt = (A @ A.T).tocsc()
            dx = -(A.T @ spsolve(AAt + 1e-14 * sp.identity(AAt.shape[0], format="csc"), st.F))
    except (RuntimeError, ValueError):
        return None
    dx = np.asarray(dx, float).ravel()
    if not np.all(np.isfinite(dx)):
        return None
    size = float(np.max(np.abs(dx), initial=0.0))
    if size > max_step:
        dx *= max_step / size
    step = np.zeros_like(st.phi)
    step[fi] = dx
    return step


def polish(spec, be, phis: np.ndarray, ends: tuple = ("free", "free"), *, codes=None, tol: float = 1e-12,
           eps: float = 1e-7, max_iter: int = 30, max_step: float = 0.2):
    """Newton on F = 0 from T starts at once (phis (T, P), codes (T, K) or None); returns the
    final States (one a start: .phi, .norm = |F|_2, .energy, .codes) and the problems solved.

    Each iteration is one batch: every live start's trials phi + t dx (t in STEPS) with their
    stencils; a start takes its trial of least |F| and stops when |F| <= tol, when none lowers
    it, or after STALL iterations in a row that each cut |F| by less than a tenth."""
    phis = np.atleast_2d(np.asarray(phis, float))
    T, K = phis.shape[0], spec.span_count
    cd = None if codes is None else np.broadcast_to(np.asarray(codes, np.int64), (T, K))
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    fi = np.flatnonzero(free)
    states, solved = probe(spec, be, phis, eps, ends, cd)
    live = [t for t in range(T) if math.isfinite(states[t].norm) and len(fi)]
    slow = np.zeros(T, np.int64)             # iterations in a row that cut |F| by less than 1/10
    for _ in range(max_iter):
        steps = {}
        for t in live:
            if states[t].norm > tol:
                step = _step(states[t], fi, max_step)
                if step is not None:
                    steps[t] = step
        if not steps:
            break
        who = list(steps)
        trial_phi = np.concatenate([states[t].phi[None] + STEPS[:, None] * steps[t][None] for t in who])
        trial_codes = None if cd is None else np.repeat(cd[who], len(STEPS), axis=0)
        trials, n = probe(spec, be, trial_phi, eps, ends, trial_codes)
        solved += n
        live = []
        for i, t in enumerate(who):
            mine = trials[i * len(STEPS):(i + 1) * len(STEPS)]
            k = int(np.argmin([m.norm for m in mine]))
            if mine[k].norm < states[t].norm:
                slow[t] = slow[t] + 1 if mine[k].norm > 0.9 * states[t].norm else 0
                states[t] = mine[k]
                if slow[t] < STALL:           # Newton on a smooth branch cuts |F| far faster
                    live.append(t)
    return states, solved


def alternatives(spec, st, shifts=(-2, -1, 1, 2)) -> np.ndarray:
    """Branch codes to start the polish from: the state's own, and for each S span the same with
    its inflection edge n moved by each of `shifts` (another member of the span's family, where
    the minimum-energy one leaves no G2 solution nearby).  (T, K)."""
    from ..pipeline.solve import SHAPE_S
    base = np.asarray(st.codes, np.int64)
    out = [base]
    for j in range(spec.span_count):
        c = int(base[j])
        if c < 0 or (c >> 40) != SHAPE_S:
            continue
        n = (c >> 20) & ((1 << 20) - 1)
        for d in shifts:
            if 0 <= n + d <= int(spec.N[j]):
                alt = base.copy()
                alt[j] = (((c >> 40) << 20) + n + d) << 20         # root rank 0 of that n
                out.append(alt)
    return np.array(out)


def starts(spec, phi: np.ndarray) -> np.ndarray:
    """The polish's starts: the search's tangents and, for each natural end, the same with that
    end's tangent mirrored from its neighbour's about the end chord (a circular end span: a C
    member, the only kind whose end can be natural, (141))."""
    out = [phi]
    if spec.closed or "natural" not in spec.ends:
        return np.array(out)
    alt = phi.copy()
    P = spec.points
    for k, (i, j) in enumerate(((0, 1), (len(P) - 1, len(P) - 2))):
        if spec.ends[k] == "natural":
            d = P[j] - P[i] if k == 0 else P[i] - P[j]
            A = math.atan2(d[1], d[0])
            alt[i] = 2.0 * A - phi[j]
    return np.array(out + [wrap_angles(alt)])


SCATTER = (1e-3, 1e-2)      # radians: the spreads of the random starts (half the starts each)


def _attempt(spec, be, S: np.ndarray, tol: float):
    """Polish from the starts S, each on the branches of its members; (G2 states, all final
    states, problems)."""
    first, solved = probe(spec, be, S, 1e-7, spec.ends)
    ok = [i for i, st in enumerate(first) if math.isfinite(st.norm)]
    if not ok:
        return [], [], solved
    fin, n = polish(spec, be, S[ok], spec.ends, codes=np.array([first[i].codes for i in ok]), tol=tol)
    return [st for st in fin if st.norm <= tol], fin, solved + n


def stage(spec, be, phi: np.ndarray, tol: float, scatter: int = 0):
    """The polish after the search: (tangents, branch codes or None, |F|, problems, note).  From
    each start (`starts`; where none reaches G2, then `scatter` random starts near phi, seeded)
    the polish keeps every span on the branch (shape, n, root) of its member there; the start
    that reaches |F| <= tol with the least energy gives the spline's tangents and members, else
    the search's stand (the note says so)."""
    good, fin, solved = _attempt(spec, be, starts(spec, phi), tol)
    if not good and scatter:
        rng = np.random.default_rng(0)
        spread = np.repeat(SCATTER, -(-scatter // len(SCATTER)))[:scatter, None]
        S = wrap_angles(phi[None] + spread * rng.standard_normal((scatter, spec.point_count)))
        S[:, list(spec.fixed)] = phi[list(spec.fixed)]
        good, more, n = _attempt(spec, be, S, tol)
        fin, solved = fin + more, solved + n
    if good:
        best = min(good, key=lambda st: st.energy)
        return best.phi, best.codes, best.norm, solved, f"; G2 polish: |F| = {best.norm:.2g}"
    least = min((st.norm for st in fin), default=math.inf)
    (st0,), n = probe(spec, be, phi[None], 1e-7, spec.ends)
    return phi, None, st0.norm, solved + n, (f"; G2 polish: not reached (|F| = {least:.2g} at best: a span's "
                                             f"branch ends before the joints match), the search's tangents kept")
