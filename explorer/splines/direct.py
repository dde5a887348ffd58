"""search = "direct": the G2 spline solved for directly, without the grid search.

The default call's result is the G2 state (explorer.splines.g2); this solves its equations from
the start estimates, every iteration ONE span_values batch (every span at its pair and a stencil
of neighbours, for every trial of the line search and every configuration at once; a second one
where the second-order correction (174) applies), docs/spline.md (160)-(176):

  * a free end: the end tangent is the one of least fairing energy on the G2 states, the
    Lagrange conditions (161)/(162)

        grad X(phi) - A(phi)^T lam = 0,    F(phi) = 0

    (X the spans' excess energies, F the equations of g2.py, A = dF/dphi, lam one multiplier an
    equation), solved by SQP on (phi, lam): the Newton matrix (163) with the Hessian of the
    Lagrangian from a 3 x 3 stencil a span (164), regularised to positive curvature (168); the
    trial of the exact penalty X + mu |F|_1 with sufficient decrease (169), mu above the
    multipliers (170); a second-order correction where no full step passes (174).  From the
    cubic spline's tangents (171) (the circle's first where they see no inflection), on the
    configurations (172) - the paper's members and two-sided S spans (145) where the data
    inflect - all at once; the converged one of least X (173), its edges then following (149).
    The edges follow (149) once during the solve, near its end (177); after a full step the full
    trial alone (178); the two-sided roots followed from the state's (179).
  * natural / clamped ends, and closed splines: the system (140)/(142)/(143) is square; it is
    explorer.splines.g2.stage from the circle tangents, then from the cubic's, then the solve
    above on (172)'s configurations (176).

Each span stays on the branch of its configuration (explorer.splines.spans.solve_coded; a
two-sided span's stencil by the secant of explorer.splines.twolocal, (175)).  `direct` reports
whether it converged; explorer.splines.solve falls back to the grid search and the polish where
it did not.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..model.splinespec import DEFAULT_WEIGHT
from .g2 import TWO, polish, span_values, stage, two_code, two_parts
from .search import joint_spans

STENCIL9 = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1],
                     [2, 0], [-2, 0], [0, 2], [0, -2]], float)     # the 3 x 3 stencil and +-2 on the axes
EPS = 1e-4                  # its step (radians): truncation eps^4 of the gradients against rounding / eps (164)
DENSE = 64                  # Newton matrices up to this size are solved dense (BLAS threads: slow beyond)
GTOL = 1e-9                 # |grad X - A^T lam| / (1 + |grad X|) at a converged free end
TRIALS = np.array([2.0, 1.0, 0.5, 0.25, 0.25 ** 2, 0.25 ** 4])   # the line search's t (2: one extrapolation)
FULL = 1                    # TRIALS[FULL] = 1
PENALTY = 1.5               # mu of (169) at least this x |lam + dlam|_inf (170)
QUAD = 0.01                 # a full step that cuts (165) by this factor is taken (Newton's quadratic phase)
DROP = 2.0                  # a start still iterating with X above DROP x a converged start's X + 1 stops
SOC = 3                     # the trials t = 2, 1, 1/2 get a second-order correction where none is taken (174)
ARMIJO = 1e-4               # sufficient decrease of the merit (169)
CURV = 1e-8                 # the step's least curvature, relative to the largest |diagonal| of H (168)
TAU0 = 1e-4                 # the first regularisation, relative to it; then x 10
LOCAL = 0.81                # ... or, where no trial decreases it, one that cuts |r|^2 + |F|^2 by this factor (165)
FTIGHT = 1e-3               # |F| <= this x g2_tol ends the solve (one Newton step past g2_tol: jumps at rounding)
FEW = 4                     # beyond this many choices only the least-excess configuration (long rows)
CONFIGS = 8                 # free-end configurations (172) at most
EDGE_ROUNDS = 3             # re-solves after (149) moved a two-sided edge
TAUS = 12                   # regularisations tried at most
EDGE_AT = 1e-3              # |F| and |r| / (1 + |grad X|) at which the two-sided edges follow (149) during the solve (177)


def _derivs(Q: np.ndarray, eps: float):
    """Value, gradient (a, b) and Hessian (aa, bb, ab) of a span quantity from its stencil (T, K,
    13): the gradient by fourth-order central differences, the Hessian second-order (164)."""
    q0 = Q[..., 0]
    with np.errstate(invalid="ignore", over="ignore"):      # inf - inf: an infeasible neighbour (nan, not used)
        qa = (8 * (Q[..., 1] - Q[..., 2]) - (Q[..., 9] - Q[..., 10])) / (12 * eps)
        qb = (8 * (Q[..., 3] - Q[..., 4]) - (Q[..., 11] - Q[..., 12])) / (12 * eps)
        qaa = (Q[..., 1] - 2 * q0 + Q[..., 2]) / eps ** 2
        qbb = (Q[..., 3] - 2 * q0 + Q[..., 4]) / eps ** 2
        qab = (Q[..., 5] - Q[..., 6] - Q[..., 7] + Q[..., 8]) / (4 * eps ** 2)
    return q0, qa, qb, qaa, qbb, qab


class Terms:
    """The equations of g2.py as sums of span quantities: F_e = const_e + sum coef x Q[span, kind]
    (kind 1: c0, 2: c1, 3: u0, 4: u1 of span_values), (140), (142), (143)."""

    def __init__(self, spec):
        K, P = spec.span_count, spec.point_count
        L = float(np.mean(spec.chords()))
        j = np.arange(P) if spec.closed else np.arange(1, P - 1)
        into, out = (j - 1) % K, j % K
        m = len(j)
        eq = [np.arange(m), np.arange(m)]
        span, kind, coef = [out, into], [np.full(m, 1), np.full(m, 2)], [np.full(m, L), np.full(m, -L)]
        const = [np.zeros(m)]
        if not spec.closed:
            for k, (sp_, kd) in enumerate(((0, 3), (K - 1, 4))):
                if spec.ends[k] == "natural":
                    eq.append([m])
                    span.append([sp_])
                    kind.append([kd])
                    coef.append([-0.5])
                    const.append([1.5])
                    m += 1
        cat = lambda v, t: np.concatenate([np.asarray(x, t) for x in v])  # noqa: E731
        self.eq, self.span, self.kind, self.coef = cat(eq, np.int64), cat(span, np.int64), cat(kind, np.int64), \
            cat(coef, float)
        self.const = cat(const, float)
        self.m = m


class KKT:
    """The Lagrange residuals (161)/(162) at one set of tangents and multipliers; `step` builds
    their Newton matrix (163) (most trial states only give the merit)."""

    def __init__(self, spec, terms: Terms, phi, lam, vals, fi, eps):
        s0, s1 = spec.span_points()
        P = spec.point_count
        D = [np.stack(_derivs(v, eps)) for v in vals]       # excess, c0, c1, u0, u1: (6, K) each
        bad = not np.all(np.isfinite(np.stack(D[:3])))
        if bad:
            D = [np.where(np.isfinite(d), d, 0.0) for d in D]
        self.phi, self.lam, self.fi, self.P = phi, lam, fi, P
        X = D[0]
        self.vals = vals                # the stencil values (164), for a change of two-sided edges (177)
        self.roots = None               # the two-sided centres' roots theta_I (K,), nan elsewhere (179)
        self.energy = float(np.sum(X[0]))
        t = terms
        Q = np.stack(D)[t.kind, :, t.span] * t.coef[:, None]        # (terms, 6): the terms' coef x derivatives
        self.F = t.const + np.bincount(t.eq, Q[:, 0], minlength=t.m)
        cols = np.concatenate([s0[t.span], s1[t.span]])
        g = np.bincount(s0, X[1], minlength=P) + np.bincount(s1, X[2], minlength=P)
        Atl = np.bincount(cols, np.concatenate([Q[:, 1], Q[:, 2]]) * np.concatenate([lam[t.eq], lam[t.eq]]),
                          minlength=P)
        self.r = (g - Atl)[fi]
        self.g = g[fi]
        self.gnorm = float(np.linalg.norm(self.g))
        self._parts = (s0, s1, t, Q, X, cols)
        ok = not bad and np.all(np.isfinite(self.F)) and np.all(np.isfinite(self.r))
        self.fnorm = float(np.linalg.norm(self.F)) if ok else math.inf
        self.rnorm = float(np.linalg.norm(self.r)) / (1.0 + self.gnorm) if ok else math.inf
        self.merit = self.fnorm ** 2 + self.rnorm ** 2 if ok else math.inf

    def entries(self):
        """The Newton matrix (163) as (values, rows, cols) over (free tangents, multipliers):
        H = Hess X - sum_e lam_e Hess F_e (a 2 x 2 block a span), A = dF/dphi."""
        s0, s1, t, Q, X, cols = self._parts
        K = len(s0)
        pos = np.full(self.P, -1)
        pos[self.fi] = np.arange(len(self.fi))
        n = len(self.fi)
        w = -self.lam[t.eq]
        h = [X[k] + np.bincount(t.span, w * Q[:, k], minlength=K) for k in (3, 4, 5)]
        hv = np.concatenate([h[0], h[1], h[2], h[2]])
        hr, hc = pos[np.concatenate([s0, s1, s0, s1])], pos[np.concatenate([s0, s1, s1, s0])]
        av = np.concatenate([Q[:, 1], Q[:, 2]])
        ar, ac = n + np.concatenate([t.eq, t.eq]), pos[cols]
        v = np.concatenate([hv, av, -av])
        r = np.concatenate([hr, ar, ac])
        c = np.concatenate([hc, ac, ar])
        keep = (r >= 0) & (c >= 0)
        return v[keep], r[keep], c[keep], n + t.m

    def step(self, max_step: float):
        """The SQP step (dphi, dlam) of (163) with H regularised to H + tau I until the step's
        curvature dphi^T (H + tau I) dphi is positive (168), scaled to max_step at most: (dphi, dlam,
        r.dphi - F.dlam and the curvature of the unscaled step, the scale, tau), or None where no
        tau gives a solvable matrix."""
        v, r, c, size = self.entries()
        rhs = -np.concatenate([self.r, self.F])
        n = len(self.fi)
        onh = (r < n) & (c < n)
        diag = onh & (r == c)
        scale = max(float(np.max(np.abs(v[diag]), initial=0.0)), 1e-12)
        ii = np.arange(n)
        tau = 0.0
        for _ in range(TAUS):
            vv, rr, cc = np.concatenate([v, np.full(n, tau)]), np.concatenate([r, ii]), np.concatenate([c, ii])
            try:
                if size <= DENSE:
                    M = np.zeros((size, size))
                    np.add.at(M, (rr, cc), vv)
                    d = np.linalg.solve(M, rhs)
                else:
                    d = spsolve(sp.csc_matrix((vv, (rr, cc)), shape=(size, size)), rhs)
                d = np.asarray(d, float).ravel()
            except (RuntimeError, ValueError, np.linalg.LinAlgError):
                d = None
            if d is not None and np.all(np.isfinite(d)):
                dx = d[:n]
                hx = np.bincount(r[onh], v[onh] * dx[c[onh]], minlength=n)
                q = float(dx @ hx) + tau * float(dx @ dx)
                if q >= CURV * scale * float(dx @ dx):
                    break
            tau = max(TAU0 * scale, 10.0 * tau)
        else:
            return None
        dx, dl = d[:n], d[n:]
        base = float(self.r @ dx) - float(self.F @ dl)
        big = float(np.max(np.abs(dx), initial=0.0))
        s = min(1.0, max_step / big) if big > 0 else 1.0
        return dx * s, dl * s, base, q, s, tau

    def least_norm(self, F: np.ndarray):
        """-A^T (A A^T)^(-1) F with A = dF/dphi here (the free tangents' columns), (144); None where
        singular or F not finite."""
        if not np.all(np.isfinite(F)):
            return None
        v, r, c, size = self.entries()
        n = len(self.fi)
        sel = (r >= n) & (c < n)
        A = sp.csr_matrix((v[sel], (r[sel] - n, c[sel])), shape=(size - n, n))
        try:
            y = spsolve((A @ A.T).tocsc() + 1e-14 * sp.identity(size - n, format="csc"), F)
        except (RuntimeError, ValueError):
            return None
        d = -np.asarray(A.T @ np.asarray(y, float).ravel(), float).ravel()
        return d if np.all(np.isfinite(d)) else None

    def multipliers(self):
        """The least-squares lam of (161) at these tangents: (A A^T) lam = A grad X (166)."""
        v, r, c, size = self.entries()
        n = len(self.fi)
        sel = r >= n
        A = sp.csr_matrix((v[sel], (r[sel] - n, c[sel])), shape=(size - n, n))
        AAt = (A @ A.T).tocsc()
        lam = spsolve(AAt + 1e-14 * sp.identity(AAt.shape[0], format="csc"), A @ self.g)
        return np.asarray(lam, float).ravel()


def _merit(st, mu: float) -> float:
    """The exact penalty (169): X + mu |F|_1 (inf at an infeasible state)."""
    if not math.isfinite(st.merit):
        return math.inf
    return st.energy + mu * float(np.sum(np.abs(st.F)))


def _choose(st, cand, ts, mu: float, D: float):
    """The trial to take (an index of cand, steps ts) or None: the least merit (169) among those of
    sufficient decrease; the full step where it cuts (165) by QUAD (Newton's quadratic phase); where
    none decreases the merit (at its rounding level), the least (165) if it cuts it by LOCAL."""
    m0 = _merit(st, mu)
    ms = np.array([_merit(c, mu) for c in cand])
    kk = np.array([c.merit for c in cand])              # |r|^2 + |F|^2 (165)
    ok = ms <= m0 + ARMIJO * ts * D
    full = np.flatnonzero(ts == 1.0)
    if np.any(ok):
        k = int(np.flatnonzero(ok)[np.argmin(ms[ok])])
        if ts[k] < 1 and len(full) and kk[full[0]] < QUAD * st.merit:
            k = int(full[0])
        return k
    k = int(np.argmin(kk))
    return k if kk[k] < LOCAL * st.merit else None


def _full_ok(st, new, mu: float, D: float) -> bool:
    """(178): the full step alone is taken where it cuts (165) by QUAD or decreases the merit (169) enough."""
    return new.merit < QUAD * st.merit or _merit(new, mu) <= _merit(st, mu) + ARMIJO * D


def _take(states, t, new, live, done, trace, mu, step):
    new.its = states[t].its + 1
    if trace is not None:
        old = states[t]
        trace.append((t, old.its, old.energy, old.fnorm, old.rnorm, mu, step))
    states[t] = new
    if not done(new):
        live.append(t)


def _near(states, who, K: int):
    """The roots of the states `who` (one row each) to follow the trials' two-sided spans from (179)."""
    return np.array([states[t].roots if states[t].roots is not None else np.full(K, np.nan) for t in who])


def _cached(cache, codes) -> np.ndarray | None:
    """The roots of (106) that _edges' cache holds for the two-sided codes (T, K) (nan: none), to
    follow at the same tangents (179)."""
    if not cache:
        return None
    codes = np.atleast_2d(codes)
    out = np.full(codes.shape, np.nan)
    for t, j in zip(*np.nonzero(codes >= TWO)):
        (n,), (rev,) = two_parts([codes[t, j]])
        got = cache.get((int(j), bool(rev)))
        if got is not None and 1 <= n <= len(got):
            out[t, j] = got[n - 1]
    return out


def _host_swap(spec, be, phis, vals, have, want, eps, old_roots=None, near=None):
    """The stencil values (164) of the tangents phis (T, P) on the codes want (T, K) from theirs on
    the codes `have` (T, K, S), with a batch only for the rows that need one: a span whose code is
    want's at every stencil point keeps its values, the others - where all of them are two-sided
    (want >= TWO) - are solved on the host as span_values does; a row with another span changed
    is solved afresh (span_values, one batch for all such rows).  (values, problems, the
    two-sided centres' roots (T, K); old_roots: those on `have`, kept where the code is; near:
    roots at these tangents to follow (179), from _edges' cache)."""
    want = np.asarray(want, np.int64)
    same = np.all(have == want[:, :, None], axis=2)
    host = np.all(same | (want >= TWO), axis=1)
    out, n = [v.copy() for v in vals], 0
    roots = np.full(want.shape, np.nan) if old_roots is None else np.where(same, old_roots, np.nan)
    if np.any(host):
        h = np.flatnonzero(host)
        r = {}
        got, _, n = span_values(spec, be, phis[h], eps, np.where(same[h], -1, want[h]), STENCIL9, host_only=True,
                                roots=r, near=None if near is None else near[h])
        for v, g in zip(out, got):
            v[h] = np.where(same[h][:, :, None], v[h], g)
        roots[h] = np.where(same[h], roots[h], r["theta_i"])
    if not np.all(host):
        h = np.flatnonzero(~host)
        r = {}
        got, _, m = span_values(spec, be, phis[h], eps, want[h], STENCIL9, roots=r)
        n += m
        for v, g in zip(out, got):
            v[h] = g
        roots[h] = r["theta_i"]
    return out, n, roots


def _follow(spec, be, states, cd, live, switched, terms, fi, eps, cache=None):
    """(177): the live states near their solution (|F|, |r| <= EDGE_AT) whose two-sided edges
    have not followed (149) yet take (149)'s edges at their tangents (one host batch a state) and,
    where one moves, are evaluated afresh on the new codes (one span_values batch for all), their
    multipliers the least-squares ones (166).  Returns (the starts moved, problems)."""
    due = [t for t in live if not switched[t] and np.any(cd[t] >= TWO) and states[t].fnorm <= EDGE_AT
           and states[t].rnorm <= EDGE_AT]
    solved, moved = 0, []
    for t in due:
        switched[t] = True
        c = cd[t].copy()
        two = np.flatnonzero(c >= TWO)
        _, rev = two_parts(c[two])
        e, _, m = _edges(spec, states[t].phi, list(zip(two.tolist(), rev.tolist())), cache=cache)
        solved += m
        c[two[e > 0]] = TWO + (rev[e > 0].astype(np.int64) << 20) + e[e > 0]      # two_code, vectorised
        if not np.array_equal(c, cd[t]):
            moved.append((t, c))
    if not moved:
        return [], solved
    who = [t for t, _ in moved]
    phis, want = np.array([states[t].phi for t in who]), np.array([c for _, c in moved])
    have = np.repeat(cd[who][:, :, None], len(STENCIL9), axis=2)
    old = np.array([states[t].roots if states[t].roots is not None else np.full(spec.span_count, np.nan)
                    for t in who])
    vals, n, roots = _host_swap(spec, be, phis, [np.stack([states[t].vals[k] for t in who]) for k in range(5)], have,
                                want, eps, old, _cached(cache, want))
    solved += n
    out = []
    for i, (t, c) in enumerate(moved):
        st = KKT(spec, terms, states[t].phi, np.zeros(terms.m), [v[i] for v in vals], fi, eps)
        if not math.isfinite(st.merit):
            continue                    # the new edge's member is missing at the stencil: the old edge stays
        try:
            st = KKT(spec, terms, st.phi, st.multipliers(), [v[i] for v in vals], fi, eps)
        except (RuntimeError, ValueError):
            continue
        if not math.isfinite(st.merit):
            continue
        st.its = states[t].its
        st.roots = roots[i]
        states[t], cd[t] = st, c
        out.append(t)
    return out, solved


def lagrange(spec, be, phi0: np.ndarray, codes, tol: float, *, eps: float = EPS, max_iter: int = 40,
             max_step: float = 0.2, trace: list | None = None, start=None, follow: bool = False,
             edge_cache: dict | None = None, bound: float = math.inf):
    """SQP on the Lagrange conditions (161)-(163), (168)-(170), from T starts at once (phi0 (T,
    P) or (P,); codes (T, K) or (K,) each span's branch, None: those of the start's chosen
    members; bound: the X of a G2 state known already, which drops the starts far above it as a
    converged start does, (173), (183)): (final KKT states, one a start, each with .codes and .its; problems).  A (P,)
    start gives (its state, iterations, problems), as before.

    Every iteration is ONE batch: each live start's trials (phi, lam) + t (dphi, dlam), t in
    TRIALS, at the 13 stencil points of every span.  start: the starts' (values, codes) of
    span_values at STENCIL9, where already solved (on the chosen members or on `codes`).  follow:
    the two-sided edges follow (149) once during the solve, near its end (177)."""
    one = np.ndim(phi0) == 1
    phis = np.atleast_2d(np.asarray(phi0, float))
    T, K = phis.shape[0], spec.span_count
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    fi = np.flatnonzero(free)
    terms = Terms(spec)
    cd0 = None if codes is None else np.broadcast_to(np.asarray(codes, np.int64), (T, K)).copy()
    if start is not None and eps == EPS:       # the starts' stencil values, solved already (on their members)
        (vals, code, roots), solved = start, 0
    else:
        r = {}
        vals, code, solved = span_values(spec, be, phis, eps, cd0, STENCIL9, roots=r)
        roots = r.get("theta_i")
    cd = code[:, :, 0].copy() if cd0 is None else cd0           # the start's branches
    states, mus = [], np.ones(T)
    for t in range(T):
        st = KKT(spec, terms, phis[t], np.zeros(terms.m), [v[t] for v in vals], fi, eps)
        if math.isfinite(st.merit):    # lam: the least-squares multipliers at the start (166)
            try:
                st = KKT(spec, terms, phis[t], st.multipliers(), [v[t] for v in vals], fi, eps)
            except (RuntimeError, ValueError):
                pass
        st.its = 0
        st.roots = None if roots is None else roots[t]
        states.append(st)
    done = lambda st: st.fnorm <= FTIGHT * tol and st.rnorm <= GTOL  # noqa: E731  (jumps at rounding)
    live = [t for t in range(T) if math.isfinite(states[t].merit) and not done(states[t])]
    switched = np.zeros(T, bool)
    quad = np.zeros(T, bool)           # the last step was Newton's full one, cutting (165) by QUAD (178)
    for _ in range(max_iter):
        if follow:
            moved, n = _follow(spec, be, states, cd, live, switched, terms, fi, eps, edge_cache)
            solved += n
            for t in moved:
                quad[t] = False
                mus[t] = 1.0                  # the penalty afresh, as a solve from these codes would start
        steps = {}
        for t in live:
            st = states[t]
            got = st.step(max_step)
            if got is None:
                continue
            dx, dl, base, q, s, _ = got
            mus[t] = max(mus[t], PENALTY * float(np.max(np.abs(st.lam + dl / s), initial=0.0)))   # (170)
            D = s * (float(st.g @ dx) / s - mus[t] * float(np.sum(np.abs(st.F))))
            if not D < 0:
                continue
            steps[t] = (dx, dl, D)
        if not steps:
            break
        who = list(steps)
        R = len(TRIALS)

        def trials(rows):               # the trial states (t, k): phi + TRIALS[k] dphi, one span_values batch
            trial = np.array([states[t].phi for t, _ in rows])
            trial[:, fi] += np.array([TRIALS[k] * steps[t][0] for t, k in rows])
            r = {}
            vals, _, n = span_values(spec, be, trial, eps, cd[[t for t, _ in rows]], STENCIL9,
                                     near=_near(states, [t for t, _ in rows], K), roots=r)
            got = {(t, k): KKT(spec, terms, trial[i], states[t].lam + TRIALS[k] * steps[t][1], [v[i] for v in vals],
                               fi, eps) for i, (t, k) in enumerate(rows)}
            for i, key in enumerate(rows):
                got[key].roots = r["theta_i"][i] if "theta_i" in r else None
            return got, n

        # (178): in Newton's quadratic phase (the last step full, cutting (165) by QUAD) the full step alone;
        # the other trials only where it does not cut (165) by QUAD again
        got, n = trials([(t, k) for t in who for k in ((FULL,) if quad[t] else range(R))])
        solved += n
        redo = [t for t in who if quad[t] and not _full_ok(states[t], got[(t, FULL)], mus[t], steps[t][2])]
        if redo:
            more, n = trials([(t, k) for t in redo for k in range(R) if k != FULL])
            solved += n
            got.update(more)
        live, soc = [], {}
        for t in who:
            st, (dx, dl, D) = states[t], steps[t]
            if quad[t] and t not in redo:
                _take(states, t, got[(t, FULL)], live, done, trace, mus[t], TRIALS[FULL])
                quad[t] = True
                continue
            cand = [got[(t, k)] for k in range(R)]
            k = _choose(st, cand, TRIALS, mus[t], D)
            if k is not None and TRIALS[k] >= 1:
                quad[t] = TRIALS[k] == 1
                _take(states, t, cand[k], live, done, trace, mus[t], TRIALS[k])
                continue
            # (174): the full step's constraints are off by their curvature (Maratos): correct it by the
            # least-norm step back onto F = 0 at A(phi), -A^T (A A^T)^(-1) F(phi + t dphi), t = 2, 1, 1/4
            fix = [(j, st.least_norm(cand[j].F)) for j in range(SOC) if math.isfinite(cand[j].merit)]
            fix = [(j, c) for j, c in fix if c is not None]
            if fix:
                soc[t] = (cand, k, fix)
            elif k is not None:
                _take(states, t, cand[k], live, done, trace, mus[t], TRIALS[k])
        if soc:
            who2 = list(soc)
            rows = [(t, j, c) for t in who2 for j, c in soc[t][2]]
            trial = np.array([states[t].phi for t, _, _ in rows])
            trial[:, fi] += np.array([TRIALS[j] * steps[t][0] + c for t, j, c in rows])
            r = {}
            vals, _, n = span_values(spec, be, trial, eps, cd[[t for t, _, _ in rows]], STENCIL9,
                                     near=_near(states, [t for t, _, _ in rows], K), roots=r)
            solved += n
            for t in who2:
                st, (dx, dl, D) = states[t], steps[t]
                cand, k, fix = soc[t]
                mine = [i for i, (u, _, _) in enumerate(rows) if u == t]
                more = [KKT(spec, terms, trial[i], st.lam + TRIALS[rows[i][1]] * dl, [v[i] for v in vals], fi, eps)
                        for i in mine]
                for i, c in zip(mine, more):
                    c.roots = r["theta_i"][i] if "theta_i" in r else None
                ts = np.concatenate([TRIALS, [TRIALS[rows[i][1]] for i in mine]])
                k2 = _choose(st, cand + more, ts, mus[t], D)
                if k2 is not None:
                    _take(states, t, (cand + more)[k2], live, done, trace, mus[t], float(ts[k2]))
        conv = [states[t].energy for t in range(T) if done(states[t])] + ([bound] if bound < math.inf else [])
        if conv:                       # a start converged (or bound, (183)): drop those whose X is far above it (173)
            live = [t for t in live if not states[t].energy > DROP * min(conv) + 1.0]
        if not live:
            break
    for t in range(T):
        states[t].codes = cd[t]
    if one:
        return states[0], states[0].its, solved
    return states, solved


def _edges(spec, phi: np.ndarray, pairs: list, stencil: bool = False, cache: dict | None = None):
    """(112)'s edge for each (span, reverse) of pairs at the tangents phi, every n = 1 .. N - 1 in
    one host batch (as g2.edge_choice without a window): (n or -1, the member's excess there
    (inf: none; with stencil also where the member is missing at one of the 13 stencil points
    around phi)) per pair, and the problems solved.  cache: {(span, reverse): roots theta_I over
    n} of an earlier call at nearby tangents, followed by the secant where they are members_at's
    (179), and updated; the stencil's members are followed from the edge's root (175) and solved
    in full where that does not converge."""
    from ..pipeline.twosided import span_members
    from .twolocal import near_members
    if not pairs:
        return np.zeros(0, np.int64), np.zeros(0), 0
    s0, s1 = spec.span_points()
    P = spec.points
    j = np.array([q[0] for q in pairs], np.int64)
    rev = np.array([q[1] for q in pairs], bool)
    cnt = spec.N[j] - 1
    row = np.repeat(np.arange(len(pairs)), cnt)
    n = 1 + np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    jj = j[row]
    args = lambda i, da=0.0, db=0.0, nn=None: (P[s0[jj[i]], 0], P[s0[jj[i]], 1], phi[s0[jj[i]]] + da,  # noqa: E731
                                                P[s1[jj[i]], 0], P[s1[jj[i]], 1], phi[s1[jj[i]]] + db, spec.N[jj[i]],
                                                spec.alpha, n[i] if nn is None else nn, rev[row[i]])
    every = np.arange(len(row))
    m = {k: np.full(len(row), np.nan) for k in ("kappa_l", "kappa_r", "excess", "theta_i")}
    m["found"] = np.zeros(len(row), bool)
    todo = every
    if cache is not None:
        guess = np.full(len(row), np.nan)
        for r_, q in enumerate(pairs):
            if q in cache:
                guess[row == r_] = cache[q]
        g = np.flatnonzero(np.isfinite(guess))
        if len(g):
            f = near_members(*args(g), guess[g], group=1)
            hit = g[f["found"]]
            for k in m:
                m[k][hit] = f[k][f["found"]]
            todo = np.setdiff1d(every, hit)
    if len(todo):
        f = span_members(*args(todo))
        for k in m:
            m[k][todo] = f[k]
    if cache is not None:
        for r_, q in enumerate(pairs):
            cache[q] = np.where(m["found"][row == r_], m["theta_i"][row == r_], np.nan)
    with np.errstate(all="ignore"):
        key = np.where(m["found"], np.abs(np.log(m["kappa_r"] / m["kappa_l"])), np.inf)
    key = np.where(np.isfinite(key), key, np.inf)
    order = np.lexsort((n, key, row))                   # per pair: the least key, ties the smaller n
    first = order[np.r_[True, row[order][1:] != row[order][:-1]]]
    edge, excess = np.full(len(pairs), -1, np.int64), np.full(len(pairs), np.inf)
    hit = first[np.isfinite(key[first])]
    edge[row[hit]], excess[row[hit]] = n[hit], m["excess"][hit]
    solved = len(row)
    if stencil:                         # a member the Lagrange solve can start from: one at all 13 points (164)
        g = np.flatnonzero(edge > 0)
        S = len(STENCIL9)
        at = np.repeat(np.array([first[row[first] == x][0] for x in g], np.int64), S)      # the edge, S times
        da, db = np.tile(EPS * STENCIL9[:, 0], len(g)), np.tile(EPS * STENCIL9[:, 1], len(g))
        ok = np.zeros(len(at), bool)
        if len(at):
            f = near_members(*args(at, da, db, np.repeat(edge[g], S)), m["theta_i"][at])   # (175)
            ok = f["found"].copy()
            miss = np.flatnonzero(~ok)
            if len(miss):
                ok[miss] = span_members(*args(at[miss], da[miss], db[miss], np.repeat(edge[g], S)[miss]))["found"]
        solved += len(at)
        whole = np.all(ok.reshape(len(g), S), axis=1)
        excess[g[~whole]] = np.inf
    return edge, excess, solved


def configurations(spec, st, cache: dict | None = None) -> tuple[np.ndarray, int]:
    """The branch codes to start the free-end solve from at a start state st (its paper members'
    codes, .codes / .c0 / .c1, at .phi), (172): the paper members themselves, and with two-sided
    S spans where the data inflect - every S span and every span without a member there, and at
    a joint whose curvatures change sign (148) the span into it or the one out of it - each such
    span forward or reversed (146), its edge n (112)'s choice at the start, where that member
    exists at the whole stencil (164) (else the Lagrange solve cannot start).  Every combination
    while they are fewer than CONFIGS; beyond, first the one of least excess at each choice, then
    (at most FEW choices) the others in order, CONFIGS in all.  ((T, K) codes, the paper's first; problems solved on the host)."""
    import itertools
    from ..pipeline.solve import SHAPE_S
    from ..theory.inflecting import has_smooth_s
    K = spec.span_count
    base = np.asarray(st.codes, np.int64)
    if not has_smooth_s(spec.alpha):    # no delta* (109)/(109'): no two-sided S-dLAC for 0 <= alpha <= 1
        return base[None], 0
    spans = [j for j in range(K) if (0 <= base[j] < TWO and (base[j] >> 40) == SHAPE_S) or base[j] < 0]
    joints = range(spec.point_count) if spec.closed else range(1, spec.point_count - 1)
    choices = [[(j, False), (j, True)] for j in spans]
    for p in joints:
        into, out = (p - 1) % K, p % K
        if st.c1[into] * st.c0[out] < 0 and into not in spans and out not in spans:
            choices.append([(into, False), (out, True), (into, True), (out, False)])
    pairs = sorted({q for ch in choices for q in ch})
    edge, excess, solved = _edges(spec, st.phi, pairs, stencil=True, cache=cache)
    at = {q: (int(e), float(x)) for q, e, x in zip(pairs, edge, excess)}
    choices = [[q for q in ch if math.isfinite(at[q][1])] for ch in choices]
    choices = [ch for ch in choices if ch]
    combos = itertools.product(*choices)
    if math.prod(len(ch) for ch in choices) > CONFIGS - 1:   # first the least excess at every choice
        greedy = [min(ch, key=lambda q: at[q][1]) for ch in choices]
        combos = itertools.chain([greedy], combos if len(choices) <= FEW else [])
    out = [base]
    for combo in combos:
        c = base.copy()
        for j, rev in combo:
            c[j] = two_code(at[(j, rev)][0], rev)
        if not any(np.array_equal(c, o) for o in out):
            out.append(c)
        if len(out) >= CONFIGS:
            break
    return np.array(out), solved


def _free_end(spec, be, starts, tol: float, bound: float = math.inf):
    """(160) at free ends (docs/spline.md (171)-(174); bound: as in lagrange, (183)): from each start in turn (the cubic
    spline's tangents, then the circle's; the circle's first where its members are all C and no
    joint's curvatures change sign, (171)) until one converges, the Lagrange solve from every
    configuration at once; the converged state of least X, whose two-sided edges then follow
    (149) (EDGE_ROUNDS).  (state or None, problems, note)."""
    from types import SimpleNamespace
    solved, why = 0, []
    S = np.array(starts)
    vals, code, n = span_values(spec, be, S, EPS, None, STENCIL9)     # every start's members and stencil, one batch
    solved += n
    probes = [SimpleNamespace(phi=S[t], codes=code[t, :, 0], c0=vals[1][t, :, 0], c1=vals[2][t, :, 0],
                              energy=float(np.sum(vals[0][t, :, 0]))) for t in range(len(S))]
    order = list(range(len(S)))
    if len(S) > 1 and _plain(spec, probes[-1]):         # the last start (the circle's) sees no inflection: first
        order = order[::-1]
    for t in order:
        st0 = probes[t]
        cache = {}                       # the edges' roots (179), from one _edges call to the next
        codes, m = configurations(spec, st0, cache)
        solved += m
        C = len(codes)               # their start values from the probe's, the two-sided spans' on the host (177)
        got, n, roots = _host_swap(spec, be, np.repeat(S[t][None], C, axis=0),
                                   [np.repeat(v[t:t + 1], C, axis=0) for v in vals], np.repeat(code[t:t + 1], C, axis=0),
                                   codes, EPS, near=_cached(cache, codes))
        solved += n
        reuse = (got, None, roots)
        states, n = lagrange(spec, be, np.repeat(st0.phi[None], len(codes), axis=0), codes, tol, start=reuse,
                             follow=True, edge_cache=cache, bound=bound)
        solved += n
        ok = [st for st in states if _converged(st, tol)]
        if ok:
            break
        why.append(f"{len(codes)} configurations, none converged ({max(st.its for st in states)} iterations at most)")
    else:
        return None, solved, "; ".join(why)
    best = min(ok, key=lambda st: st.energy)            # (173): the least X of the converged configurations
    seen, visited = {tuple(best.codes)}, [best]
    for _ in range(EDGE_ROUNDS):                          # (149): the edges at the solved tangents
        c = np.array(best.codes, np.int64)
        two = np.flatnonzero(c >= TWO)
        _, rev = two_parts(c[two])
        e, _, m = _edges(spec, best.phi, list(zip(two.tolist(), rev.tolist())), cache=cache)   # one host batch
        solved += m
        c[two[e > 0]] = TWO + (rev[e > 0].astype(np.int64) << 20) + e[e > 0]      # two_code, vectorised
        if np.array_equal(c, best.codes):
            break
        if tuple(c) in seen:           # (149) cycles between edges: the least X of the states seen
            best = min(visited, key=lambda st: st.energy)
            break
        seen.add(tuple(c))
        again, its, n = lagrange(spec, be, best.phi, c, tol)
        solved += n
        if not _converged(again, tol):
            break
        best = again
        visited.append(again)
    two = np.flatnonzero(best.codes >= TWO)
    note = f"{len(codes)} configurations" + (f", span{'s' if len(two) > 1 else ''} "
                                            f"{', '.join(str(int(j)) for j in two)} two-sided S" if len(two) else "")
    return best, solved, note


def _plain(spec, st) -> bool:
    """A start whose members are all C, every one feasible, no joint's curvatures of opposite signs
    (148): (172) has only the paper's configuration there."""
    from ..pipeline.solve import SHAPE_S
    c = np.asarray(st.codes, np.int64)
    if np.any(c < 0) or np.any((c >> 40) == SHAPE_S) or not math.isfinite(st.energy):
        return False
    into, out = joint_spans(spec)
    return not np.any(st.c1[into] * st.c0[out] < 0)


def _converged(st, tol: float) -> bool:
    return st.fnorm <= tol and st.rnorm <= max(GTOL, 1e-6)


def refine(spec, be, phi: np.ndarray, codes, tol: float):
    """(182): the Lagrange solve (161)-(163) from a G2 state (phi, its branch codes) on those
    branches, where a free end leaves the G2 states a curve or surface: (the converged KKT state,
    problems), or (None, problems) where it does not converge or lowers no X, or the system is
    square (nothing to move along) or w / the inflection term are set (the free end is theirs,
    as in `direct`)."""
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    if np.count_nonzero(free) <= Terms(spec).m or spec.inflection or spec.weight != DEFAULT_WEIGHT:
        return None, 0
    st, _, solved = lagrange(spec, be, np.asarray(phi, float), np.asarray(codes, np.int64), tol)
    return (st if _converged(st, tol) else None), solved


def direct(spec, be, phi0: np.ndarray, tol: float, phi_free: np.ndarray | None = None, bound: float = math.inf):
    """The G2 state from the start phi0 (a free end: from phi_free, the cubic spline's tangents,
    and then from phi0 where given): (tangents, codes, |F|, problems, note, converged).  bound:
    the X of a G2 state known already (search "auto": the grid's, (183)); the Lagrange solve's
    starts far above it stop as above a converged start (173)."""
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    m = Terms(spec).m
    if np.count_nonzero(free) <= m:                     # square (or fixed beyond it): the polish from phi0
        phi, codes, res, solved, note = stage(spec, be, phi0, tol)
        if not (codes is not None and res <= tol) and phi_free is not None:     # then from the cubic's (171)
            phi2, codes2, res2, n, note2 = stage(spec, be, phi_free, tol)
            solved += n
            if codes2 is not None and res2 <= tol:
                phi, codes, res, note = phi2, codes2, res2, " (from the cubic spline's tangents)" + note2
        if codes is not None and FTIGHT * tol < res <= tol:  # one Newton step more: the jumps at rounding
            (st,), n = polish(spec, be, phi[None], spec.ends, codes=np.asarray(codes)[None], tol=FTIGHT * tol,
                              max_iter=2)
            solved += n
            if st.norm < res:
                phi, res = st.phi, st.norm
        if not (codes is not None and res <= tol):          # then (163) with (172)'s configurations (176)
            st, n, why = _free_end(spec, be, [phi_free, phi0] if phi_free is not None else [phi0], tol, bound)
            solved += n
            if st is not None:
                return st.phi, st.codes, st.fnorm, solved, f"direct G2 (square, Newton (163), {st.its} iterations, " \
                    f"{why}): |F| = {st.fnorm:.2g}", True
        return phi, codes, res, solved, "direct G2 (square)" + note, codes is not None and res <= tol
    if spec.inflection or spec.weight != DEFAULT_WEIGHT:
        # the grid + polish's free end depends on w (167) and on the inflection term: theirs stands
        return phi0, None, math.inf, 0, "direct G2: a free end with w or the inflection term set", False
    starts = [phi0] if phi_free is None else [phi_free, phi0]
    st, solved, why = _free_end(spec, be, starts, tol, bound)
    if st is None:
        return phi0, None, math.inf, solved, f"direct G2: {why}", False
    note = (f"direct G2 (Lagrange, {st.its} iterations, {why}): |F| = {st.fnorm:.2g}, "
            f"|grad X - A^T lam| = {st.rnorm:.2g}")
    return st.phi, st.codes, st.fnorm, solved, note, True
