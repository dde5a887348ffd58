"""Two-sided S members at tangents near a solved one: the root of (106) followed by the secant
method from the solved member's theta_I instead of bracketed on a grid (docs/spline.md (175)).

The G2 polish and the direct solve need a two-sided span (docs/two_sided_s.md (97)-(112)) at its
tangents and at a stencil of neighbours 1e-7 .. 2e-4 rad away (finite differences).  At a fixed
inflection edge n the member is the root theta_I of G(theta_I; theta0, theta1) = 0 (106), simple
where the polish works (147), so a neighbour's root lies within O(|d theta|) of the centre's:

    theta_(k+1) = theta_k - G(theta_k) (theta_k - theta_(k-1)) / (G(theta_k) - G(theta_(k-1))),
    theta_0 = theta_I(centre),  theta_1 = theta_0 + 1e-7                                       (175)

converges superlinearly in 4-6 evaluations of (106) (N + 1 terms each) where the bracketing of
explorer.theory.two_sided_batch.members_at evaluates it at 32 grid points and refines every
bracket (some 50 evaluations).  The root followed is the centre's continuation: the member whose
end curvatures are differentiated.  Where the secant does not converge to an admissible root
(111) the caller solves the neighbour in full (`span_members`).  Columns as span_members'.
"""
from __future__ import annotations

import math

import numpy as np

from ..model import forms
from ..theory import two_sided_batch as tsb
from ..pipeline.twosided import forward_ends, solved_frames
from ..theory.two_sided import delta_star, offset_floor

SECANT = 10                 # secant steps at most (175)
FOLLOW = 5e-3               # a stencil point's root this close to its centre's: the centre's continuation (179)
ROOT_TOL = 4e-16            # |step| / (1 + |theta|) at which the root is taken (two_sided_batch.TOL)
FIRST = 1e-7                # the secant's second point, radians from the centre's root


class _Lean:
    """(106), G = sum_k w_k sin(phi_k), for pairs (1-d arrays, p <= 0: the plain weights (97), (103)
    with (104), (105)) at theta_I = x ((J,) or (J, G)): two_sided_batch._sums' sum without its scale
    (M = 0 there), the same operations element by element (so bitwise the same), with what does not
    depend on x computed once; where the pairs share their edge n (a span's stencil) the terms left
    and right of it are computed on their own columns instead of both everywhere."""

    def __init__(self, t0, t1, p, N: int, n, dbar):
        self.t0, self.t1, self.p, self.dbar, self.n = t0, t1, p, dbar, n
        self.Nn = N - n
        self.e = (1 + 1.0 / p) / 2
        self.p1 = 1 + p
        self.k = np.arange(N + 1, dtype=float)
        self.one = int(n[0]) if len(n) and np.all(n == n[0]) else None
        if self.one is None:
            self.j = self.k[None, :] - n.astype(float)[:, None]
            self.left = self.k[None, :] <= n.astype(float)[:, None]

    def __call__(self, x, s=None):
        pick = (lambda v: v) if s is None else (lambda v: v[s])
        t0, t1, p, dbar, n, Nn, e, p1 = (pick(v) for v in (self.t0, self.t1, self.p, self.dbar, self.n, self.Nn,
                                                             self.e, self.p1))
        if np.ndim(x) == 2:
            t0, t1, p, dbar, n, Nn, e, p1 = (v[:, None] for v in (t0, t1, p, dbar, n, Nn, e, p1))
        k = self.k
        with np.errstate(all="ignore"):
            kl, kr = (t0 - x) / n, (t1 - x) / Nn
            r = kr / kl
            dl, dr = dbar * r ** e, dbar * r ** -e
            P, X = p[..., None], x[..., None]
            if self.one is not None:
                c = self.one + 1
                jl, jr = k[:c] - float(self.one), k[c:] - float(self.one)
                w = np.empty(np.shape(x) + (len(k),))
                phi = np.empty_like(w)
                w[..., :c] = (dl[..., None] - jl) ** P
                w[..., c:] = (r ** p1)[..., None] * (dr[..., None] + jr) ** P
                phi[..., :c] = t0[..., None] - k[:c] * kl[..., None]
                phi[..., c:] = X + jr * kr[..., None]
            else:
                j, left = pick(self.j), pick(self.left)
                if np.ndim(x) == 2:
                    j, left = j[:, None, :], left[:, None, :]
                w = np.where(left, dl[..., None] - j, dr[..., None] + j) ** P
                w = np.where(left, w, (r ** p1)[..., None] * w)
                phi = np.where(left, t0[..., None] - k * kl[..., None], X + j * kr[..., None])
            return np.einsum("...k,...k->...", w, np.sin(phi))


def _g(t0, t1, p, N: int, n, dbar, x):
    """(106)'s G of the pairs at x (p <= 0; _Lean)."""
    return _Lean(t0, t1, p, N, n, dbar)(x)


def _secant(t0, t1, p, N: int, n, dbar, ti):
    """(175) for the pairs (1-d arrays, one N) from the roots ti: (theta_I, converged)."""
    if np.all(p <= 0):
        lean = _Lean(t0, t1, p, N, n, dbar)
        g = lambda x, s: lean(x, None if len(s) == len(t0) else s)  # noqa: E731
    else:
        g = lambda x, s: tsb._sums(t0[s, None], t1[s, None], p[s, None], N, n[s, None], dbar[s, None], x[:, None])[:, 0]  # noqa: E731
    every = np.arange(len(ti))
    x0, x1 = ti.copy(), ti + FIRST
    f0, f1 = g(x0, every), g(x1, every)
    done = np.zeros(len(ti), bool)
    for _ in range(SECANT):
        live = np.flatnonzero(~done & np.isfinite(f0) & np.isfinite(f1) & (f1 != f0))
        done[np.flatnonzero(f1 == 0)] = True
        if not len(live):
            break
        with np.errstate(all="ignore"):
            x2 = x1[live] - f1[live] * (x1[live] - x0[live]) / (f1[live] - f0[live])
        step = np.abs(x2 - x1[live])
        x0[live], f0[live] = x1[live], f1[live]
        x1[live] = x2
        f1[live] = g(x2, live)
        done[live[step <= ROOT_TOL * (1 + np.abs(x2))]] = True
    return x1, done & np.isfinite(x1)


def _one_bracket(t0, t1, p, N: int, n, dbar, th):
    """Whether the grid of members_at's bracketing (explorer.theory.two_sided_batch._roots: GRID
    points of theta_I in [-pi/2, min(theta0, theta1, 0))) has exactly one sign change of (106) for
    each pair, and th lies in that bracket (then members_at's member at n is the root th, (179))."""
    hi = np.minimum(np.minimum(t0, t1), 0.0)
    u = np.linspace(0.0, 1.0, tsb.GRID)[None, :]
    top = hi - 1e-9 * (1 + np.abs(hi))
    grid = -math.pi / 2 + u * (top + math.pi / 2)[:, None]
    if np.all(p <= 0):          # (106) in the lean form, bitwise _sums' (the signs are all that is used)
        F = _Lean(t0, t1, p, N, n, dbar)(grid)
    else:
        F = tsb._sums(t0[:, None], t1[:, None], p[:, None], N, n[:, None], dbar[:, None], grid)
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(F[:, :-1]) & np.isfinite(F[:, 1:]) & (np.sign(F[:, :-1]) * np.sign(F[:, 1:]) < 0)
    one = np.count_nonzero(ok, axis=1) == 1
    g = np.argmax(ok, axis=1)
    rows = np.arange(len(th))
    return one & (th >= grid[rows, g]) & (th <= grid[rows, g + 1])


def near_members(x0, y0, t0, x1, y1, t1, N, alpha, n, reverse, theta_i, group: int = 0) -> dict:
    """The two-sided member of G1 problems (world frame, arrays, as
    explorer.pipeline.twosided.span_members) at edge n, its root of (106) followed from theta_i
    (the solved member's at nearby tangents, chord frame): found, excess, c0, c1, u0, u1, theta_i.

    group = S > 0: the problems come in groups of S, a centre and its stencil, theta_i a root at
    the tangents of a nearby state (the last iteration's, (179)): a centre is found only where its
    root is the one members_at would bracket (one sign change on its grid, th inside it), a
    stencil point only where its centre is and its root lies within FOLLOW of the centre's (the
    centre's continuation, as (175) follows it); the caller solves the others as before."""
    theta_i = np.atleast_1d(np.asarray(theta_i, np.float64))
    N, n, rev, fr, ns = solved_frames(x0, y0, t0, x1, y1, t1, N, n, reverse)
    P = len(N)
    al = float(alpha)
    p = np.full(P, forms.p_of(al - 1.0))
    out = dict(found=np.zeros(P, bool), excess=np.full(P, np.nan), c0=np.zeros(P), c1=np.zeros(P),
               u0=np.full(P, np.nan), u1=np.full(P, np.nan), theta_i=np.full(P, np.nan),
               kappa_l=np.full(P, np.nan), kappa_r=np.full(P, np.nan))
    Ns = np.unique(N)
    dbar = {int(v): max(delta_star(al), float(offset_floor(p[0], int(v)))) for v in Ns}     # (109) per N, once
    for Nv in Ns:
        g = np.flatnonzero((N == Nv) & (ns >= 1) & (ns <= Nv - 1) & np.isfinite(theta_i))
        if not len(g):
            continue
        db = np.full(len(g), dbar[int(Nv)])
        th, ok = _secant(fr.theta0[g], fr.theta1[g], p[g], int(Nv), ns[g], db, theta_i[g])
        m = tsb._members(fr.theta0[g], fr.theta1[g], p[g], int(Nv), ns[g], db, th)
        finite, ends = forward_ends(m, fr.mirror[g], fr.ell[g], Nv, ns[g], rev[g])     # as span_members
        out["found"][g] = ok & m["ok"] & finite & (m["qmin"] >= forms.MIN_SEGMENT)
        out["theta_i"][g], out["kappa_l"][g], out["kappa_r"][g] = th, m["kappa_l"], m["kappa_r"]
        out["excess"][g] = m["excess"]
        for k in ("c0", "c1", "u0", "u1"):
            out[k][g] = ends[k]
    if group:                           # (179): the centres' roots members_at's, the stencils' their continuation
        found, th = out["found"].reshape(-1, group), out["theta_i"].reshape(-1, group)
        c = np.flatnonzero(found[:, 0])
        cen = np.zeros(len(found), bool)
        if len(c):
            i = c * group
            db = np.array([dbar[int(v)] for v in N[i]])
            for Nv in np.unique(N[i]):
                h = np.flatnonzero(N[i] == Nv)
                cen[c[h]] = _one_bracket(fr.theta0[i[h]], fr.theta1[i[h]], p[i[h]], int(Nv), ns[i[h]], db[h],
                                         th[c[h], 0])
        with np.errstate(invalid="ignore"):
            near = np.abs(th - th[:, :1]) <= FOLLOW
        out["found"] = (found & near & cen[:, None]).ravel()
    return out
