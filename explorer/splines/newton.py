"""The tangents of a dLAC spline by Newton's method on J, one batch of G1 problems an iteration.

J(phi) = sum_i X_i(phi_a, phi_b) + lam sum_j r_j^2 (+ lam sum_S (2 ci)^2 with spec.inflection),
r_j = c0_(out) - c1_(into) the curvature jump at joint j (Remark 5.1), lam = w L^2 (see
explorer.splines.search).  Every span's X, c0, c1 and ci are solved at its current pair and at
five neighbours (a 6-point stencil, step eps: (0,0), (+-1,0), (0,+-1), (1,1)); central
differences give their gradients and second derivatives (the mixed one forward), so J's
gradient g and its full Hessian H (2 lam (grad r grad r^T + r Hess r) for the joints) are
assembled from one batch, every span's problems built as arrays.  The step solves
(H + mu D) dx = -g (Levenberg-Marquardt: mu > 0 only where H is not positive definite or a step
failed), kept in a trust region |dx|_inf <= Delta; the trial's stencil is the next batch (its
centre gives the trial's J, so a step costs one solve_batch call).  Converged when the Newton
step from an accepted point is below tol: J is then within O(tol^2) of the local minimum.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve, cho_solve_banded, cholesky_banded

from ..model.problem import wrap_angles
from .spans import solve_flat

STENCIL = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1]], np.float64)


class Stencil:
    """Values and derivatives of every span's (cost, c0, c1) at one set of tangents; `code`: the
    chosen member's branch (shape, n, root) at each stencil point."""

    def __init__(self, phi, X, c0, c1, code, eps: float, lam: float, into, out):
        self.phi, self.X, self.c0, self.c1, self.code, self.eps = phi, X, c0, c1, code, eps
        self.finite = bool(np.all(np.isfinite(X)))
        with np.errstate(over="ignore", invalid="ignore"):
            r = c0[out, 0] - c1[into, 0]
            J = float(np.sum(X[:, 0]) + lam * np.sum(r * r))
        self.J = J if math.isfinite(J) else math.inf
        self.r = r

    def straddled(self, spec) -> np.ndarray:
        """Points whose stencil crosses a branch change of a span beside them (a kink or a jump
        of J there: its differences are no derivatives)."""
        s0, s1 = spec.span_points()
        c = self.code
        sa = (c[:, 1] != c[:, 0]) | (c[:, 2] != c[:, 0]) | (c[:, 5] != c[:, 0])
        sb = (c[:, 3] != c[:, 0]) | (c[:, 4] != c[:, 0]) | (c[:, 5] != c[:, 0])
        out = np.zeros(spec.point_count, bool)
        out[s0[sa]] = True
        out[s1[sb]] = True
        return out

    def derivs(self, F: np.ndarray):
        """(value, d/da, d/db, d2/da2, d2/db2, d2/dadb) of a (K, 6) stencil table."""
        e = self.eps
        f0 = F[:, 0]
        return (f0, (F[:, 1] - F[:, 2]) / (2 * e), (F[:, 3] - F[:, 4]) / (2 * e),
                (F[:, 1] - 2 * f0 + F[:, 2]) / e ** 2, (F[:, 3] - 2 * f0 + F[:, 4]) / e ** 2,
                (F[:, 5] - F[:, 1] - F[:, 3] + f0) / e ** 2)


def probe(spec, phis: np.ndarray, eps: float, be, lam: float, lam_i: float, into, out):
    """The stencils of T sets of tangents (phis: (T, P)), all in one batch; (stencils, problems)."""
    T, K, S = len(phis), spec.span_count, len(STENCIL)
    s0, s1 = spec.span_points()
    t0 = phis[:, s0][:, :, None] + eps * STENCIL[None, None, :, 0]
    t1 = phis[:, s1][:, :, None] + eps * STENCIL[None, None, :, 1]
    span = np.broadcast_to(np.arange(K)[None, :, None], t0.shape).ravel()
    ex, c0, c1, ci, code = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, span, wrap_angles(t0.ravel()),
                                      wrap_angles(t1.ravel()), be)
    with np.errstate(over="ignore", invalid="ignore"):
        X = ex + lam_i * (2.0 * ci) ** 2 if lam_i else ex
    X, c0, c1, code = (v.reshape(T, K, S) for v in (X, c0, c1, code))
    return [Stencil(phis[t], X[t], c0[t], c1[t], code[t], eps, lam, into, out) for t in range(T)], len(span)


def gradient_hessian(st: Stencil, spec, lam: float, into, out):
    """g and H of J at the stencil's tangents (dense, P x P)."""
    P = spec.point_count
    s0, s1 = spec.span_points()
    _, xa, xb, xaa, xbb, xab = st.derivs(st.X)
    g = np.zeros(P)
    H = np.zeros((P, P))
    np.add.at(g, s0, xa)
    np.add.at(g, s1, xb)
    np.add.at(H, (s0, s0), xaa)
    np.add.at(H, (s1, s1), xbb)
    np.add.at(H, (s0, s1), xab)
    np.add.at(H, (s1, s0), xab)
    if len(into):
        _, qa, qb, qaa, qbb, qab = (d[out] for d in st.derivs(st.c0))     # c0 of the span out of j
        _, pa, pb, paa, pbb, pab = (d[into] for d in st.derivs(st.c1))    # c1 of the span into j
        idx = np.stack([s0[into], s1[into], s1[out]], 1)                  # prev, j, next
        G = np.stack([-pa, qa - pb, qb], 1)                               # grad r
        Hr = np.zeros((len(into), 3, 3))                                  # Hess r
        Hr[:, 0, 0], Hr[:, 1, 1], Hr[:, 2, 2] = -paa, qaa - pbb, qbb
        Hr[:, 0, 1] = Hr[:, 1, 0] = -pab
        Hr[:, 1, 2] = Hr[:, 2, 1] = qab
        r = st.r
        np.add.at(g, idx, 2 * lam * r[:, None] * G)
        np.add.at(H, (idx[:, :, None], idx[:, None, :]),
                  2 * lam * (G[:, :, None] * G[:, None, :] + r[:, None, None] * Hr))
    return g, H


def _step(g: np.ndarray, H: np.ndarray, mu: float, band: int | None = None):
    """The LM step (H + mu diag) dx = -g, mu raised until the matrix is positive definite.
    band: H's half bandwidth (an open spline's: 2), solved banded (O(P)); None: dense."""
    diag = np.diag(H)
    d = np.maximum(np.abs(diag), 1e-12 * max(1.0, float(np.max(np.abs(diag), initial=0.0))))
    if band is not None:
        m = len(g)
        ab = np.zeros((band + 1, m))
        for k in range(band + 1):                   # upper form: ab[band - k, j] = H[j - k, j]
            ab[band - k, k:] = np.diagonal(H, k)
    for _ in range(40):
        try:
            if band is None:
                dx = cho_solve(cho_factor(H + mu * np.diag(d), check_finite=False), -g, check_finite=False)
            else:
                a = ab.copy()
                a[band] += mu * d
                dx = cho_solve_banded((cholesky_banded(a, check_finite=False), False), -g, check_finite=False)
            if np.all(np.isfinite(dx)):
                return dx, mu
        except (LinAlgError, ValueError):
            pass
        mu = max(10.0 * mu, 1e-8)
    return np.zeros_like(g), mu


TRIALS = 0.25 ** np.arange(6)          # the line search's step fractions, one batch


def newton_phase(spec, be, st, *, lam: float, lam_i: float, into, out, tol: float, window: float,
                 eps: float, max_iter: int, user):
    """Tangents from phi0; returns (phi, J, iterations, problems solved, converged, reason).

    Each iteration: the step dx on the points whose stencils lie on one branch (the others
    held), and the trials phi + t dx for t in TRIALS, every trial's stencil in the same batch;
    the trial of least J is taken (a step that crosses a branch's edge - where a member stops
    satisfying (83)/(84) J can jump - is cut back to the part before it)."""
    solved = 0
    delta, mu = window, 0.0
    for it in range(1, max_iter + 1):
        fi = np.flatnonzero(~user & ~st.straddled(spec))
        if not len(fi):
            return st, it - 1, solved, True, "every free tangent sits on a branch edge"
        g, H = gradient_hessian(st, spec, lam, into, out)
        gf, Hf = g[fi], H[np.ix_(fi, fi)]
        dxf, mu = _step(gf, Hf, mu, None if spec.closed else 2)
        size = float(np.max(np.abs(dxf), initial=0.0))
        if size <= tol and mu == 0.0:
            return st, it - 1, solved, True, f"the Newton step is below tol = {tol:g}"
        if size > delta:
            dxf *= delta / size
            size = delta
        dx = np.zeros_like(st.phi)
        dx[fi] = dxf
        trials, n = probe(spec, wrap_angles(st.phi[None] + TRIALS[:, None] * dx[None]), eps, be, lam, lam_i,
                          into, out)
        solved += n
        Js = np.array([t.J if t.finite else math.inf for t in trials])
        k = int(np.argmin(Js))
        if Js[k] < st.J:
            st = trials[k]
            taken = size * TRIALS[k]
            if k == 0 and size >= 0.99 * delta:
                delta = min(2.0 * delta, window)
            elif k > 0:
                delta = max(taken, tol)
            mu = mu / 10.0 if mu > 1e-6 else 0.0
            if taken <= tol:
                return st, it, solved, True, f"the step is below tol = {tol:g}"
        else:
            delta = TRIALS[-1] * size * 0.25
            mu = max(4.0 * mu, 1e-6)
            if delta <= 1e-3 * tol:
                return st, it, solved, True, "no step lowers J (the trust region shrank below tol / 1000)"
    return st, max_iter, solved, False, f"stopped after {max_iter} Newton iterations"


MOVES = np.concatenate([-(4.0 ** np.arange(-10, 0)), 4.0 ** np.arange(-10, 0), [-0.5, 0.5]])   # radians


def colours(spec) -> list:
    """Classes of points three or more apart (cyclically for a closed spline): moving the points
    of one class changes disjoint terms of J, so their changes add."""
    P = spec.point_count
    idx = np.arange(P)
    if not spec.closed or P % 3 == 0:
        return [idx[idx % 3 == c] for c in range(3)]
    head = P - P % 3
    return [idx[(idx % 3 == c) & (idx < head)] for c in range(3)] + [np.array([i]) for i in range(head, P)]


def coordinate_round(spec, st: Stencil, pts: np.ndarray, be, lam: float, lam_i: float, user):
    """Batched coordinate moves of the free points `pts` (one colour): each point's best move of
    MOVES by the true J of what it changes (its two spans, the joints at their ends), every
    point and move in one batch, all points moved at once.  Returns (tangents or None, problems)."""
    P, K = spec.point_count, spec.span_count
    pts = pts[~user[pts]]
    if not len(pts) or (spec.closed and P < 4):
        return None, 0
    s0, s1 = spec.span_points()
    into_of, out_of = np.full(P, -1), np.full(P, -1)
    into_of[s1], out_of[s0] = np.arange(K), np.arange(K)
    is_joint = np.zeros(P, bool)
    is_joint[joint_points_of(spec)] = True
    sin, sout = into_of[pts], out_of[pts]                                       # (p,)
    m = len(MOVES)
    have = np.stack([sin >= 0, sout >= 0], 1)                                   # (p, 2)
    sp = np.stack([sin, sout], 1)
    qs, ks = np.nonzero(have)
    spv = np.repeat(sp[qs, ks], m)
    mv = np.tile(MOVES, len(qs))
    moved0 = np.repeat(ks == 1, m)                 # the span out of the point moves its start
    t0 = st.phi[s0[spv]] + np.where(moved0, mv, 0.0)
    t1 = st.phi[s1[spv]] + np.where(moved0, 0.0, mv)
    ex, c0, c1, ci, _ = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, spv, wrap_angles(t0), wrap_angles(t1), be)
    with np.errstate(over="ignore", invalid="ignore"):
        X = ex + lam_i * (2.0 * ci) ** 2 if lam_i else ex
    T = {}
    for name, vals, cur in (("X", X, st.X[:, 0]), ("c0", c0, st.c0[:, 0]), ("c1", c1, st.c1[:, 0])):
        t = np.zeros((len(pts), 2, m))
        t[qs, ks] = vals.reshape(len(qs), m)
        base = np.where(have, cur[np.maximum(sp, 0)], 0.0)[:, :, None]
        T[name] = (t, np.broadcast_to(base, t.shape))
    c0c, c1c = st.c0[:, 0], st.c1[:, 0]

    def part(which):                                # J's terms that the point changes
        X, k0, k1 = (T[n][which] for n in ("X", "c0", "c1"))
        with np.errstate(over="ignore", invalid="ignore"):
            tot = np.where(have[:, :, None], X, 0.0).sum(1)
            here = (have[:, 0] & have[:, 1] & is_joint[pts])[:, None]
            tot = tot + np.where(here, lam * (k0[:, 1] - k1[:, 0]) ** 2, 0.0)
            a = s0[np.maximum(sin, 0)]              # the joint at the start of the span in
            ok = ((sin >= 0) & is_joint[a])[:, None]
            prev = into_of[a]
            tot = tot + np.where(ok, lam * (k0[:, 0] - c1c[np.maximum(prev, 0)][:, None]) ** 2, 0.0)
            b = s1[np.maximum(sout, 0)]             # the joint at the end of the span out
            ok = ((sout >= 0) & is_joint[b])[:, None]
            nxt = out_of[b]
            tot = tot + np.where(ok, lam * (c0c[np.maximum(nxt, 0)][:, None] - k1[:, 1]) ** 2, 0.0)
        return np.where(np.isfinite(tot), tot, np.inf)

    new, cur = part(0), part(1)[:, :1]
    k = np.argmin(new, axis=1)
    gain = cur[:, 0] - new[np.arange(len(pts)), k]
    go = gain > 0
    if not np.any(go):
        return None, len(spv)
    phi = st.phi.copy()
    phi[pts[go]] += MOVES[k[go]]
    return wrap_angles(phi), len(spv)


def joint_points_of(spec) -> np.ndarray:
    return np.arange(spec.point_count) if spec.closed else np.arange(1, spec.point_count - 1)


def newton(spec, be, phi0: np.ndarray, *, lam: float, lam_i: float, into, out, tol: float, window: float,
           eps: float, max_iter: int, rounds: int = 60):
    """Tangents from phi0; returns (phi, J, iterations, problems solved, converged, reason).
    Newton to a smooth minimum, then coordinate rounds (explorer.splines.newton.coordinate_round,
    colours 0, 1, 2) that step over the branch edges Newton stops at, Newton again after a move."""
    user = np.zeros(spec.point_count, bool)
    user[list(spec.fixed)] = True
    (st,), solved = probe(spec, phi0[None], eps, be, lam, lam_i, into, out)
    if not st.finite or not math.isfinite(st.J):
        return phi0, st.J, 0, solved, False, "a span is infeasible at the start tangents"
    if np.all(user):
        return phi0, st.J, 0, solved, True, "every tangent fixed"
    its, idle, reason, converged = 0, 0, "", False
    classes = colours(spec)
    for rnd in range(rounds):
        st, k, n, conv, reason = newton_phase(spec, be, st, lam=lam, lam_i=lam_i, into=into, out=out, tol=tol,
                                              window=window, eps=eps, max_iter=max_iter, user=user)
        its += k
        solved += n
        while idle < len(classes):
            phi, n = coordinate_round(spec, st, classes[(rnd + idle) % len(classes)], be, lam, lam_i, user)
            solved += n
            if phi is None:
                idle += 1
                continue
            (nst,), n = probe(spec, phi[None], eps, be, lam, lam_i, into, out)
            solved += n
            if nst.finite and nst.J < st.J:
                st, idle = nst, 0
                break
            idle += 1
        if idle >= len(classes):
            converged = conv
            break
    return st.phi, st.J, its, solved, converged, reason
