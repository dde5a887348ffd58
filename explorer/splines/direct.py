"""search = "direct": the G2 spline solved for directly, without the grid search.

The default call's result is the G2 state (explorer.splines.g2); this solves its equations from
the start estimate (circle tangents, explorer.splines.tangents) by Newton's method, every
iteration ONE solve_batch call (every span at its pair and a stencil of neighbours, for every
trial of the line search), docs/spline.md (160)-(166):

  * natural / clamped ends, and closed splines: the system (140)/(142)/(143) is square; it is
    explorer.splines.g2.stage from the start (the polish, with two-sided S spans where the
    paper's members reach no G2 state).
  * a free end: the end tangent is the one of least fairing energy on the G2 states, the
    Lagrange conditions (161)/(162)

        grad X(phi) - A(phi)^T lam = 0,    F(phi) = 0

    (X the spans' excess energies, F the equations of g2.py, A = dF/dphi, lam one multiplier an
    equation), solved by Newton on (phi, lam) (163) with the Hessian of the Lagrangian from a
    3 x 3 stencil a span (164); the merit |r|^2 of both residuals picks the line search's trial.

Each span stays on the branch of its member at the start (explorer.splines.spans.solve_coded).
`direct` reports whether it converged; explorer.splines.solve falls back to the grid search and
the polish where it did not.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..model.splinespec import DEFAULT_WEIGHT
from .g2 import STEPS, span_values, stage

STENCIL9 = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1],
                     [2, 0], [-2, 0], [0, 2], [0, -2]], float)     # the 3 x 3 stencil and +-2 on the axes
EPS = 1e-4                  # its step (radians): truncation eps^4 of the gradients against rounding / eps (164)
STALL = 2                   # iterations in a row that cut |r| by < 10 %: Newton has left its basin
DENSE = 64                  # Newton matrices up to this size are solved dense (BLAS threads: slow beyond)
GTOL = 1e-9                 # |grad X - A^T lam| / (1 + |grad X|) at a converged free end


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
        """Newton's step (dphi, dlam) on (161)/(162), (163); None where the matrix is singular."""
        v, r, c, size = self.entries()
        rhs = -np.concatenate([self.r, self.F])
        n = len(self.fi)
        try:
            if size <= DENSE:
                M = np.zeros((size, size))
                np.add.at(M, (r, c), v)
                d = np.linalg.solve(M, rhs)
            else:
                d = spsolve(sp.csc_matrix((v, (r, c)), shape=(size, size)), rhs)
        except (RuntimeError, ValueError, np.linalg.LinAlgError):
            return None
        d = np.asarray(d, float).ravel()
        if not np.all(np.isfinite(d)):
            return None
        dx, dl = d[:n], d[n:]
        big = float(np.max(np.abs(dx), initial=0.0))
        if big > max_step:
            dx, dl = dx * (max_step / big), dl * (max_step / big)
        return dx, dl

    def multipliers(self):
        """The least-squares lam of (161) at these tangents: (A A^T) lam = A grad X (166)."""
        v, r, c, size = self.entries()
        n = len(self.fi)
        sel = r >= n
        A = sp.csr_matrix((v[sel], (r[sel] - n, c[sel])), shape=(size - n, n))
        AAt = (A @ A.T).tocsc()
        lam = spsolve(AAt + 1e-14 * sp.identity(AAt.shape[0], format="csc"), A @ self.g)
        return np.asarray(lam, float).ravel()


def lagrange(spec, be, phi0: np.ndarray, codes, tol: float, *, eps: float = EPS, max_iter: int = 30,
             max_step: float = 0.2):
    """Newton on the Lagrange conditions (161)-(163) from phi0, each span on its branch `codes`
    (K,; None: those of the start's chosen members): (final KKT state, with .codes, iterations,
    problems)."""
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    fi = np.flatnonzero(free)
    terms = Terms(spec)
    vals, code, solved = span_values(spec, be, phi0[None], eps, None if codes is None else
                                     np.asarray(codes, np.int64)[None], STENCIL9)
    cd = code[:, :, 0] if codes is None else np.asarray(codes, np.int64)[None]     # the start's branches
    st = KKT(spec, terms, phi0, np.zeros(terms.m), [v[0] for v in vals], fi, eps)
    if math.isfinite(st.merit):        # lam: the least-squares multipliers at the start (166)
        try:
            st = KKT(spec, terms, phi0, st.multipliers(), [v[0] for v in vals], fi, eps)
        except (RuntimeError, ValueError):
            pass
    its, slow = 0, 0
    while its < max_iter and math.isfinite(st.merit) and not (st.fnorm <= tol and st.rnorm <= GTOL):
        got = st.step(max_step)
        if got is None:
            break
        dx, dl = got
        trial = np.repeat(st.phi[None], len(STEPS), axis=0)
        trial[:, fi] += STEPS[:, None] * dx[None]
        vals, _, n = span_values(spec, be, trial, eps, np.repeat(cd, len(STEPS), axis=0), STENCIL9)
        solved += n
        its += 1
        best = None
        for k, t in enumerate(STEPS):
            s = KKT(spec, terms, trial[k], st.lam + t * dl, [v[k] for v in vals], fi, eps)
            if best is None or s.merit < best.merit:
                best = s
        if not best.merit < st.merit:
            break
        slow = slow + 1 if best.merit > 0.81 * st.merit else 0     # |r| cut by less than a tenth
        st = best
        if slow >= STALL:
            break
    st.codes = cd[0]
    return st, its, solved


def direct(spec, be, phi0: np.ndarray, tol: float):
    """The G2 state from the start phi0: (tangents, codes, |F|, problems, note, converged)."""
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    m = Terms(spec).m
    if np.count_nonzero(free) <= m:                     # square (or fixed beyond it): the polish from phi0
        phi, codes, res, solved, note = stage(spec, be, phi0, tol)
        return phi, codes, res, solved, "direct G2 (square)" + note, codes is not None and res <= tol
    if spec.inflection or spec.weight != DEFAULT_WEIGHT:
        # the grid + polish's free end depends on w (167) and on the inflection term: theirs stands
        return phi0, None, math.inf, 0, "direct G2: a free end with w or the inflection term set", False
    st, its, solved = lagrange(spec, be, phi0, None, tol)
    if not math.isfinite(st.energy):
        return phi0, None, math.inf, solved, "direct G2: a span infeasible at the start", False
    ok = st.fnorm <= tol and st.rnorm <= max(GTOL, 1e-6)
    note = (f"direct G2 (Lagrange, {its} iterations): |F| = {st.fnorm:.2g}, |grad X - A^T lam| = {st.rnorm:.2g}"
            + ("" if ok else " - not converged"))
    return st.phi, st.codes, st.fnorm, solved, note, ok
