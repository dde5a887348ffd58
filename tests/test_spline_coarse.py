"""search="fast" (explorer.splines.fast): the coarse-to-fine DP on exact candidate tables and
Newton.  The DP's chain (open and closed, with held points) equals brute force on the same
tables; on the scene's all-C rows the search reaches the grid search's optimum or a lower J."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

import explorer
from explorer.io.scene import load_scene
from explorer.model.splinespec import SplineSpec
from explorer.splines import SearchOptions
from explorer.splines.fast import _chain, pick, tables
from kernels import available_backends

FAST = next((b for b in ("opencl:pocl:0", "warp:cpu") if b in available_backends()), "numpy")


def brute(spec, T, allowed, lam, order):
    E, C0, C1 = T
    s0, s1 = spec.span_points()
    P, M = allowed.shape
    best = (np.inf, None)
    for idx in itertools.product(*[np.flatnonzero(allowed[i]) for i in range(P)]):
        idx = np.array(idx)
        J = sum(E[j, idx[s0[j]], idx[s1[j]]] for j in order)
        for p, q in zip(order, list(order[1:]) + ([order[0]] if spec.closed else [])):
            J += lam * (C0[q, idx[s0[q]], idx[s1[q]]] - C1[p, idx[s0[p]], idx[s1[p]]]) ** 2
        if J < best[0]:
            best = (J, idx)
    return best


@pytest.mark.parametrize("closed", [False, True])
def test_the_chain_is_the_brute_force_minimum(closed):
    rng = np.random.default_rng(3)
    P, M = 5, 3
    pts = np.stack([np.arange(P), rng.normal(size=P)], 1)
    spec = SplineSpec.make(pts, alpha=-1.0, N=9, closed=closed)
    K = spec.span_count
    T = (rng.uniform(0, 1, (K, M, M)), rng.normal(size=(K, M, M)), rng.normal(size=(K, M, M)))
    T[0][0, 1, 2] = np.inf
    allowed = np.ones((P, M), bool)
    allowed[2, 1:] = False
    order = np.arange(K)
    if closed:
        allowed[0] = allowed[1] = np.arange(M) == 1        # the cut (0, 1), held at candidate 1
    cost, path = _chain(spec, T, order, allowed, 0.7)
    want, idx = brute(spec, T, allowed, 0.7, order)
    assert cost == pytest.approx(want, rel=1e-12)
    s0, s1 = spec.span_points()
    np.testing.assert_array_equal(np.append(s0, s1[-1]) if not closed else np.append(s0, s0[0]),
                                  np.arange(K + 1) % P)
    np.testing.assert_array_equal(path[:P], idx)


def test_tables_are_the_exact_span_values():
    spec = next(sp for sp in load_scene("scenes/spline.toml").splines if sp.name == "spiral-like row")
    phi = explorer.splines.circle_tangents(spec.points)
    X = np.broadcast_to(np.array([0.0, -0.05, 0.05]), (spec.point_count, 3)).copy()
    user = np.zeros(spec.point_count, bool)
    user[4] = True
    (E, C0, C1), n = tables(spec, FAST, phi, X, user, 0.0)
    assert n == 3 * 3 * 6 + 3 * 2                         # spans touching the held point 4: 3 pairs each
    assert np.all(np.isinf(E[3, :, 1:])) and np.all(np.isinf(E[4, 1:, :]))
    j, a, b = 2, 1, 2
    r = explorer.splines.evaluate(spec, np.where(np.arange(spec.point_count) == j, phi + X[:, a],
                                                np.where(np.arange(spec.point_count) == j + 1, phi + X[:, b], phi)),
                                 FAST)
    assert E[j, a, b] == pytest.approx(r.spans[j].excess, rel=1e-9, abs=1e-12)
    assert C0[j, a, b] == pytest.approx(r.spans[j].curvature_start, rel=1e-9)
    assert C1[j, a, b] == pytest.approx(r.spans[j].curvature_end, rel=1e-9)
    cost, idx = pick(spec, (E, C0, C1), X, user, 10.0)
    assert np.isfinite(cost) and idx[4] == 0


@pytest.mark.parametrize("name", ["spiral-like row", "closed row"])
def test_fast_reaches_the_grid_optimum_on_the_all_C_rows(name):
    spec = next(sp for sp in load_scene("scenes/spline.toml").splines if sp.name == name)
    grid = explorer.splines.solve(spec, FAST, SearchOptions(search="grid", g2=False))
    fast = explorer.splines.solve(spec, FAST, SearchOptions(search="fast", g2=False))
    assert "coarse-to-fine DP" in fast.stop_reason
    assert fast.energy <= grid.energy * (1 + 1e-3)          # closed: the same J; spiral: 1.3 % lower
    assert fast.max_relative_jump() <= 1e-2


def _gentle_level(h=0.05, name="gentle S"):
    """A level model of a scene row (the gentle S: C and S spans) at its start tangents, point 3 held."""
    from explorer.splines.interp import chebyshev_nodes
    from explorer.splines.search import _level_model
    from explorer.splines.spans import solve_pairs
    spec = next(sp for sp in load_scene("scenes/spline.toml").splines if sp.name == name)
    phi = explorer.splines.circle_tangents(spec.points, spec.closed)
    s0, s1 = spec.span_points()
    user = np.zeros(spec.point_count, bool)
    user[3] = True
    nodes = [np.zeros(1) if user[i] else chebyshev_nodes(7) for i in range(spec.point_count)]
    A = [phi[s0[j]] + h * nodes[s0[j]] for j in range(spec.span_count)]
    B = [phi[s1[j]] + h * nodes[s1[j]] for j in range(spec.span_count)]
    pairs = solve_pairs(spec.points, s0, s1, spec.N, spec.alpha, A, B, FAST, branches=True)
    return spec, _level_model(spec, pairs, nodes, True, phi, h), user


def test_the_level_model_of_all_spans_is_the_per_span_one():
    """LevelModel.tables (every span at once: branches stacked, one batched product per grid
    shape) is bitwise LevelModel.span_tables span by span, on the DP's grid, on single offsets
    and with a second point held (smooth and piecewise-linear spans, S branches checked by
    Lemma 7.1)."""
    spec, lm, user = _gentle_level()
    assert any(lm.smooth(j) for j in range(spec.span_count))
    grid = np.linspace(-1, 1, 17)
    rng = np.random.default_rng(5)
    cases = [[np.zeros(1) if user[i] else grid for i in range(spec.point_count)],
             [np.zeros(1) if user[i] else rng.uniform(-1, 1, 1) for i in range(spec.point_count)],
             [np.zeros(1) if (user[i] or i == 5) else grid[::2] for i in range(spec.point_count)]]
    for xs in cases:
        got = lm.tables(xs)
        for j in range(spec.span_count):
            for u, v in zip(got[j], lm.span_tables(j, xs)):
                assert u.shape == v.shape and np.array_equal(u, v)


@pytest.mark.parametrize("name", ["gentle S", "closed row"])
def test_the_polish_solves_sparse_as_dense(monkeypatch, name):
    """Beyond DENSE free points the LM system is solved sparse (an open spline's band, a closed
    one's band and corners): the same offsets as dense."""
    from explorer.splines import polish as pm
    from explorer.splines.search import joint_spans, joint_points, scale_of, true_cost
    spec, lm, user = _gentle_level(name=name)
    lam = spec.weight * scale_of(spec) ** 2
    into, out = joint_spans(spec)
    joints = list(zip(into, out, joint_points(spec)))
    X0 = np.where(user, 0.0, -0.1)
    args = (lm, lambda e, a, b: true_cost(spec, e, a, b)[0], lm.spans, joints, X0, user, lam)
    dense = pm.polish(*args)
    monkeypatch.setattr(pm, "DENSE", 0)
    sparse = pm.polish(*args)
    assert not np.array_equal(dense, X0) and np.array_equal(dense[user], X0[user])
    assert np.allclose(sparse, dense, rtol=0, atol=1e-9)


def test_every_branch_is_a_member_at_every_pair():
    """Pairs.branches: a smooth span's branches have finite tables at every pair and hold the
    chosen member of every pair (the sort over all spans at once)."""
    spec, lm, _ = _gentle_level()
    p = lm.pairs
    assert p.branches is not None and any(b is not None for b in p.branches)
    for j, bs in enumerate(p.branches):
        if bs is None:
            continue
        codes = {b.code for b in bs}
        assert len(codes) == len(bs) and sorted(codes) == [b.code for b in bs]
        assert set(np.unique(p.branch[j]).tolist()) <= codes
        for b in bs:
            assert all(np.all(np.isfinite(t)) for t in (b.excess, b.c0, b.c1, b.param, b.ci))
            chosen = p.branch[j] == b.code
            assert np.array_equal(b.excess[chosen], p.excess[j][chosen])


def test_the_check_and_the_next_levels_samples_in_one_batch():
    """check_and_sample: J at the pick is cost_at's, and the next level's samples solved with
    it are bitwise those the level solves alone (a problem's solution does not depend on its
    batch), so a level that reuses them takes the same path."""
    from explorer.splines.interp import chebyshev_nodes
    from explorer.splines.search import check_and_sample, cost_at
    from explorer.splines.spans import solve_pairs
    spec = next(sp for sp in load_scene("scenes/spline.toml").splines if sp.name == "gentle S")
    pick = explorer.splines.circle_tangents(spec.points) + 0.01
    s0, s1 = spec.span_points()
    nodes = [chebyshev_nodes(7)] * spec.point_count
    h = 0.03
    J, n, nxt = check_and_sample(spec, pick, FAST, (h, nodes))
    J0, n0 = cost_at(spec, pick, FAST)
    alone = solve_pairs(spec.points, s0, s1, spec.N, spec.alpha, [pick[s0[j]] + h * nodes[s0[j]] for j in range(6)],
                        [pick[s1[j]] + h * nodes[s1[j]] for j in range(6)], FAST, branches=True)
    assert J == J0 and n == n0 + alone.solved and nxt.solved == alone.solved
    for key in ("excess", "c0", "c1", "branch", "param", "ci"):
        for u, v in zip(getattr(nxt, key), getattr(alone, key)):
            assert np.array_equal(u, v, equal_nan=True)
    assert [None if b is None else [x.code for x in b] for b in nxt.branches] == \
        [None if b is None else [x.code for x in b] for b in alone.branches]
