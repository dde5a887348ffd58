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

from .g2 import STEPS, probe, span_values, stage

STENCIL9 = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]], float)
EPS = 1e-4                  # the 3 x 3 stencil's step (radians): truncation eps^2 ~ rounding / eps (164)
GTOL = 1e-9                 # |grad X - A^T lam| / (1 + |grad X|) at a converged free end


def _derivs(Q: np.ndarray, eps: float):
    """Value, gradient (a, b) and Hessian (aa, bb, ab) of a span quantity from its 3 x 3 stencil
    (T, K, 9), central differences (164)."""
    q0 = Q[..., 0]
    with np.errstate(invalid="ignore", over="ignore"):      # inf - inf: an infeasible neighbour (nan, not used)
        qa = (Q[..., 1] - Q[..., 2]) / (2 * eps)
        qb = (Q[..., 3] - Q[..., 4]) / (2 * eps)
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
    """The Lagrange residuals (161)/(162) and their Newton matrix (163) at one set of tangents
    and multipliers."""

    def __init__(self, spec, terms: Terms, phi, lam, vals, fi, eps):
        s0, s1 = spec.span_points()
        P = spec.point_count
        D = [_derivs(v, eps) for v in vals]                 # excess, c0, c1, u0, u1
        if not all(np.all(np.isfinite(d)) for dd in D[:3] for d in dd):
            D = [tuple(np.where(np.isfinite(d), d, 0.0) for d in dd) for dd in D]
            bad = True
        else:
            bad = False
        self.phi, self.lam = phi, lam
        X = D[0]
        self.energy = float(np.sum(X[0]))
        g = np.zeros(P)
        np.add.at(g, s0, X[1])
        np.add.at(g, s1, X[2])
        t = terms
        Qs = np.stack([d[0] for d in D])                    # (5, K)
        self.F = t.const + np.bincount(t.eq, t.coef * Qs[t.kind, t.span], minlength=t.m)
        ga = np.stack([d[1] for d in D])[t.kind, t.span] * t.coef
        gb = np.stack([d[2] for d in D])[t.kind, t.span] * t.coef
        A = sp.csr_matrix((np.concatenate([ga, gb]), (np.concatenate([t.eq, t.eq]),
                                                      np.concatenate([s0[t.span], s1[t.span]]))), shape=(t.m, P))
        w = -lam[t.eq] * t.coef                              # the Lagrangian's weights of the terms' Hessians
        haa = X[3] + np.bincount(t.span, w * np.stack([d[3] for d in D])[t.kind, t.span], minlength=len(s0))
        hbb = X[4] + np.bincount(t.span, w * np.stack([d[4] for d in D])[t.kind, t.span], minlength=len(s0))
        hab = X[5] + np.bincount(t.span, w * np.stack([d[5] for d in D])[t.kind, t.span], minlength=len(s0))
        H = sp.csr_matrix((np.concatenate([haa, hbb, hab, hab]),
                           (np.concatenate([s0, s1, s0, s1]), np.concatenate([s0, s1, s1, s0]))), shape=(P, P))
        self.A, self.H = A[:, fi], H[fi][:, fi]
        self.r = g[fi] - self.A.T @ lam
        self.gnorm = float(np.linalg.norm(g[fi]))
        ok = not bad and np.all(np.isfinite(self.F)) and np.all(np.isfinite(self.r))
        self.fnorm = float(np.linalg.norm(self.F)) if ok else math.inf
        self.rnorm = float(np.linalg.norm(self.r)) / (1.0 + self.gnorm) if ok else math.inf
        self.merit = self.fnorm ** 2 + self.rnorm ** 2 if ok else math.inf

    def step(self, max_step: float):
        """Newton's step (dphi, dlam) on (161)/(162), (163); None where the matrix is singular."""
        n, m = self.H.shape[0], self.A.shape[0]
        M = sp.bmat([[self.H, -self.A.T], [self.A, None]], format="csc")
        try:
            d = spsolve(M, -np.concatenate([self.r, self.F]))
        except (RuntimeError, ValueError):
            return None
        d = np.asarray(d, float).ravel()
        if not np.all(np.isfinite(d)):
            return None
        dx, dl = d[:n], d[n:n + m]
        size = float(np.max(np.abs(dx), initial=0.0))
        if size > max_step:
            dx, dl = dx * (max_step / size), dl * (max_step / size)
        return dx, dl


def lagrange(spec, be, phi0: np.ndarray, codes, tol: float, *, eps: float = EPS, max_iter: int = 30,
             max_step: float = 0.2):
    """Newton on the Lagrange conditions (161)-(163) from phi0, each span on its branch `codes`
    (K,): (final KKT state, iterations, problems)."""
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    fi = np.flatnonzero(free)
    terms = Terms(spec)
    cd = np.asarray(codes, np.int64)[None]
    vals, _, solved = span_values(spec, be, phi0[None], eps, cd, STENCIL9)
    st = KKT(spec, terms, phi0, np.zeros(terms.m), [v[0] for v in vals], fi, eps)
    if math.isfinite(st.merit):        # lam: the least-squares multipliers at the start
        AAt = (st.A @ st.A.T).tocsc()
        try:
            lam = spsolve(AAt + 1e-14 * sp.identity(terms.m, format="csc"), st.A @ st.r)
            st = KKT(spec, terms, phi0, np.asarray(lam, float).ravel(), [v[0] for v in vals], fi, eps)
        except (RuntimeError, ValueError):
            pass
    its = 0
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
        st = best
    return st, its, solved


def direct(spec, be, phi0: np.ndarray, tol: float):
    """The G2 state from the start phi0: (tangents, codes, |F|, problems, note, converged)."""
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    m = Terms(spec).m
    if np.count_nonzero(free) <= m:                     # square (or fixed beyond it): the polish from phi0
        phi, codes, res, solved, note = stage(spec, be, phi0, tol)
        return phi, codes, res, solved, "direct G2 (square)" + note, codes is not None and res <= tol
    (st0,), solved = probe(spec, be, phi0[None], 1e-7, spec.ends)
    if not math.isfinite(st0.energy):
        return phi0, None, math.inf, solved, "direct G2: a span infeasible at the start", False
    st, its, n = lagrange(spec, be, phi0, st0.codes, tol)
    solved += n
    ok = st.fnorm <= tol and st.rnorm <= max(GTOL, 1e-6)
    note = (f"direct G2 (Lagrange, {its} iterations): |F| = {st.fnorm:.2g}, |grad X - A^T lam| = {st.rnorm:.2g}"
            + ("" if ok else " - not converged"))
    return st.phi, np.asarray(st0.codes, np.int64), st.fnorm, solved, note, ok
