"""Dynamic programming over a chain of spans (Viterbi on pairs of candidates).

The cost of a chain of spans 0..m-1 whose span j joins candidate a_j at its start to a_(j+1) at
its end is

    sum_j E_j[a_j, a_(j+1)]  +  sum_(j>=1) lam (C1_(j-1)[a_(j-1), a_j] - C0_j[a_j, a_(j+1)])^2

(E: a span's excess energy, C0 / C1: its curvature on the first / last segment, lam = w x the
squared curvature scale).  A joint couples three consecutive candidates, so the state is a
span's pair (a_j, a_(j+1)): D_j[a, b] = E_j[a, b] + min_c (D_(j-1)[c, a] + lam (C1_(j-1)[c, a]
- C0_j[a, b])^2), an (M, M, M) minimum per joint, O(m M^3) in all.
"""
from __future__ import annotations

import numpy as np


def chain(E: list, C0: list, C1: list, lam: float) -> tuple[float, np.ndarray]:
    """The least cost of the chain and the candidate index at each of its m + 1 points.

    The joint term expands as lam y^2 - 2 lam y x + lam x^2 (y = C1_(j-1)[c, a], x = C0_j[a, b]):
    the minimum over c is that of u[c, a] + v[c, a] x[a, b] with u = D + lam y^2, v = -2 lam y,
    two passes over the (M, M, M) block and an argmin."""
    m = len(E)
    D = np.asarray(E[0], float)
    back = []
    T = None
    for j in range(1, m):
        e, x = np.asarray(E[j], float), np.asarray(C0[j], float)
        y = np.asarray(C1[j - 1], float)
        u = np.ascontiguousarray((D + lam * y * y).T)           # (a, c)
        v = np.ascontiguousarray((-2.0 * lam) * y.T)
        shape = (x.shape[0], x.shape[1], u.shape[1])            # (a, b, c): c contiguous
        if T is None or T.shape != shape:
            T = np.empty(shape)
        np.multiply(v[:, None, :], x[:, :, None], out=T)
        np.add(T, u[:, None, :], out=T)
        arg = T.argmin(axis=2)                                  # (a, b) -> c
        a_idx = np.arange(shape[0])[:, None]
        best = u[a_idx, arg] + v[a_idx, arg] * x
        D = e + (best + lam * x * x)
        back.append(arg)
    flat = int(np.argmin(D))
    cost = float(D.flat[flat])
    a, b = np.unravel_index(flat, D.shape)
    path = [int(b), int(a)]
    for arg in reversed(back):
        c = int(arg[path[-1], path[-2]])
        path.append(c)
    return cost, np.array(path[::-1], np.int64)


def chain_cost(E: list, C0: list, C1: list, lam: float, path) -> float:
    """The cost of one path (a check of `chain`, and the cost of given tangents)."""
    total = 0.0
    for j in range(len(E)):
        total += float(E[j][path[j], path[j + 1]])
        if j:
            d = float(C1[j - 1][path[j - 1], path[j]] - C0[j][path[j], path[j + 1]])
            total += lam * d * d
    return total
