"""Newton on a level's model: the continuous minimiser near the DP's pick, no new solves.

The DP picks from a grid; where the weight w is large the joint term makes J a narrow valley
(the curvature jumps vanish on a surface of the tangents), which a grid resolves badly.  The
model (explorer.spline.interp.LevelModel: polynomials along one branch of each span) is
smooth, so Levenberg-Marquardt steps on it converge to its minimiser in a few iterations:
derivatives of each span's excess and end curvatures by central differences of the model on a
3 x 3 stencil, the joint term Gauss-Newton (2 lam grad r grad r^T, r the jump), each step kept
in the window [-1, 1] and taken only where it lowers the model's J.
"""
from __future__ import annotations

import numpy as np

EPS = 1e-4                  # stencil step, in units of the window


def model_values(lm, X: np.ndarray, hold: np.ndarray):
    """(excess, c0, c1) of every span at offsets X (one a point)."""
    xs = [np.zeros(1) if hold[i] else X[i:i + 1] for i in range(len(X))]
    t = lm.tables(xs)
    return (np.array([e[0, 0] for e, _, _ in t]), np.array([c[0, 0] for _, c, _ in t]),
            np.array([c[0, 0] for _, _, c in t]))


def _stencil(lm, X, hold):
    xs = [np.zeros(1) if hold[i] else X[i] + EPS * np.array([-1.0, 0.0, 1.0]) for i in range(len(X))]
    return lm.tables(xs)


def _d(T, ha: bool, hb: bool):
    """Value, gradient (da, db) and Hessian (daa, dbb, dab) of a span table on its stencil
    (a held end has size 1 and zero derivatives)."""
    ia = 0 if ha else 1
    ib = 0 if hb else 1
    v = T[ia, ib]
    da = 0.0 if ha else (T[2, ib] - T[0, ib]) / (2 * EPS)
    db = 0.0 if hb else (T[ia, 2] - T[ia, 0]) / (2 * EPS)
    daa = 0.0 if ha else (T[2, ib] - 2 * v + T[0, ib]) / EPS ** 2
    dbb = 0.0 if hb else (T[ia, 2] - 2 * v + T[ia, 0]) / EPS ** 2
    dab = 0.0 if (ha or hb) else (T[2, 2] - T[2, 0] - T[0, 2] + T[0, 0]) / (4 * EPS ** 2)
    return v, da, db, daa, dbb, dab


def polish(lm, cost_of, spans, joints, X0: np.ndarray, hold: np.ndarray, lam: float, *, iters: int = 6,
           xtol: float = 1e-12) -> np.ndarray:
    """Offsets near X0 where the model's J (cost_of(excess, c0, c1)) is least (X0 if no step
    lowers it).  spans: (start, end) point per span; joints: (span in, span out, point) each."""
    X = X0.copy()
    J = cost_of(*model_values(lm, X, hold))
    if not np.isfinite(J):
        return X0
    free = np.flatnonzero(~hold)
    if not len(free):
        return X
    mu = 1e-9
    for _ in range(iters):
        t = _stencil(lm, X, hold)
        if not all(np.all(np.isfinite(e)) for e, _, _ in t):
            break
        P = len(X)
        g = np.zeros(P)
        H = np.zeros((P, P))
        dC0, dC1 = [], []
        for j, (a, b) in enumerate(spans):
            E, C0, C1 = t[j]
            v, da, db, daa, dbb, dab = _d(E, hold[a], hold[b])
            g[a] += da
            g[b] += db
            H[a, a] += daa
            H[b, b] += dbb
            H[a, b] += dab
            H[b, a] += dab
            dC0.append(_d(C0, hold[a], hold[b])[:3])
            dC1.append(_d(C1, hold[a], hold[b])[:3])
        for p, q, k in joints:
            c0, c0a, c0b = dC0[q]
            c1, c1a, c1b = dC1[p]
            r = c0 - c1
            grad = np.zeros(P)
            grad[k] += c0a - c1b
            grad[spans[q][1]] += c0b
            grad[spans[p][0]] -= c1a
            g += 2 * lam * r * grad
            H += 2 * lam * np.outer(grad, grad)
        gf, Hf = g[free], H[np.ix_(free, free)]
        scale = np.maximum(np.abs(np.diag(Hf)), 1e-300)
        moved = False
        for _ in range(4):
            try:
                dx = np.linalg.solve(Hf + mu * np.diag(scale) + 1e-300 * np.eye(len(free)), -gf)
            except np.linalg.LinAlgError:
                mu *= 10
                continue
            Xn = X.copy()
            Xn[free] = np.clip(X[free] + dx, -1.0, 1.0)
            Jn = cost_of(*model_values(lm, Xn, hold))
            if Jn < J:
                step = float(np.max(np.abs(Xn - X)))
                X, J = Xn, Jn
                mu = max(mu / 10, 1e-12)
                moved = True
                break
            mu *= 10
        if not moved or step <= xtol:
            break
    return X
