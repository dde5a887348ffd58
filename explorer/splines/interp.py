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

from kernels import reference as ref

from ..pipeline.solve import SHAPE_S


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
    per span its branches feasible at every pair (explorer.spline.spans.Branch), or None (the
    span is not smooth, see the module doc); N: each span's N; interpolated False: the samples
    are the DP candidates (tables as solved); valid(j, n, xa, xb): for an S branch n, where it
    is a member at the candidates (bool, (len(n), len(xa), len(xb))), None: everywhere.  A
    smooth span's member at a candidate is its valid branch of least excess there, as the
    choice of the minimum-energy member (Sec. 7.2) picks it.  A span's cost is its excess plus
    lam_inflection (2 ci)^2."""

    def __init__(self, pairs, spans, nodes: list, branches: list, N, interpolated: bool, valid=None,
                 lam_inflection: float = 0.0):
        self.pairs, self.spans, self.nodes, self.interpolated = pairs, spans, nodes, interpolated
        self.valid, self.lam, self.N = valid, lam_inflection, np.asarray(N)
        self.lift = []
        for j in range(len(spans)):
            bs = branches[j] if interpolated else None
            if not bs:
                self.lift.append(None)
                continue
            with np.errstate(divide="ignore"):
                self.lift.append(dict(
                    param=np.stack([b.param for b in bs]), l0=np.stack([np.log(np.abs(b.c0)) for b in bs]),
                    l1=np.stack([np.log(np.abs(b.c1)) for b in bs]),
                    li=np.stack([np.log(b.ci) if b.shape == SHAPE_S else np.zeros_like(b.ci) for b in bs]),
                    s0=np.array([np.sign(b.c0.flat[0]) for b in bs])[:, None, None],
                    s1=np.array([np.sign(b.c1.flat[0]) for b in bs])[:, None, None],
                    is_s=np.array([b.shape == SHAPE_S for b in bs])[:, None, None],
                    n=np.array([b.n for b in bs])[:, None, None]))

    def span_cost(self, excess, ci):
        return excess + self.lam * (2.0 * ci) ** 2 if self.lam else excess

    def smooth(self, j: int) -> bool:
        return self.lift[j] is not None

    def tables(self, xs: list) -> list:
        """(cost, c0, c1) of every span on the candidates xs (one array a point, in [-1, 1])."""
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
            lift = self.lift[j]
            if lift is None:
                for i in (a, b):
                    if i not in lin:
                        lin[i] = linear_matrix(self.nodes[i], xs[i])
                ex, k0, k1, kin = _linear_tables(self.pairs, j, lin[a], lin[b])
                out.append((self.span_cost(ex, kin), k0, k1))
                continue
            for i in (a, b):
                if i not in poly:
                    poly[i] = poly_matrix(self.nodes[i], xs[i])
            ex, k0, k1 = self._smooth(j, lift, poly[a], poly[b], xs[a], xs[b])
            if ex.shape[0] == 1:
                out.append((ex[0], k0[0], k1[0]))
                continue
            k = np.argmin(ex, axis=0)[None]
            out.append(tuple(np.take_along_axis(t, k, axis=0)[0] for t in (ex, k0, k1)))
        return out

    def _smooth(self, j, lift, La, Lb, xa, xb):
        """Every branch of span j by polynomials along it: its parameter (s = a log(beta) for C,
        log(delta) for S) mapped back by the closed form of the excess ((89), or its C analogue,
        minus 2N), log |c0|, log |c1| (their signs are the branch's) and log ci."""
        N = int(self.N[j])
        up = lambda T: La[None] @ T @ Lb.T[None]  # noqa: E731
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            p = up(lift["param"])
            k0 = lift["s0"] * np.exp(up(lift["l0"]))
            k1 = lift["s1"] * np.exp(up(lift["l1"]))
            is_s = lift["is_s"]
            ex = np.where(is_s, ref.s_energy(np.exp(p), lift["n"], N), ref.c_energy(p, N)) - 2.0 * N
            kin = np.where(is_s, np.exp(up(lift["li"])), 0.0)
        ok = np.isfinite(ex) & np.isfinite(k0) & np.isfinite(k1) & np.isfinite(kin)
        ex = np.where(ok, self.span_cost(np.maximum(ex, 0.0), np.where(ok, kin, 0.0)), np.inf)
        if self.valid is not None and np.any(is_s):
            v = self.valid(j, lift["n"][:, 0, 0], xa, xb)
            if v is not None:
                ex = np.where(is_s & ~v, np.inf, ex)
        return ex, np.where(ok, k0, 0.0), np.where(ok, k1, 0.0)


def _linear_tables(pairs, j: int, La, Lb) -> tuple:
    """Piecewise-linear; a candidate is infeasible where a sample it leans on is."""
    feasible = np.isfinite(pairs.excess[j])
    out = [La @ np.where(feasible, T, 0.0) @ Lb.T for T in (pairs.excess[j], pairs.c0[j], pairs.c1[j], pairs.ci[j])]
    bad = (La > 0).astype(float) @ (~feasible).astype(float) @ (Lb > 0).T.astype(float) > 0
    out[0] = np.where(bad, np.inf, np.maximum(out[0], 0.0))
    return tuple(out)
