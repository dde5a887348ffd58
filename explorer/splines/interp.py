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

from ..model import forms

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
    per span its branches feasible at every pair (explorer.splines.spans.Branch), or None (the
    span is not smooth, see the module doc); N: each span's N; interpolated False: the samples
    are the DP candidates (tables as solved); valid(span, n, xa, xb): for S branches n of the
    spans `span` (arrays, one a branch; xa, xb: (branches, candidates)), where each is a member
    at its span's candidates (bool, (branches, len(xa), len(xb))), None: everywhere.  A smooth
    span's member at a candidate is its valid branch of least excess there, as the choice of the
    minimum-energy member (Sec. 7.2) picks it.  A span's cost is its excess plus
    lam_inflection (2 ci)^2.

    `tables` evaluates every span at once: the branches of all smooth spans stacked (one
    batched matrix product per shape of candidate grid, no loop over spans), the per-span
    minimum over branches on a padded array; `span_tables` is the same for one span, the
    reference a test compares it with."""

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
            is_s = np.array([b.shape == SHAPE_S for b in bs])
            c0, c1 = np.stack([b.c0 for b in bs]), np.stack([b.c1 for b in bs])
            with np.errstate(divide="ignore", invalid="ignore"):      # (elementwise: as branch by branch)
                li, l0, l1 = np.log(np.stack([b.ci for b in bs])), np.log(np.abs(c0)), np.log(np.abs(c1))
            self.lift.append(dict(
                param=np.stack([b.param for b in bs]), l0=l0, l1=l1,
                li=np.where(is_s[:, None, None], li, 0.0),
                s0=np.sign(c0[:, 0, 0])[:, None, None], s1=np.sign(c1[:, 0, 0])[:, None, None],
                is_s=is_s[:, None, None], n=np.array([b.n for b in bs])[:, None, None]))
        self._stacks = _stack_spans(self) if interpolated else None
        self._plans = {}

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
        return _stacked_tables(self, xs)

    def span_tables(self, j: int, xs: list) -> tuple:
        """(cost, c0, c1) of span j on the candidates xs, span by span (tables' reference)."""
        a, b = self.spans[j]
        lift = self.lift[j]
        if lift is None:
            ex, k0, k1, kin = _linear_tables(self.pairs, j, linear_matrix(self.nodes[a], xs[a]),
                                             linear_matrix(self.nodes[b], xs[b]))
            return self.span_cost(ex, kin), k0, k1
        ex, k0, k1 = self._smooth(j, lift, poly_matrix(self.nodes[a], xs[a]), poly_matrix(self.nodes[b], xs[b]),
                                  xs[a], xs[b])
        if ex.shape[0] == 1:
            return ex[0], k0[0], k1[0]
        k = np.argmin(ex, axis=0)[None]
        return tuple(np.take_along_axis(t, k, axis=0)[0] for t in (ex, k0, k1))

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
            ex = np.where(is_s, forms.s_energy(np.exp(p), lift["n"], N), forms.c_energy(p, N)) - 2.0 * N
            kin = np.where(is_s, np.exp(up(lift["li"])), 0.0)
        ok = np.isfinite(ex) & np.isfinite(k0) & np.isfinite(k1) & np.isfinite(kin)
        ex = np.where(ok, self.span_cost(np.maximum(ex, 0.0), np.where(ok, kin, 0.0)), np.inf)
        if self.valid is not None and np.any(is_s):
            nb = len(lift["n"])
            v = self.valid(np.full(nb, j), lift["n"][:, 0, 0], np.broadcast_to(xa, (nb, len(xa))),
                           np.broadcast_to(xb, (nb, len(xb))))
            if v is not None:
                ex = np.where(is_s & ~v, np.inf, ex)
        return ex, np.where(ok, k0, 0.0), np.where(ok, k1, 0.0)


def _stack_spans(lm: LevelModel) -> dict:
    """The level's spans grouped by the shape of their sample grids: per (len(nodes[a]),
    len(nodes[b])) the smooth spans' branches stacked ("smooth": branch columns, tables (B, ma,
    mb)) and the other spans' solved tables ("linear": (S, ma, mb)); spans in order, a span's
    branches in its order."""
    groups = {}
    for j, (a, b) in enumerate(lm.spans):
        key = (len(lm.nodes[a]), len(lm.nodes[b]))
        g = groups.setdefault(key, dict(smooth=[], linear=[]))
        (g["smooth"] if lm.lift[j] is not None else g["linear"]).append(j)
    out = {}
    p = lm.pairs
    for key, g in groups.items():
        entry = {}
        if g["smooth"]:
            js = g["smooth"]
            lifts = [lm.lift[j] for j in js]
            counts = np.array([len(f["n"]) for f in lifts])
            cat = {k: np.concatenate([f[k] for f in lifts]) for k in lifts[0]}
            span = np.repeat(np.array(js), counts)
            cat["N"] = lm.N[span].astype(np.int64)[:, None, None]
            cat.update(span=span, a=np.array([lm.spans[j][0] for j in span], np.int64),
                       b=np.array([lm.spans[j][1] for j in span], np.int64),
                       rank=np.concatenate([np.arange(c) for c in counts]))
            entry["smooth"] = cat
        if g["linear"]:
            js = np.array(g["linear"])
            entry["linear"] = dict(span=js, a=np.array([lm.spans[j][0] for j in js], np.int64),
                                   b=np.array([lm.spans[j][1] for j in js], np.int64),
                                   **{k: np.stack([getattr(p, k)[j] for j in js]) for k in ("excess", "c0", "c1", "ci")})
        out[key] = entry
    return out


def _point_groups(nodes: list, xs: list) -> tuple[dict, list, np.ndarray]:
    """The points grouped by (len(nodes), len(x)) where their nodes agree (a point whose nodes
    differ from its group's gets a group of its own): ({key: (nodes, points)}, key of each
    point, row of each point in its group)."""
    P = len(xs)
    members = {}
    for i in range(P):
        members.setdefault((len(nodes[i]), len(xs[i])), []).append(i)
    groups, key_of, rows = {}, [None] * P, np.zeros(P, np.int64)
    for k, idx in members.items():
        base = nodes[idx[0]]
        agree = [nodes[i] is base or np.array_equal(nodes[i], base) for i in idx]
        same = [i for i, ok in zip(idx, agree) if ok]
        groups[k] = (base, np.array(same, np.int64))
        for t, i in enumerate(same):
            key_of[i], rows[i] = k, t
        for t, i in enumerate(i for i, ok in zip(idx, agree) if not ok):
            groups[k + (t,)] = (nodes[i], np.array([i], np.int64))
            key_of[i], rows[i] = k + (t,), 0
    return groups, key_of, rows


def _poly_stack(nodes, X):
    """poly_matrix(nodes, x) for every row x of X: (G, len(x), len(nodes))."""
    m = len(nodes)
    if m == 1:
        return np.ones(X.shape + (1,))
    w = (-1.0) ** np.arange(m)
    w[0] *= 0.5
    w[-1] *= 0.5
    d = X[:, :, None] - nodes[None, None, :]
    hit = np.abs(d) <= 1e-14
    with np.errstate(divide="ignore", invalid="ignore"):
        t = w[None, None, :] / d
        L = t / np.sum(t, axis=2, keepdims=True)
    rows = hit.any(axis=2)
    if rows.any():
        L[rows] = hit[rows]
    return L


def _linear_stack(nodes, X):
    """linear_matrix(nodes, x) for every row x of X: (G, len(x), len(nodes))."""
    m = len(nodes)
    if m == 1:
        return np.ones(X.shape + (1,))
    j = np.clip(np.searchsorted(nodes, X, side="right") - 1, 0, m - 2)
    t = np.clip((X - nodes[j]) / (nodes[j + 1] - nodes[j]), 0.0, 1.0)
    col = np.arange(m)
    L = np.where(col == j[..., None], (1.0 - t)[..., None], 0.0)     # linear_matrix's entries, by masks
    L = np.where(col == j[..., None] + 1, L + t[..., None], L)
    L[np.abs(L) < 1e-15] = 0.0
    return L


def _split(keys) -> list:
    """Index groups of equal keys, in first-seen order (one group where all agree)."""
    if all(k == keys[0] for k in keys):
        return [np.arange(len(keys))]
    groups = {}
    for t, k in enumerate(keys):
        groups.setdefault(k, []).append(t)
    return [np.array(v) for v in groups.values()]


def _plan(lm: LevelModel, xs: list) -> dict:
    """What of LevelModel.tables depends on the candidates' counts only (cached per level and
    pattern of counts): the point groups, and per task (branches or spans whose start points
    share a group, and end points) their indices, the groups and rows of their points, and the
    spans' layout of branches."""
    groups, key_of, rows = _point_groups(lm.nodes, xs)
    xlen = np.array([len(x) for x in xs])
    smooth, linear = [], []
    for entry in lm._stacks.values():
        for kind, tasks in (("smooth", smooth), ("linear", linear)):
            t = entry.get(kind)
            if t is None:
                continue
            la, lb = xlen[t["a"]], xlen[t["b"]]
            for na, nb in sorted(set(zip(la.tolist(), lb.tolist()))):
                sel = np.flatnonzero((la == na) & (lb == nb))
                for ga in _split([key_of[int(i)] for i in t["a"][sel]]):
                    for gb in _split([key_of[int(i)] for i in t["b"][sel][ga]]):
                        s = sel[ga][gb]
                        a, b = t["a"][s], t["b"][s]
                        task = dict(t=t, s=s, ka=key_of[int(a[0])], ra=rows[a], kb=key_of[int(b[0])], rb=rows[b])
                        if kind == "smooth":
                            span = t["span"][s]
                            spans, first, counts = np.unique(span, return_index=True, return_counts=True)
                            task.update(spans=spans, first=first, counts=counts, slot=np.searchsorted(spans, span),
                                        sb=np.flatnonzero(t["is_s"][s][:, 0, 0]))
                        else:
                            task.update(spans=t["span"][s])
                        tasks.append(task)
    keys = {kind: [k for k in groups if any(k in (t["ka"], t["kb"]) for t in tasks)]
            for kind, tasks in (("smooth", smooth), ("linear", linear))}      # the groups each kind reads
    return dict(groups=groups, smooth=smooth, linear=linear, keys=keys)


def _cached_plan(lm: LevelModel, xs: list) -> dict:
    key = tuple(len(x) for x in xs)
    plan = lm._plans.get(key)
    if plan is None:
        plan = lm._plans[key] = _plan(lm, xs)
    return plan


def _stacked_tables(lm: LevelModel, xs: list) -> list:
    """LevelModel.tables on the interpolated model, every span at once (span_tables per span)."""
    plan = _cached_plan(lm, xs)
    X = {k: np.stack([np.asarray(xs[i], float) for i in pts])[None] for k, (_, pts) in plan["groups"].items()}
    return [None if o is None else (o[0][0], o[1][0], o[2][0]) for o in _evaluate(lm, plan, X)]


def point_tables(lm: LevelModel, Xs: np.ndarray) -> tuple:
    """(cost, c0, c1), each (T, spans), of the model at T sets of offsets Xs (T, points), one
    candidate a point: row t is tables([Xs[t, i:i+1] ...]) bit for bit (the trials are stacked
    along the batch axes of the same products, each trial's arithmetic that of its own call)."""
    Xs = np.asarray(Xs, float)
    T, P = Xs.shape
    if not lm.interpolated:
        rows = [lm.tables([Xs[t, i:i + 1] for i in range(P)]) for t in range(T)]
        return tuple(np.array([[tab[j][k][0, 0] for j in range(len(tab))] for tab in rows]).reshape(T, -1)
                     for k in range(3))
    plan = _cached_plan(lm, [np.zeros(1)] * P)
    X = {k: Xs[:, pts][:, :, None] for k, (_, pts) in plan["groups"].items()}
    out = _evaluate(lm, plan, X)
    return tuple(np.stack([o[k][:, 0, 0] for o in out], axis=1) for k in range(3))


def _evaluate(lm: LevelModel, plan: dict, X: dict) -> list:
    """Every span's (cost, c0, c1), each (T, len(xa), len(xb)), at the candidates X: per point
    group its candidates (T, points, candidates), T sets of them."""
    out = [None] * len(lm.spans)
    T = next(iter(X.values())).shape[0]
    if plan["smooth"]:
        poly = {k: _poly_stack(plan["groups"][k][0], X[k].reshape(-1, X[k].shape[2])).reshape(X[k].shape + (-1,))
                for k in plan["keys"]["smooth"]}
        for task in plan["smooth"]:
            _smooth_branches(lm, task, poly, X, out, T)
    if plan["linear"]:
        lin = {k: _linear_stack(plan["groups"][k][0], X[k].reshape(-1, X[k].shape[2])).reshape(X[k].shape + (-1,))
               for k in plan["keys"]["linear"]}
        for task in plan["linear"]:
            _linear_spans(lm, task, lin, out)
    return out


def _smooth_cache(lm, task) -> dict:
    """What _smooth_branches takes of its task's branches (the same for every call of a level)."""
    c = task.get("cache")
    if c is None:
        sm, s = task["t"], task["s"]
        c = task["cache"] = {k: sm[k][s] for k in ("param", "l0", "l1", "li", "s0", "s1", "n", "N", "is_s")}
        sb = task["sb"]
        c["span_sb"], c["n_sb"], c["rank"] = sm["span"][s[sb]], c["n"][sb, 0, 0], sm["rank"][s]
    return c


def _smooth_branches(lm, task, poly, X, out, T):
    """The branches of one task: every branch's tables, its spans' least-excess branch (T sets
    of candidates, the first axis)."""
    c = _smooth_cache(lm, task)
    La, Lb = poly[task["ka"]][:, task["ra"]], poly[task["kb"]][:, task["rb"]]
    LbT = np.swapaxes(Lb, -1, -2)
    up = lambda M: La @ M @ LbT  # noqa: E731
    n, N, is_s = c["n"], c["N"], c["is_s"]
    sb = task["sb"]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        p = up(c["param"])
        k0 = c["s0"] * np.exp(up(c["l0"]))
        k1 = c["s1"] * np.exp(up(c["l1"]))
        if len(sb) == len(is_s):               # S branches only / C only: the other closed form not taken
            ex = forms.s_energy(np.exp(p), n, N) - 2.0 * N
        elif not len(sb):
            ex = forms.c_energy(p, N) - 2.0 * N
        else:
            ex = np.where(is_s, forms.s_energy(np.exp(p), n, N), forms.c_energy(p, N)) - 2.0 * N
        kin = np.where(is_s, np.exp(up(c["li"])), 0.0) if len(sb) else np.zeros(p.shape)
    ok = np.isfinite(ex) & np.isfinite(k0) & np.isfinite(k1) & np.isfinite(kin)
    ex = np.where(ok, lm.span_cost(np.maximum(ex, 0.0), np.where(ok, kin, 0.0)), np.inf)
    if lm.valid is not None and len(sb):
        xa, xb = X[task["ka"]][:, task["ra"][sb]], X[task["kb"]][:, task["rb"][sb]]
        v = lm.valid(np.tile(c["span_sb"], T), np.tile(c["n_sb"], T), xa.reshape(-1, xa.shape[2]),
                     xb.reshape(-1, xb.shape[2]))
        if v is not None:
            ex[:, sb] = np.where(~v.reshape((T, len(sb)) + v.shape[1:]), np.inf, ex[:, sb])
    k0, k1 = np.where(ok, k0, 0.0), np.where(ok, k1, 0.0)
    spans, first, counts = task["spans"], task["first"], task["counts"]
    if np.all(counts == 1):
        for t, j in zip(first, spans):
            out[j] = (ex[:, t], k0[:, t], k1[:, t])
        return
    pad = np.full((T, len(spans), int(counts.max())) + ex.shape[2:], np.inf)
    pad[:, task["slot"], c["rank"]] = ex
    row = first[:, None, None] + np.argmin(pad, axis=2)      # (T, spans, xa, xb): a span's branches
    it, _, ia, ib = np.indices(row.shape)                     # are consecutive in s
    picked = [M[it, row, ia, ib] for M in (ex, k0, k1)]
    for t, j in enumerate(spans):
        out[j] = (picked[0][:, t], picked[1][:, t], picked[2][:, t])


def _linear_cache(task) -> dict:
    c = task.get("cache")
    if c is None:
        li, s = task["t"], task["s"]
        feasible = np.isfinite(li["excess"][s])
        c = task["cache"] = {k: np.where(feasible, li[k][s], 0.0) for k in ("excess", "c0", "c1", "ci")}
        c["infeasible"] = (~feasible).astype(float)
    return c


def _linear_spans(lm, task, lin, out):
    """The piecewise-linear spans of one task (_linear_tables, all at once; T sets of candidates,
    the first axis)."""
    c = _linear_cache(task)
    La, Lb = lin[task["ka"]][:, task["ra"]], lin[task["kb"]][:, task["rb"]]
    LbT = np.swapaxes(Lb, -1, -2)
    tabs = [La @ c[k] @ LbT for k in ("excess", "c0", "c1", "ci")]
    bad = (La > 0).astype(float) @ c["infeasible"] @ np.swapaxes(Lb > 0, -1, -2).astype(float) > 0
    ex = np.where(bad, np.inf, np.maximum(tabs[0], 0.0))
    cost = lm.span_cost(ex, tabs[3])
    for t, j in enumerate(task["spans"]):
        out[j] = (cost[:, t], tabs[1][:, t], tabs[2][:, t])


def _linear_tables(pairs, j: int, La, Lb) -> tuple:
    """Piecewise-linear; a candidate is infeasible where a sample it leans on is."""
    feasible = np.isfinite(pairs.excess[j])
    out = [La @ np.where(feasible, T, 0.0) @ Lb.T for T in (pairs.excess[j], pairs.c0[j], pairs.c1[j], pairs.ci[j])]
    bad = (La > 0).astype(float) @ (~feasible).astype(float) @ (Lb > 0).T.astype(float) > 0
    out[0] = np.where(bad, np.inf, np.maximum(out[0], 0.0))
    return tuple(out)
