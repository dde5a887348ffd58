"""alpha = 1 rows of a whole batch at once: explorer.theory.logspiral vectorised over problems.

    s_rows(frames, N, all_n=False) -> dict    S: every candidate n of (85) (all_n: also (83)/(84))
    c_rows(frames, N) -> dict                 C: the roots of the limit of (72)

`frames` are the problems' Frames (explorer.model.problem), N their N.  Every member of every
problem in one set of columns, in (problem, n, root) order: problem (an index into frames), n
(C: 0), b (the root: log ratio of the spiral, S (80), or log beta, C (72)), status (the row's
status where `row`; else why the root has no member: z_nonpositive (79), q0_nonpositive (71),
non_finite: a segment below MIN_SEGMENT or the member collapsing in the world frame) and, for
the rows, the columns of explorer.pipeline.solve (z, ratio, beta, q0, kappa, energy,
energy_direct, residual_91, excess).  The arithmetic is logspiral's, element for element
(solve_s / solve_c per problem give bitwise the same roots and rows): the grid of b, the sign
changes of the scaled sums of (80)/(72) on it, the safeguarded Newton steps of
explorer.theory.roots.newton_bisect on every bracket at once, z (79) or q_0 (71), the checks,
then the energies (the a -> 0 limits of (89)/(87)) and the residual of (91).  Numpy only;
candidates are grouped by N and cut into slices of at most GRID_TERMS grid terms.
"""
from __future__ import annotations

import numpy as np

from kernels.status import STATUS

from ..model import forms
from ..model.problem import Frames, collapsing
from .logspiral import B_MAX, GRID, MIN_SEGMENT, TOL, _grid

GRID_TERMS = 1 << 21             # grid points x terms of the scaled sums evaluated at once
PAIRS = 1 << 20                  # terms of the (problem, n) pairs (or C problems) taken at once
MAXITER = 200                    # as newton_bisect
CERTAIN_ULPS = 4.0               # the signs from Horner's rule: margin over the rounding bound
EPS = float(np.finfo(float).eps)
TINY = 1e-290                    # and over the underflow of e^{b j} (absolute)
BLOCK = 16                       # grid points bounded by one sum of absolute values
KEYS = ("problem", "n", "slot", "b", "status", "row", "z", "ratio", "beta", "q0", "kappa", "energy",
        "energy_direct", "residual_91", "excess")


def _slices(count: int):
    step = max(1, GRID_TERMS // (4 * GRID))          # candidates: (candidates, GRID) arrays
    return [slice(i, i + step) for i in range(0, count, step)]


def _horner(coef, z):
    """sum_i coef_i z^i by Horner's rule (coef: (R, D + 1), D >= 2; z: (M,)): (R, M)."""
    h = coef[:, -1:] * z
    h += coef[:, -2:-1]
    for i in range(coef.shape[1] - 3, -1, -1):
        h *= z
        h += coef[:, i:i + 1]
    return h


def _upper(absc, z, up: bool):
    """sum_i |coef|_i z^i at the grid points z (monotone: increasing if up), bounded above by
    its value at every BLOCK-th one (the sum increases with z >= 0): (R, M)."""
    M = len(z)
    at = np.minimum(np.arange(BLOCK - 1, M + BLOCK - 1, BLOCK), M - 1) if up else np.arange(0, M, BLOCK)
    return np.repeat(_horner(absc, z[at]), BLOCK, 1)[:, :M]


def _brackets(J, SN, jmax, jmin, poly):
    """The sign changes of the scaled sums on the grid (logspiral._roots): per bracket its
    candidate, ends lo < hi, f(lo) (its sign) and Newton's start (lo where f(lo) = 0, else the
    midpoint).  The signs come from the sums as polynomials in e^{-|b| g} (poly: _s_poly /
    _c_poly), by Horner's rule, where they are certain: |value| above a bound of the rounding
    of both its and logspiral's sums (CERTAIN_ULPS; |b| <= B_MAX); the other grid points (near
    a root of (80) or (72)) get logspiral's sum itself, so the signs, and the brackets, are its own."""
    b = _grid()
    (low, low_abs), (high, high_abs), g, D = poly
    K = J.shape[1]
    neg = int(np.sum(b <= 0))                          # the grid is increasing
    with np.errstate(under="ignore"):
        zn, zp = np.exp(b[:neg] * g), np.exp(-b[neg:] * g)
        f = np.concatenate([_horner(low, zn), _horner(high, zp)], 1)
        m = np.concatenate([_upper(low_abs, zn, True), _upper(high_abs, zp, False)], 1)
    m *= (CERTAIN_ULPS * EPS * (5 * B_MAX * jmax + K + 4 * D + 8))[:, None]
    m += TINY
    unsure = ~(np.abs(f) > m)
    if unsure.any():
        c, i = np.nonzero(unsure)
        for sl in _pair_slices(K, len(c)):
            cc, ii = c[sl], i[sl]
            top = np.maximum(b[ii] * jmax[cc], b[ii] * jmin[cc])
            with np.errstate(under="ignore"):
                w = np.exp(b[ii][:, None] * J[cc] - top[:, None])
            f[cc, ii] = forms.row_sum(w * SN[cc], 1)
    sg = np.sign(f)
    hit = sg[:, :-1] * sg[:, 1:] <= 0
    hit[:, 1:] &= ~(f[:, 1:-1] == 0.0)
    c, i = np.nonzero(hit)
    lo, hi, flo = b[i], b[i + 1], f[c, i]
    return c, lo, hi, flo, np.where(flo == 0.0, lo, 0.5 * (lo + hi))


def _pair_slices(K: int, count: int):
    step = max(1, GRID_TERMS // K)
    return [slice(i, i + step) for i in range(0, count, step)]


def _s_poly(SN, n, N: int):
    """S: the scaled sum of (80) is sum_j C_j e^{b j} (b <= 0) and sum_i C_{D-i} e^{-b i} (b > 0),
    C_j the sum of the sines of the terms with |k - n| = j, D = max(n, N - n): (coefficients,
    their absolute sums) of both, g = 1, D."""
    R = len(n)
    D = np.maximum(n, N - n)
    j = np.arange(N + 1)[None, :]
    right, left = n[:, None] + j, n[:, None] - j
    r = np.arange(R)[:, None]
    sr = np.where(right <= N, SN[r, np.minimum(right, N)], 0.0)
    sl = np.where((left >= 0) & (j > 0), SN[r, np.maximum(left, 0)], 0.0)
    C, A = sr + sl, np.abs(sr) + np.abs(sl)
    i = D[:, None] - j
    Ch = np.where(i >= 0, C[r, np.maximum(i, 0)], 0.0)
    Ah = np.where(i >= 0, A[r, np.maximum(i, 0)], 0.0)
    return (C, A), (Ch, Ah), 1.0, D.astype(float)


def _c_poly(SN, N: int):
    """C: the scaled sum of (72) in e^{b/N} (b <= 0) and e^{-b/N} (b > 0), as _s_poly."""
    R = len(SN)
    return (SN, np.abs(SN)), (SN[:, ::-1], np.abs(SN[:, ::-1])), 1.0 / N, np.full(R, float(N))


def _newton(J, SN, jmax, jmin, c, a, b, fa, x):
    """newton_bisect on every bracket at once (the same steps, bracket by bracket): the roots."""
    a, b, fa, x = a.copy(), b.copy(), fa.copy(), x.copy()
    out = np.empty(len(c))
    act = np.arange(len(c))
    for _ in range(MAXITER):
        if not len(act):
            break
        xa, ca = x[act], c[act]
        Jc, Sc = J[ca], SN[ca]
        top = np.maximum(xa * jmax[ca], xa * jmin[ca])
        w = np.exp(xa[:, None] * Jc - top[:, None])
        f = forms.row_sum(w * Sc, 1)
        df = forms.row_sum(w * Jc * Sc, 1) - f * np.where(xa > 0, jmax[ca], jmin[ca])    # d(scaled)/db
        zero = f == 0.0
        same = (f > 0) == (fa[act] > 0)
        A, FA, B = np.where(same, xa, a[act]), np.where(same, f, fa[act]), np.where(same, b[act], xa)
        mid = 0.5 * (A + B)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = np.where(df != 0, xa - f / df, mid)
        xn = np.where((np.minimum(A, B) < xn) & (xn < np.maximum(A, B)), xn, mid)
        conv = np.abs(xn - xa) <= TOL * np.maximum(1.0, np.abs(xa))
        out[act[zero]] = xa[zero]
        fin = conv & ~zero
        out[act[fin]] = xn[fin]
        a[act], fa[act], b[act], x[act] = A, FA, B, xn
        act = act[~(zero | conv)]
    out[act] = x[act]
    return out


def _roots(J, PH, jmax, jmin, poly):
    """Every root of the scaled sums sum_k e^{b J_k} sin(PH_k) (rows: candidates of one length
    K; poly(SN, rows): their polynomials, _s_poly / _c_poly), in candidate then bracket order:
    (candidate, root b, slot of the root)."""
    SN = np.sin(PH)
    parts = []
    for sl in _slices(len(J)):
        c, lo, hi, flo, x = _brackets(J[sl], SN[sl], jmax[sl], jmin[sl], poly(SN[sl], sl))
        parts.append((c + sl.start, _newton(J[sl], SN[sl], jmax[sl], jmin[sl], c, lo, hi, flo, x)))
    c = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
    b = np.concatenate([p[1] for p in parts]) if parts else np.zeros(0)
    first = np.searchsorted(c, c)                      # c is sorted: the slot within the candidate
    return c, b, np.arange(len(c)) - first


def _members(frames: Frames, p, N: int, q, phi, n, b, shape: str):
    """logspiral._solution on every member at once (frames indexed by p; q, phi (R, N + 1)):
    representable and not collapsing (else non_finite), and the row columns."""
    R = len(p)
    ell = frames.ell[p]
    with np.errstate(all="ignore"):
        pts = forms.polyline(q, phi)                                                        # (73)
        vertices = frames.to_world(p, pts / ell[:, None, None])
        d = np.diff(vertices, axis=1)
        keep = (np.all(np.isfinite(q), 1) & np.all(q > 0, 1) & np.all(np.isfinite(vertices), (1, 2))
                & np.all((d[..., 0] != 0) | (d[..., 1] != 0), 1))
        keep &= ~collapsing(vertices, np.ones((R, N + 1), bool))
        u = q[:, 1:] / q[:, :-1]
        lu = np.log(u)
        res = lu[:, 1:] - lu[:, :-1]
        target = np.zeros_like(res)
        if shape == "S":                        # the jump of log u at the inflection edge
            r = np.arange(R)
            target[r, n - 1] = lu[r, n] - lu[r, n - 1]
            energy = 2 * N + 2 * N * b * b      # the limit of (89)
        else:
            energy = 2 * N + 2 * b * b / N
        direct = 2 * N + 2 * forms.row_sum(np.log(u) ** 2, 1)      # the limit of (87)
        residual = np.max(np.abs(res - target), 1)          # (91)
        ratio = np.exp(b)
    return keep, dict(z=q[np.arange(R), n] if shape == "S" else np.full(R, np.nan),
                      ratio=ratio if shape == "S" else np.full(R, np.nan),
                      beta=ratio if shape == "C" else np.full(R, np.nan), q0=q[:, 0], energy=energy,
                      energy_direct=direct, residual_91=residual, excess=energy - 2 * N)


def _columns(parts: list[dict]) -> dict:
    if not parts:
        ints = ("problem", "n", "slot", "status")
        return {k: np.zeros(0, np.int64 if k in ints else bool if k == "row" else np.float64) for k in KEYS}
    out = {k: np.concatenate([p[k] for p in parts]) for k in KEYS}
    perm = np.lexsort((out["slot"], out["n"], out["problem"]))
    return {k: v[perm] for k, v in out.items()}


def _outcome(R: int, p, n, slot, b, status, kappa):
    out = dict(problem=p, n=n, slot=slot, b=b, status=status, row=np.zeros(R, bool), kappa=kappa)
    for k in ("z", "ratio", "beta", "q0", "energy", "energy_direct", "residual_91", "excess"):
        out[k] = np.full(R, np.nan)
    return out


def _finish(frames, part, N, q, w_ok, phi, shape):
    """Rows for the roots passing the segment checks (w_ok), members made by _members."""
    idx = np.flatnonzero(w_ok)
    if len(idx):
        keep, vals = _members(frames, part["problem"][idx], N, q[idx], phi[idx], part["n"][idx],
                              part["b"][idx], shape)
        part["status"][idx[~keep]] = STATUS["non_finite"]
        part["row"][idx[keep]] = True
        for k, v in vals.items():
            part[k][idx] = v
    return part


def s_rows(frames: Frames, N: np.ndarray, all_n: bool = False) -> dict:
    """logspiral.solve_s on every problem (every frame S-shaped): the members' columns."""
    N = np.asarray(N, np.int64)
    solvable = [STATUS["ok"]] + ([STATUS["violates_83"], STATUS["violates_84"]] if all_n else [])
    parts = []
    for NN in np.unique(N):
        probs = np.flatnonzero(N == NN)
        step = max(1, PAIRS // ((int(NN) - 1) * (int(NN) + 1)))     # (pairs, N + 1) terms
        for s0 in range(0, len(probs), step):
            pr = np.repeat(probs[s0:s0 + step], NN - 1)
            n = np.tile(np.arange(1, NN), len(probs[s0:s0 + step]))
            kappa, theta_i, status = forms.s_candidates(frames.theta0[pr], frames.theta1[pr], np.full(len(n), NN), n)
            keep = np.isin(status, solvable)
            parts.append(_s_group(frames, int(NN), pr[keep], n[keep], kappa[keep], theta_i[keep], status[keep]))
    return _columns(parts)


def _s_group(frames, N, pr, n, kappa, theta_i, status) -> dict:
    k = np.arange(N + 1)
    J = np.abs(k[None, :] - n[:, None]).astype(float)
    PH = theta_i[:, None] + J * kappa[:, None]
    c, b, slot = _roots(J, PH, J.max(1), J.min(1), lambda SN, sl: _s_poly(SN, n[sl], N))
    R = len(c)
    part = _outcome(R, pr[c], n[c], slot, b, status[c].astype(np.int64), kappa[c])
    if not R:
        return part
    Jc, PHc = J[c], PH[c]
    bj = b[:, None] * Jc
    w = np.exp(bj - np.max(bj, 1)[:, None])                               # the largest term 1
    ell = frames.ell[pr[c]]
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        zz = ell / forms.row_sum(w * np.cos(PHc), 1)                             # (79), times e^(max b j)
        q = zz[:, None] * w
    pos = (zz > 0) & np.isfinite(zz)
    part["status"][~pos] = STATUS["z_nonpositive"]
    seg = pos & (np.min(q, 1) >= MIN_SEGMENT * ell)
    part["status"][pos & ~seg] = STATUS["non_finite"]
    return _finish(frames, part, N, q, seg, PHc, "S")


def c_rows(frames: Frames, N: np.ndarray) -> dict:
    """logspiral.solve_c on every problem (every frame C-shaped): the members' columns."""
    N = np.asarray(N, np.int64)
    parts = []
    for NN in np.unique(N):
        probs = np.flatnonzero(N == NN)
        step = max(1, PAIRS // (int(NN) + 1))
        for s0 in range(0, len(probs), step):
            parts.append(_c_group(frames, int(NN), probs[s0:s0 + step]))
    return _columns(parts)


def _c_group(frames, N, pr) -> dict:
    k = np.arange(N + 1)
    kappa = (frames.theta0[pr] - frames.theta1[pr]) / N
    PH = frames.theta0[pr][:, None] - k[None, :] * kappa[:, None]
    J = np.broadcast_to(k / N, PH.shape)
    c, b, slot = _roots(J, PH, np.ones(len(pr)), np.zeros(len(pr)), lambda SN, sl: _c_poly(SN, N))
    R = len(c)
    part = _outcome(R, pr[c], np.zeros(R, np.int64), slot, b, np.full(R, STATUS["ok"], np.int64), kappa[c])
    if not R:
        return part
    PHc = PH[c]
    w = np.exp(b[:, None] * k[None, :] / N)
    ell = frames.ell[pr[c]]
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        q0 = ell / forms.row_sum(w * np.cos(PHc), 1)                             # (71)
        q = q0[:, None] * w
    pos = q0 > 0
    part["status"][~pos] = STATUS["q0_nonpositive"]
    seg = pos & (np.min(q, 1) >= MIN_SEGMENT * ell)
    part["status"][pos & ~seg] = STATUS["non_finite"]
    return _finish(frames, part, N, q, seg, PHc, "C")
