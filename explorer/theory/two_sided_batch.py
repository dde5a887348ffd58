"""The two-sided S-dLAC (docs/two_sided_s.md, (97)-(113''), (122)-(126)) of many problems at once: numpy,
batched over (problem, n) pairs, on the host for every backend.

    chosen_members(theta0, theta1, N, alpha) -> dict of columns, one row per problem

The row is the member (112) picks (the admissible root of (106) with |log(kappa_R/kappa_L)|
least, ties the smaller n), with delta_bar = delta* (109)/(109'); `found` is False where no n
has one.  Unlike solve_two_sided, which solves every n in 1..N-1, only a window of n is solved
(docs/two_sided_s.md, (113)): r = kappa_R/kappa_L = 1 needs n/m = psi_L/psi_R, so the window is
centred on n_c = N psi_L/(psi_L + psi_R), psi from the equal-radius biarc first (from N = 64 from
the root of one probe n, (113')), then from the best root found, until the best n lies inside its
window (and its r near 1, else every n, (113'')); pairs solved once are kept across passes.  The roots of (106) are bracketed on
GRID points of theta_I in [-pi/2, min(theta0, theta1, 0)) and refined by the Illinois method
(regula falsi), every bracket of the batch at once.  Chord frame, unit chord; theta1 may be < 0
(C-shaped data whose smooth LAC inflects, explorer.theory.inflecting): (105) needs only
theta_I < min(theta0, theta1).
"""
from __future__ import annotations

import math

import numpy as np

from ..model import forms
from .two_sided import ANGLE_TOL, delta_star, offset_floor, scales

GRID = 32                  # theta_I points per (problem, n) on which (106) is bracketed
ILLINOIS = 80              # Illinois (regula falsi) steps at most per bracket; they stop at TOL
TOL = 4e-16                # bracket width (relative to 1 + |theta_I|) at which a root is refined
WINDOW = 1                 # n_c - WINDOW .. n_c + WINDOW per pass
PROBE_N = 64               # N from which the probe (113') sets the first window's centre
KEY_SPACINGS = 1.5         # (113''): a best |log r| above this many steps of log r per n (1/n + 1/m): solve every n
PASSES = 4                 # recentring passes before the whole range 1..N-1 is solved
TERMS = 1 << 20            # (pair, theta_I, k) terms evaluated at once


def terms(t0, t1, p, N, n, dbar, ti, scale=False):
    """w_k = q_k / z_L of (97), (103), (104), (105) (times e^M, (124)) and phi_k (98), k = 0..N on
    the last axis, for pairs (rows of t0, t1, p, n, dbar: shape (J, 1) or (J,)) at ti ((J, G) or
    (J,)); with scale also M."""
    k = np.arange(N + 1, dtype=float)
    kl, kr = (t0 - ti) / n, (t1 - ti) / (N - n)                            # (105)
    a = 1.0 / p
    with np.errstate(all="ignore"):
        r = kr / kl
        dl, dr = dbar * r ** ((1 + a) / 2), dbar * r ** (-(1 + a) / 2)     # (104)
        XL, XR, cL, cR, M = scales(p, n, N, kl, kr, dl, dr)               # (103), (122)-(124)
        nn, P = np.asarray(n, float)[..., None], np.asarray(p)[..., None]
        left = k <= nn
        j = k - nn                                                         # j < 0 left of the edge
        if np.ndim(XL):
            w = np.where(left, (dl[..., None] - j) / XL[..., None], (dr[..., None] + j) / XR[..., None]) ** P
        else:
            w = np.where(left, dl[..., None] - j, dr[..., None] + j) ** P  # (97), one power
        w = np.where(left, w * np.asarray(cL)[..., None] if np.ndim(cL) else w, cR[..., None] * w)
        phi = np.where(left, np.asarray(t0)[..., None] - k * kl[..., None], ti[..., None] + j * kr[..., None])
    return (w, phi, M) if scale else (w, phi)


def _sums(t0, t1, p, N, n, dbar, ti, cos=False):
    """(106): sum w_k sin(phi_k); with cos also (107)'s sum w_k cos(phi_k) and the scale M (124)."""
    w, phi, M = terms(t0, t1, p, N, n, dbar, ti, scale=True)
    with np.errstate(all="ignore"):
        S = np.einsum("...k,...k->...", w, np.sin(phi))
        return (S, np.einsum("...k,...k->...", w, np.cos(phi)), M) if cos else S


def energy(n, N, delta_l, delta_r):
    """(110)."""
    return 2.0 * N + 2.0 * (1 / delta_l - 1 / (n + delta_l) + 1 / delta_r - 1 / (N - n + delta_r))


def _in_slices(J: int, per: int):
    step = max(1, TERMS // max(per, 1))
    for lo in range(0, J, step):
        yield slice(lo, min(J, lo + step))


def _roots(t0, t1, p, N, n, dbar):
    """Every root theta_I of (106) for the pairs (1-d arrays, one N): (pair index, theta_I)."""
    hi = np.minimum(np.minimum(t0, t1), 0.0)
    u = np.linspace(0.0, 1.0, GRID)[None, :]
    lo_end = -math.pi / 2
    top = hi - 1e-9 * (1 + np.abs(hi))
    grid = lo_end + u * (top - lo_end)[:, None]                             # (J, GRID)
    F = np.empty_like(grid)
    col = lambda v, s: v[s][:, None]  # noqa: E731
    for s in _in_slices(len(n), GRID * (N + 1)):
        F[s] = _sums(col(t0, s), col(t1, s), col(p, s), N, col(n, s), col(dbar, s), grid[s])
    ok = np.isfinite(F[:, :-1]) & np.isfinite(F[:, 1:]) & (np.sign(F[:, :-1]) * np.sign(F[:, 1:]) < 0)
    j, g = np.nonzero(ok)
    a, b, fa, fb = grid[j, g], grid[j, g + 1], F[j, g], F[j, g + 1]
    J = (t0[j], t1[j], p[j], n[j], dbar[j])
    live = np.ones(len(a), bool)
    for _ in range(ILLINOIS):                                               # every bracket at once
        live &= (np.abs(b - a) > TOL * (1 + np.abs(b))) & (fb != 0)
        L = np.flatnonzero(live)
        if not len(L):
            break
        al, bl, fal, fbl = a[L], b[L], fa[L], fb[L]
        with np.errstate(all="ignore"):
            c = bl - fbl * (bl - al) / (fbl - fal)                          # regula falsi
        # a step of at least 2 TOL toward a: a converged b (f(b) at rounding level, c == b) then
        # brackets the root within 2 TOL at once instead of bisecting the far end down to TOL (~30 steps)
        tiny = 2 * TOL * (1 + np.abs(bl))
        c = np.where(np.abs(c - bl) < tiny, bl + np.sign(al - bl) * tiny, c)
        c = np.where((c > np.minimum(al, bl)) & (c < np.maximum(al, bl)), c, 0.5 * (al + bl))
        fc = np.empty_like(c)
        for s in _in_slices(len(c), N + 1):
            fc[s] = _sums(*(v[L][s][:, None] for v in J[:2]), J[2][L][s][:, None], N, J[3][L][s][:, None],
                          J[4][L][s][:, None], c[s][:, None])[:, 0]
        flip = np.sign(fc) * np.sign(fbl) < 0                              # the root lies between c and b
        a[L] = np.where(flip, bl, al)
        fa[L] = np.where(flip, fbl, 0.5 * fal)                              # Illinois: halve the kept end
        b[L], fb[L] = c, fc
    return j, b


def _members(t0, t1, p, N, n, dbar, ti):
    """The columns of the members (pairs at their roots ti), unit chord."""
    kl, kr = (t0 - ti) / n, (t1 - ti) / (N - n)
    a = 1.0 / p
    with np.errstate(all="ignore"):
        r = kr / kl
        dl, dr = dbar * r ** ((1 + a) / 2), dbar * r ** (-(1 + a) / 2)
        C = np.empty_like(ti)
        M = np.zeros_like(ti)
        for s in _in_slices(len(ti), N + 1):
            _, Cs, Ms = _sums(t0[s, None], t1[s, None], p[s, None], N, n[s, None], dbar[s, None], ti[s, None], cos=True)
            C[s] = Cs[:, 0]
            M[s] = np.reshape(Ms, -1) if np.ndim(Ms) else Ms
        m = N - n
        excess = 2.0 * (1 / dl - 1 / (n + dl) + 1 / dr - 1 / (m + dr))      # (110) - 2N
        zl = 1.0 / C                                                        # (107)
        zr = zl * r ** (1 + p)
        q_ends = np.stack([zl * (n + dl) ** p, zl * dl ** p, zr * (m + dr) ** p], 1)   # q_0, q_n, q_N
        log_zl = -np.log(C)
        pos = p > 0
        if np.any(pos):                                                     # (124): the scaled weights
            XL, XR, cL, cR, _ = scales(p, n, N, kl, kr, dl, dr)
            lz = -M - np.log(C)
            zl, log_zl = np.where(pos, np.exp(lz), zl), np.where(pos, lz, log_zl)
            zr = np.where(pos, np.exp(lz + (1 + p) * np.log(r)), zr)
            q_ends = np.where(pos[:, None], np.stack([cL * ((n + dl) / XL) ** p / C, cL * (dl / XL) ** p / C,
                                                      cR * ((m + dr) / XR) ** p / C], 1), q_ends)
        ok = (kl > 0) & (kr > 0) & (ti >= -math.pi / 2 - ANGLE_TOL) & (ti <= ANGLE_TOL) & (C > 0)   # (111)
    return dict(theta_i=ti, kappa_l=kl, kappa_r=kr, delta_l=dl, delta_r=dr, z_l=zl, z_r=zr,
                energy=2.0 * N + excess, excess=excess, q0=q_ends[:, 0], qN=q_ends[:, 2], qmin=np.min(q_ends, 1),
                ratio=r, ok=ok, log_zl=log_zl)


FIELDS = ("n", "theta_i", "kappa_l", "kappa_r", "delta_l", "delta_r", "z_l", "z_r", "energy", "excess", "q0", "qmin",
          "log_zl")


def _solve_pairs(t0, t1, p, N, n, dbar, prob) -> dict | None:
    """Solve the pairs (problem index prob, candidate n): the columns FIELDS[1:] of every
    admissible root (111), with its problem `prob`, `n` and the (112) key (None: no root)."""
    j, ti = _roots(t0, t1, p, N, n, dbar)
    if not len(j):
        return None
    m = _members(t0[j], t1[j], p[j], N, n[j], dbar[j], ti)
    keep = np.flatnonzero(m["ok"])
    cols = {name: m[name][keep] for name in FIELDS[1:]}
    cols.update(prob=prob[j][keep], n=n[j][keep],
                key=np.round(np.abs(np.log(m["ratio"][keep])), 9))         # (112); mirror ties: the smaller n
    return cols


def _pick(store: list, todo, lo, hi, out, P: int):
    """Each problem's (112) best among the solved members of `store` whose n lies in its window
    [lo, hi] (todo: the problems, lo / hi aligned with it), written into `out` (found False where none)."""
    out["found"][todo] = False
    if not store:
        return
    cols = {k: np.concatenate([s[k] for s in store]) for k in store[0]}
    wlo, whi = np.zeros(P, np.int64), np.full(P, -1, np.int64)
    wlo[todo], whi[todo] = lo, hi
    pr, nn = cols["prob"], cols["n"]
    sel = np.flatnonzero((nn >= wlo[pr]) & (nn <= whi[pr]))
    if not len(sel):
        return
    pr, nn, key = pr[sel], nn[sel], cols["key"][sel]
    order = np.lexsort((nn, key, pr))
    first = order[np.r_[True, pr[order][1:] != pr[order][:-1]]]
    i = pr[first]
    out["found"][i], out["n"][i] = True, nn[first]
    for name in FIELDS[1:]:
        out[name][i] = cols[name][sel][first]


def mean_offsets(N, alpha) -> np.ndarray:
    """delta_bar of each problem as chosen_members takes it: delta* (109)/(109'), raised to the
    floor (126) for p > 0."""
    N, al = np.asarray(N, np.int64), np.asarray(alpha, float)
    dstar = {a: delta_star(float(a)) for a in np.unique(al)}
    return np.maximum(np.array([dstar[a] for a in al], float).reshape(al.shape), offset_floor(forms.p_of(al - 1.0), N))


EXCESS_FLOOR_DBAR = 1e3    # (180) is used where delta_bar <= this: (110)'s rounding then stays below 1e-12 of it
EXCESS_FLOOR_MARGIN = 1e-6


def excess_floor(N, alpha) -> np.ndarray:
    """A lower bound of (110) - 2N over every admissible two-sided member of the problems (N,
    alpha) (docs/two_sided_s.md (180)): 2 / (delta_bar (1 + delta_bar)), shrunk by
    EXCESS_FLOOR_MARGIN for the rounding of (104) and (110); -inf where delta_bar >
    EXCESS_FLOOR_DBAR (no bound claimed)."""
    dbar = mean_offsets(N, alpha)
    with np.errstate(all="ignore"):
        bound = 2.0 / (dbar * (1.0 + dbar)) * (1.0 - EXCESS_FLOOR_MARGIN)
    return np.where(np.isfinite(dbar) & (dbar > 0) & (dbar <= EXCESS_FLOOR_DBAR), bound, -np.inf)


def chosen_members(theta0, theta1, N, alpha) -> dict:
    """The (112) member of every problem (arrays of chord-frame angles, N, alpha; alpha < 0 or
    alpha > 1, where delta* of (109)/(109') exists): columns FIELDS, `found`, `window` (the n
    window finally solved, hi - lo + 1)."""
    t0, t1 = np.asarray(theta0, float), np.asarray(theta1, float)
    N, al = np.asarray(N, np.int64), np.asarray(alpha, float)
    P = len(t0)
    out = {name: np.full(P, np.nan) for name in FIELDS}
    out.update(n=np.zeros(P, np.int64), found=np.zeros(P, bool),
               window=np.zeros(P, np.int64))
    if not P:
        return out
    p = forms.p_of(al - 1.0)
    dbar = mean_offsets(N, al)                                             # (109), (109'), (126)
    ti0 = -np.arccos(np.clip(0.5 * (np.cos(t0) + np.cos(t1)), -1.0, 1.0))  # the equal-radius biarc
    ti0 = np.minimum(ti0, np.minimum(t0, t1) - 0.1)                        # C data: below theta1 too
    with np.errstate(all="ignore"):
        center = np.nan_to_num(np.rint(N * (t0 - ti0) / (t0 + t1 - 2 * ti0)), nan=1.0).astype(np.int64)
    width = np.full(P, WINDOW, np.int64)
    done = np.zeros(P, bool)
    store: list = []                                                       # every pair's members, solved once
    code_of = lambda pr, n: pr * (int(N.max()) + 1) + n  # noqa: E731
    solved = np.zeros(0, np.int64)                                         # codes of the pairs solved so far
    # the probe (113'): one n per problem, at the biarc's centre; its root theta_I is nearly that of
    # every n (r moves, theta_I hardly: 1e-4 over 20 n at N = 300), so n_c from it is near the best n
    # and the first window mostly holds it (the biarc's own theta_I is off by 0.5 rad at theta0 = 60 deg)
    prob = np.flatnonzero(N >= PROBE_N)                                   # small N: a wider first window instead
    n = np.clip(center[prob], 1, N[prob] - 1)
    for Nv in np.unique(N[prob]):
        g = np.flatnonzero(N[prob] == Nv)
        cols = _solve_pairs(t0[prob[g]], t1[prob[g]], p[prob[g]], int(Nv), n[g], dbar[prob[g]], prob[g])
        if cols is not None:
            store.append(cols)
    solved = code_of(prob, n)
    _pick(store, prob, n, n, out, P)
    f = out["found"]
    with np.errstate(invalid="ignore"):
        probe = np.rint(N * (t0 - out["theta_i"]) / (t0 + t1 - 2 * out["theta_i"]))
    center[f] = probe[f].astype(np.int64)
    width[N < PROBE_N] = WINDOW + 1
    for attempt in range(PASSES + 1):
        todo = np.flatnonzero(~done)
        if not len(todo):
            break
        whole = attempt == PASSES
        lo = np.where(whole, 1, np.clip(center[todo] - width[todo], 1, N[todo] - 1))
        hi = np.where(whole, N[todo] - 1, np.clip(center[todo] + width[todo], 1, N[todo] - 1))
        cnt = hi - lo + 1
        prob = np.repeat(todo, cnt)
        n = np.repeat(lo, cnt) + (np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt))
        code = code_of(prob, n)
        new_pair = ~np.isin(code, solved)                                  # a recentred window: only its new n
        prob, n = prob[new_pair], n[new_pair]
        solved = np.concatenate([solved, code[new_pair]])
        for Nv in np.unique(N[prob]):
            g = np.flatnonzero(N[prob] == Nv)
            cols = _solve_pairs(t0[prob[g]], t1[prob[g]], p[prob[g]], int(Nv), n[g], dbar[prob[g]], prob[g])
            if cols is not None:
                store.append(cols)
        _pick(store, todo, np.ones_like(lo), N[todo] - 1, out, P)       # the best of every n solved so far
        out["window"][todo] = hi - lo + 1
        f = out["found"][todo]
        ti = out["theta_i"][todo]
        with np.errstate(invalid="ignore"):
            new = np.rint(N[todo] * (t0[todo] - ti) / (t0[todo] + t1[todo] - 2 * ti))
        nb = out["n"][todo]
        with np.errstate(all="ignore"):                                    # (113''): r of the best near 1, else every n
            near = np.abs(np.log(out["kappa_r"][todo] / out["kappa_l"][todo])) <= KEY_SPACINGS * (1 / nb + 1 / (N[todo] - nb))
        inside = f & near & ((nb > lo) | (lo == 1)) & ((nb < hi) | (hi == N[todo] - 1)) & (new >= lo) & (new <= hi)
        done[todo[inside | whole]] = True
        center[todo[f]] = new[f].astype(np.int64)
        width[todo[~f]] *= 3                                               # nothing near n_c: a wider window
    return out


def members_at(theta0, theta1, N, alpha, n, dbar=None) -> dict:
    """The two-sided member of every problem at its own inflection edge n (arrays of chord-frame
    angles, N, alpha, n with 1 <= n <= N - 1; dbar: the mean offset (104), default delta* of
    (109)/(109')): among the admissible roots (111) of (106) at that n the one (112) picks (|log
    kappa_R / kappa_L| least).  Columns FIELDS, qN (the last segment, unit chord) and `found`.
    Unlike chosen_members n is not chosen: the member moves continuously with the angles where
    its root of (106) is simple (docs/spline.md (145)), what the spline's G2 polish needs."""
    t0, t1 = np.atleast_1d(np.asarray(theta0, float)), np.atleast_1d(np.asarray(theta1, float))
    P = len(t0)
    N = np.broadcast_to(np.asarray(N, np.int64), (P,))
    al = np.broadcast_to(np.asarray(alpha, float), (P,))
    n = np.broadcast_to(np.asarray(n, np.int64), (P,))
    out = {name: np.full(P, np.nan) for name in FIELDS + ("qN",)}
    out.update(n=n.copy(), found=np.zeros(P, bool))
    p = forms.p_of(al - 1.0)
    if dbar is None:
        dstar = {a: delta_star(float(a)) for a in np.unique(al)}
        db = np.maximum(np.array([dstar[a] for a in al]), offset_floor(p, N))   # (109), (109'), (126)
    else:
        db = np.broadcast_to(np.asarray(dbar, float), (P,)).copy()
    for Nv in np.unique(N):
        g = np.flatnonzero((N == Nv) & (n >= 1) & (n <= Nv - 1))
        if not len(g):
            continue
        j, ti = _roots(t0[g], t1[g], p[g], int(Nv), n[g], db[g])
        if not len(j):
            continue
        m = _members(t0[g][j], t1[g][j], p[g][j], int(Nv), n[g][j], db[g][j], ti)
        keep = np.flatnonzero(m["ok"])
        pr = g[j][keep]
        key = np.abs(np.log(m["ratio"][keep]))                             # (112)
        order = np.lexsort((key, pr))
        first = order[np.r_[True, pr[order][1:] != pr[order][:-1]]] if len(order) else order
        i = pr[first]
        out["found"][i] = True
        for name in FIELDS[1:] + ("qN",):
            out[name][i] = m[name][keep][first]
    return out
