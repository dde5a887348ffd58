"""search="fast": a coarse DP, a few refining DP rounds, then Newton on J (opt-in: docs/spline.md).

1. **Coarse round**: every free point gets M evenly spaced candidates phi_i + h [-1, 1] (h =
   `window`, the centre among them); all spans' M x M candidate pairs are ONE solve_batch call
   (columns built with numpy, explorer.splines.spans.solve_flat), and the DP on pairs of
   candidates (explorer.splines.dp, numpy arrays (K, M, M)) picks the chain of least J.
2. **Refining rounds** (`rounds`): the window shrinks to `M_refine` candidates spanning two of the
   last round's grid steps around its pick; one batch and one DP a round.  The rounds follow a
   continuation in the weight (w_r = w / 10^(rounds - r), never below `continuation`), so the
   coarse grids see the basin of the small weight and the last round the narrow valley of w.
3. **Newton** (explorer.splines.newton.newton_phase): from the last pick, one batch an iteration
   (every span's 6-point stencil and the line search's trials), to the continuous minimiser.

A closed spline's cycle is cut at two consecutive points held at their current angles, in two
DP passes a round half-way round from each other.  Cost: K (M_coarse^2 + rounds M_refine^2) problems in
1 + rounds batches, then about 36 K problems a Newton iteration; the DP is O(K M^3).
"""
from __future__ import annotations

import math

import numpy as np

from ..model.errors import DLACError
from ..model.problem import wrap_angles
from . import dp
from .spans import solve_flat


def tables(spec, be, phi: np.ndarray, X: np.ndarray, user: np.ndarray, lam_i: float):
    """Every span's (E, C0, C1), shape (K, M, M), over the candidates phi_i + X[i] (X: (P, M));
    a held point has its first candidate only (the others cost inf).  One batch; (tables, problems)."""
    P, M = X.shape
    s0, s1 = spec.span_points()
    K = len(s0)
    valid = np.ones((P, M), bool)
    valid[user, 1:] = False
    mask = valid[s0][:, :, None] & valid[s1][:, None, :]
    span, a, b = np.nonzero(mask)
    t0 = wrap_angles(phi[s0[span]] + X[s0[span], a])
    t1 = wrap_angles(phi[s1[span]] + X[s1[span], b])
    ex, c0, c1, ci, _ = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, span, t0, t1, be)
    E = np.full((K, M, M), np.inf)
    C0, C1 = np.zeros((K, M, M)), np.zeros((K, M, M))
    with np.errstate(over="ignore", invalid="ignore"):
        E[span, a, b] = ex + lam_i * (2.0 * ci) ** 2 if lam_i else ex
    C0[span, a, b], C1[span, a, b] = c0, c1
    return (E, C0, C1), len(span)


def pick(spec, T, X: np.ndarray, user: np.ndarray, lam: float):
    """The DP's least model cost and the candidate index it picks at every point (a held point:
    its candidate 0, the current angle)."""
    P, M = X.shape
    K = spec.span_count
    allowed = np.ones((P, M), bool)
    allowed[user, 1:] = False
    if not spec.closed:
        cost, path = _chain(spec, T, np.arange(K), allowed, lam)
        return cost, path
    idx = np.zeros(P, np.int64)
    cost = math.inf
    for c in (0, K // 2):               # two passes, the cut (c, c + 1) held at its last pick
        al = allowed.copy()
        for i in (c, (c + 1) % K):
            al[i] = np.arange(M) == idx[i]
        m, path = _chain(spec, T, (c + np.arange(K)) % K, al, lam)
        if math.isfinite(m):
            cost = m
            idx[(c + np.arange(K + 1)) % K] = path
    return cost, idx


def _chain(spec, T, order: np.ndarray, allowed: np.ndarray, lam: float):
    """dp.chain over the spans `order` on the allowed candidates; (cost, index at each of its
    points).  A closed chain's last span ends at its first point (held: one candidate), and the
    joint there couples the last span's c1 with the first span's c0 at the held pair."""
    s0, s1 = spec.span_points()
    E, C0, C1 = (A[order] for A in T)
    E = np.where(allowed[s0[order]][:, :, None] & allowed[s1[order]][:, None, :], E, np.inf)
    if spec.closed:
        k0 = int(np.argmax(allowed[s0[order[0]]]))
        k1 = int(np.argmax(allowed[s1[order[0]]]))
        E[-1] = E[-1] + lam * (C1[-1] - C0[0][k0, k1]) ** 2
    with np.errstate(invalid="ignore"):
        cost, path = dp.chain(list(E), list(C0), list(C1), lam)
    return (cost if math.isfinite(cost) else math.inf), path


def rounds_of(spec, opt) -> list:
    """(M, half-width factor, weight) of the coarse round and the refining rounds."""
    R = opt.rounds
    w = spec.weight
    lo = opt.continuation if opt.continuation else w
    out = [(opt.M_coarse, None, max(min(w, lo), w / 10.0 ** R))]
    for r in range(1, R + 1):
        out.append((opt.M_refine, r, max(min(w, lo), w / 10.0 ** (R - r)) if r < R else w))
    return out


def coarse_to_fine(spec, be, opt, phi: np.ndarray, user: np.ndarray):
    """Steps 1 and 2; returns (tangents, problems solved, rounds run)."""
    P = spec.point_count
    L2 = float(np.mean(spec.chords())) ** 2
    lam_of = lambda w: w * L2  # noqa: E731
    solved = 0
    h = opt.window
    step = h
    for M, r, w in rounds_of(spec, opt):
        if r is not None:
            h = step                        # two grid steps of the last round, centred on its pick
        nodes = np.linspace(-1.0, 1.0, M) if M > 1 else np.zeros(1)
        nodes = np.concatenate([[0.0], nodes[nodes != 0.0]])   # candidate 0: the current angle
        X = np.broadcast_to(h * nodes, (P, len(nodes))).copy()
        T, n = tables(spec, be, phi, X, user, lam_of(w) if spec.inflection else 0.0)
        solved += n
        if r is None:
            _check(spec, T)
        cost, idx = pick(spec, T, X, user, lam_of(w))
        if math.isfinite(cost):
            phi = wrap_angles(np.where(user, phi, phi + X[np.arange(P), idx]))
        step = 2.0 * h / max(M - 1, 1)
    return phi, solved


def _check(spec, T) -> None:
    s0, s1 = spec.span_points()
    E = T[0]
    for j in range(len(E)):
        if not np.any(np.isfinite(E[j])):
            raise DLACError(f"{spec.label()}: span {j} (point {s0[j]} -> point {s1[j]}): no feasible dLAC at any "
                            f"candidate tangent pair")


def fast(spec, be, opt, phi: np.ndarray, *, lam: float, lam_i: float, into, out):
    """The whole search: coarse-to-fine DP, then Newton at w; (phi, J, Newton iterations,
    problems, converged, reason)."""
    from .newton import newton_phase, probe
    user = np.zeros(spec.point_count, bool)
    user[list(spec.fixed)] = True
    if np.all(user):
        return phi, math.nan, 0, 0, True, "every tangent fixed"
    phi, solved = coarse_to_fine(spec, be, opt, phi, user)
    (st,), n = probe(spec, phi[None], opt.eps, be, lam, lam_i, into, out)
    solved += n
    if not st.finite:
        raise DLACError(f"{spec.label()}: no chain of feasible spans at the candidate tangents")
    st, its, n, converged, reason = newton_phase(spec, be, st, lam=lam, lam_i=lam_i, into=into, out=out,
                                                 tol=opt.tol, window=opt.restart, eps=opt.eps,
                                                 max_iter=opt.max_levels, user=user)
    return st.phi, st.J, its, solved + n, converged, reason
