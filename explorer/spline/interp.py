"""Candidate grids of one search level and the maps from solved candidates to DP candidates.

A point's window is centre + h x [-1, 1].  Solved candidates ("samples") lie on the Chebyshev
points of the second kind (the ends and, for an odd count, the centre included); the DP's
candidates are `M` points spaced evenly on the window.  Where a span's chosen members all lie
on one branch (shape, inflection edge n, root) its tables are smooth and are carried to the DP
grid by tensor-product polynomial interpolation (barycentric form, exact at the nodes); where
they do not (a switch of n or shape makes a kink or a jump), or a sample is infeasible, by
piecewise-linear interpolation, a DP candidate being infeasible where a sample it leans on is.
"""
from __future__ import annotations

import numpy as np


def chebyshev_nodes(m: int) -> np.ndarray:
    """m Chebyshev points of the second kind on [-1, 1], ascending (m = 1: the centre)."""
    if m == 1:
        return np.zeros(1)
    x = -np.cos(np.pi * np.arange(m) / (m - 1))
    if m % 2:
        x[m // 2] = 0.0
    return x


def even_nodes(m: int) -> np.ndarray:
    return np.zeros(1) if m == 1 else np.linspace(-1.0, 1.0, m)


def poly_matrix(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """L with L @ f(nodes) = the interpolating polynomial at x (Chebyshev-2 barycentric weights)."""
    m = len(nodes)
    if m == 1:
        return np.ones((len(x), 1))
    w = (-1.0) ** np.arange(m)
    w[0] *= 0.5
    w[-1] *= 0.5
    d = x[:, None] - nodes[None, :]
    hit = np.abs(d) <= 1e-14
    with np.errstate(divide="ignore", invalid="ignore"):
        t = w[None, :] / d
        L = t / np.sum(t, axis=1, keepdims=True)
    rows = hit.any(axis=1)
    if rows.any():
        L[rows] = hit[rows]
    return L


def linear_matrix(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation from ascending nodes to x (inside [nodes[0], nodes[-1]])."""
    m = len(nodes)
    if m == 1:
        return np.ones((len(x), 1))
    j = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, m - 2)
    t = np.clip((x - nodes[j]) / (nodes[j + 1] - nodes[j]), 0.0, 1.0)
    L = np.zeros((len(x), m))
    L[np.arange(len(x)), j] = 1.0 - t
    L[np.arange(len(x)), j + 1] += t
    L[np.abs(L) < 1e-15] = 0.0
    return L


class LevelModel:
    """The tables of every span of one level as functions of the points' offsets (units of h).

    spans: (start point, end point) of each span; nodes: each point's sample nodes; branches:
    per span its branches feasible at every pair, with the closed-form excess of each
    (explorer.spline.spans.Branch, a function of its parameter), or None (the span is not
    smooth, see the module doc); interpolated False: the samples are the DP candidates (tables
    as solved).  A smooth span's member at a candidate is its branch of least excess there, as
    the choice of the minimum-energy member (Sec. 7.2) picks it."""

    def __init__(self, pairs, spans, nodes: list, branches: list, interpolated: bool, valid=None,
                 lam_inflection: float = 0.0):
        self.pairs, self.spans, self.nodes, self.interpolated = pairs, spans, nodes, interpolated
        self.valid = valid            # valid(j, branch, xa, xb) -> bool table, or None: always valid
        self.lam = lam_inflection     # a span's cost: excess + lam (2 ci)^2 (explorer.spline.search)
        self.lift = []
        for j in range(len(spans)):
            if interpolated and branches[j] is not None:
                self.lift.append([(b.param, np.log(np.abs(b.c0)), np.log(np.abs(b.c1)), np.sign(b.c0.flat[0]),
                                   np.sign(b.c1.flat[0]), f, b,
                                   np.log(b.ci) if np.all(b.ci > 0) else None) for b, f in branches[j]])
            else:
                self.lift.append(None)

    def span_cost(self, excess, ci):
        return excess + self.lam * (2.0 * ci) ** 2 if self.lam else excess

    def smooth(self, j: int) -> bool:
        return self.lift[j] is not None

    def tables(self, xs: list) -> list:
        """(cost, c0, c1) of every span on the candidates xs (one array a point, in [-1, 1]); the
        cost is the excess energy plus the inflection term (span_cost)."""
        if not self.interpolated:                 # xs are sample nodes: the tables as solved
            idx = [np.searchsorted(nd, x) for nd, x in zip(self.nodes, xs)]
            out = []
            for j, (a, b) in enumerate(self.spans):
                ix = np.ix_(idx[a], idx[b])
                p = self.pairs
                out.append((self.span_cost(p.excess[j][ix], p.ci[j][ix]), p.c0[j][ix], p.c1[j][ix]))
            return out
        poly, lin = {}, {}
        out = []
        for j, (a, b) in enumerate(self.spans):
            if self.lift[j] is not None:
                for i in (a, b):
                    if i not in poly:
                        poly[i] = poly_matrix(self.nodes[i], xs[i])
                parts = []
                for lift in self.lift[j]:
                    ex, k0, k1, kin = _smooth_tables(lift, poly[a], poly[b])
                    ex = self.span_cost(ex, kin)
                    if self.valid is not None:
                        ok = self.valid(j, lift[6], xs[a], xs[b])
                        if ok is not None:
                            ex = np.where(ok, ex, np.inf)
                    parts.append((ex, k0, k1))
                if len(parts) == 1:
                    out.append(parts[0])
                    continue
                E = np.stack([p[0] for p in parts])
                k = np.argmin(E, axis=0)[None]
                out.append(tuple(np.take_along_axis(np.stack([p[t] for p in parts]), k, axis=0)[0]
                                 for t in range(3)))
            else:
                for i in (a, b):
                    if i not in lin:
                        lin[i] = linear_matrix(self.nodes[i], xs[i])
                ex, k0, k1, kin = _linear_tables(self.pairs, j, lin[a], lin[b])
                out.append((self.span_cost(ex, kin), k0, k1))
        return out


def _smooth_tables(lift, La, Lb) -> tuple:
    """Along one branch: the member's parameter (s = a log(beta) for C, log(delta) for S), mapped
    back by the closed form excess_of ((89) or its C analogue, minus 2N), and log |c0|,
    log |c1| (their signs are the branch's), interpolated by polynomials."""
    param, l0, l1, s0, s1, excess_of, _, li = lift
    with np.errstate(over="ignore", invalid="ignore"):
        k0 = s0 * np.exp(La @ l0 @ Lb.T)
        k1 = s1 * np.exp(La @ l1 @ Lb.T)
        ex = excess_of(La @ param @ Lb.T)
        kin = np.exp(La @ li @ Lb.T) if li is not None else np.zeros_like(ex)
    ok = np.isfinite(ex) & np.isfinite(k0) & np.isfinite(k1) & np.isfinite(kin)
    return (np.where(ok, np.maximum(ex, 0.0), np.inf), np.where(ok, k0, 0.0), np.where(ok, k1, 0.0),
            np.where(ok, kin, 0.0))


def _linear_tables(pairs, j: int, La, Lb) -> tuple:
    """Piecewise-linear; a candidate is infeasible where a sample it leans on is."""
    feasible = np.isfinite(pairs.excess[j])
    out = [La @ np.where(feasible, T, 0.0) @ Lb.T for T in (pairs.excess[j], pairs.c0[j], pairs.c1[j], pairs.ci[j])]
    bad = (La > 0).astype(float) @ (~feasible).astype(float) @ (Lb > 0).T.astype(float) > 0
    out[0] = np.where(bad, np.inf, np.maximum(out[0], 0.0))
    return tuple(out)
