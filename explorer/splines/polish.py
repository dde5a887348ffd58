"""Newton on a level's model: the continuous minimiser near the DP's pick, no new solves.

The DP picks from a grid; where the weight w is large the joint term makes J a narrow valley
(the curvature jumps vanish on a surface of the tangents), which a grid resolves badly.  The
model (explorer.splines.interp.LevelModel: polynomials along one branch of each span) is
smooth, so Levenberg-Marquardt steps on it converge to its minimiser in a few iterations:
derivatives of each span's excess and end curvatures by central differences of the model on a
3 x 3 stencil, the joint term Gauss-Newton (2 lam grad r grad r^T, r the jump), each step kept
in the window [-1, 1] and taken only where it lowers the model's J.
"""
from __future__ import annotations

import numpy as np

from .interp import point_tables

EPS = 1e-4                  # stencil step, in units of the window


DENSE = 64                  # free points up to this: the LM system solved dense, beyond banded / sparse


def model_values(lm, X: np.ndarray, hold: np.ndarray):
    """(excess, c0, c1) of every span at offsets X (one a point)."""
    return tuple(v[0] for v in trial_values(lm, X[None], hold))


def trial_values(lm, Xs: np.ndarray, hold: np.ndarray):
    """model_values at each row of Xs (T, points), in one evaluation of the model: (T, spans) each."""
    Xs = np.where(hold, 0.0, Xs)
    return point_tables(lm, Xs)


def _stencil(lm, X, hold):
    """Every span's (E, C0, C1) on the 3 x 3 stencil around X, as (K, 3, 3) arrays (a held
    end's single candidate repeated: its differences vanish exactly)."""
    rows = X[:, None] + EPS * np.array([-1.0, 0.0, 1.0])
    zero = np.zeros(1)
    xs = [zero if hold[i] else rows[i] for i in range(len(X))]
    t = lm.tables(xs)
    out = tuple(np.empty((len(t), 3, 3)) for _ in range(3))
    for j, T in enumerate(t):
        for k in range(3):
            out[k][j] = T[k]
    return out


def _d(T, ha: np.ndarray, hb: np.ndarray):
    """Value, gradient (da, db) and Hessian (daa, dbb, dab) of (K, 3, 3) stencil tables; ha /
    hb: the spans whose start / end is held (its derivatives 0)."""
    v = T[:, 1, 1]
    da = np.where(ha, 0.0, (T[:, 2, 1] - T[:, 0, 1]) / (2 * EPS))
    db = np.where(hb, 0.0, (T[:, 1, 2] - T[:, 1, 0]) / (2 * EPS))
    daa = np.where(ha, 0.0, (T[:, 2, 1] - 2 * v + T[:, 0, 1]) / EPS ** 2)
    dbb = np.where(hb, 0.0, (T[:, 1, 2] - 2 * v + T[:, 1, 0]) / EPS ** 2)
    dab = np.where(ha | hb, 0.0, (T[:, 2, 2] - T[:, 2, 0] - T[:, 0, 2] + T[:, 0, 0]) / (4 * EPS ** 2))
    return v, da, db, daa, dbb, dab


def _hessian(P, entries, free, dense: bool):
    """H from its (rows, cols, values) terms, restricted to the free points: a dense array
    (the terms added in order) or, beyond DENSE free points, a sparse CSC matrix (an open
    spline's band of half-width 2, a closed one's band and corners)."""
    if dense:
        H = np.zeros((P, P))
        for r_, c_, vals in entries:
            np.add.at(H, (r_, c_), vals)
        return H[np.ix_(free, free)]
    from scipy.sparse import coo_matrix
    at = np.full(P, -1, np.int64)
    at[free] = np.arange(len(free))
    r_ = np.concatenate([at[e[0]] for e in entries])
    c_ = np.concatenate([at[e[1]] for e in entries])
    v = np.concatenate([e[2] for e in entries])
    keep = (r_ >= 0) & (c_ >= 0)
    return coo_matrix((v[keep], (r_[keep], c_[keep])), shape=(len(free), len(free))).tocsc()


def _solve(Hf, mu: float, scale: np.ndarray, rhs: np.ndarray):
    """(Hf + mu diag(scale)) x = rhs, dense (np.linalg.solve) or sparse (spsolve)."""
    if isinstance(Hf, np.ndarray):
        return np.linalg.solve(Hf + mu * np.diag(scale) + 1e-300 * np.eye(len(rhs)), rhs)
    from scipy.sparse import diags
    from scipy.sparse.linalg import spsolve
    with np.errstate(all="ignore"):
        x = spsolve((Hf + diags(mu * scale + 1e-300)).tocsc(), rhs)
    if not np.all(np.isfinite(x)):
        raise np.linalg.LinAlgError("singular")
    return x


def polish(lm, cost_of, spans, joints, X0: np.ndarray, hold: np.ndarray, lam: float, *, iters: int = 6,
           xtol: float = 1e-12, with_cost: bool = False):
    """Offsets near X0 where the model's J (cost_of(excess, c0, c1)) is least (X0 if no step
    lowers it); with_cost: (offsets, the model's J there: inf where it is not finite at X0).
    spans: (start, end) point per span; joints: (span in, span out, point) each.
    g and H are assembled with scattered adds over all spans and joints at once (a point gets at
    most two span terms, so the sums are those of a loop over the spans, in any order)."""
    X = _polished(lm, cost_of, spans, joints, X0, hold, lam, iters, xtol)
    return X if with_cost else X[0]


def _polished(lm, cost_of, spans, joints, X0, hold, lam, iters, xtol):
    X = X0.copy()
    J = cost_of(*model_values(lm, X, hold))
    if not np.isfinite(J):
        return X0, J
    free = np.flatnonzero(~hold)
    if not len(free):
        return X, J
    sa = np.array([a for a, _ in spans], np.int64)
    sb = np.array([b for _, b in spans], np.int64)
    jp = np.array([p for p, _, _ in joints], np.int64)
    jq = np.array([q for _, q, _ in joints], np.int64)
    jk = np.array([k for _, _, k in joints], np.int64)
    idx = np.stack([jk, sb[jq], sa[jp]], 1) if len(joints) else np.zeros((0, 3), np.int64)
    ha, hb = hold[sa], hold[sb]
    mu = 1e-9
    for _ in range(iters):
        E, C0, C1 = _stencil(lm, X, hold)
        if not np.all(np.isfinite(E)):
            break
        P = len(X)
        g = np.zeros(P)
        _, da, db, daa, dbb, dab = _d(E, ha, hb)
        for pts, vals in ((sa, da), (sb, db)):
            np.add.at(g, pts, vals)
        entries = [(sa, sa, daa), (sb, sb, dbb), (sa, sb, dab), (sb, sa, dab)]
        if len(joints):
            c0, c0a, c0b = _d(C0, ha, hb)[:3]
            c1, c1a, c1b = _d(C1, ha, hb)[:3]
            r = c0[jq] - c1[jp]
            grad = np.stack([c0a[jq] - c1b[jp], c0b[jq], -c1a[jp]], 1)      # at (k, next, prev)
            np.add.at(g, idx.ravel(), (2 * lam * r[:, None] * grad).ravel())
            outer = 2 * lam * (grad[:, :, None] * grad[:, None, :])
            entries.append((np.repeat(idx, 3, axis=1).ravel(), np.tile(idx, (1, 3)).ravel(), outer.ravel()))
        gf, Hf = g[free], _hessian(P, entries, free, len(free) <= DENSE)
        scale = np.maximum(np.abs(np.diag(Hf) if isinstance(Hf, np.ndarray) else Hf.diagonal()), 1e-300)
        moved = False
        mus, trials = [], []             # the four damping steps, tried in order: built at once,
        for _ in range(4):               # the model evaluated at all of them in one call
            try:
                dx = _solve(Hf, mu, scale, -gf)
            except np.linalg.LinAlgError:
                mu *= 10
                continue
            Xn = X.copy()
            Xn[free] = np.clip(X[free] + dx, -1.0, 1.0)
            mus.append(mu)
            trials.append(Xn)
            mu *= 10
        if trials:
            vals = trial_values(lm, np.stack(trials), hold)
        for t, Xn in enumerate(trials):
            Jn = cost_of(*(v[t] for v in vals))
            if Jn < J:
                step = float(np.max(np.abs(Xn - X)))
                X, J = Xn, Jn
                mu = max(mus[t] / 10, 1e-12)
                moved = True
                break
        if not moved or step <= xtol:
            break
    return X, J
