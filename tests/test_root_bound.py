"""s_root_bound / c_root_bound never undercount: against dense scans of (80) and (72) on random data
(alpha > 1 with one sign change included, where the bound is 1), and the derivative cascade, which
brackets alpha > 1 without the one-root rule, against the grid and the rule."""
from __future__ import annotations

import numpy as np

from kernels import reference as ref

from problems import lone_zero_sine


def _sign_changes(f):
    sg = np.sign(f)
    return np.array([int(np.sum(r[r != 0][1:] * r[r != 0][:-1] < 0)) for r in sg])


def test_s_root_bound_against_dense_scan():
    rng = np.random.default_rng(7)
    C = 600
    N = rng.integers(3, 40, C)
    n = np.array([rng.integers(1, k) for k in N])
    theta_i = rng.uniform(-1.8, 0.3, C)                       # beyond (83)/(84) too
    kappa = rng.uniform(0.01, 0.6, C)
    p = 1.0 / (rng.choice([-2 / 3, -0.5, -2.0, -5.0, 0.5, 1.5, 2.0, 3.0, 4.5], C) - 1.0)
    bound = ref.s_root_bound(n, N, theta_i, kappa, p)
    delta = np.exp(np.linspace(-30, 30, 2500))[None, :].repeat(C, 0)
    f, _, _ = ref.s_residual(delta, n, N, theta_i, kappa, p)
    found = _sign_changes(f)
    assert np.all(found <= bound)
    assert np.sum(bound == 1) > 100 and np.sum(found == 1) > 100 and np.sum(found >= 2) > 5
    assert np.sum((p > 0) & (bound == 1) & (found == 1)) > 20     # alpha > 1: one sign change, one root


def test_s_root_bound_reaches_equality_often_for_alpha_below_1():
    rng = np.random.default_rng(8)
    C = 300
    N = np.full(C, 39)
    n = rng.integers(1, 39, C)
    kappa, theta_i, status = ref.s_candidates(rng.uniform(0.05, 1.45, C), rng.uniform(0.05, 1.45, C), N, n)
    ok = status == ref.STATUS["ok"]
    bound = ref.s_root_bound(n[ok], N[ok], theta_i[ok], kappa[ok], np.full(ok.sum(), -3.0))
    assert np.all(bound <= 1)                    # theta_I in [-pi/2, 0], angle increasing: one sign change


def test_c_root_bound_against_dense_scan():
    rng = np.random.default_rng(9)
    B = 400
    N = rng.integers(2, 60, B)
    theta0 = rng.uniform(0.05, 3.0, B)
    kappa = rng.uniform(0.01, 4.0, B) / N
    a = rng.choice([-2 / 3, -0.5, -2.0, -3.0, 0.5, 2.0, 1 / 3.5], B) - 0.0
    bound = ref.c_root_bound(N, theta0, kappa, a)
    S = ref.c_span(N, a)
    s = -S[:, None] + 2 * S[:, None] * np.linspace(0, 1, 2000)[None, :]
    F = np.concatenate([ref.c_residual(s[i:i + 25], N[i:i + 25], theta0[i:i + 25], kappa[i:i + 25],
                                       a[i:i + 25])[0] for i in range(0, B, 25)])    # rows of 25: in cache
    found = _sign_changes(F)
    assert np.all(found <= bound)
    assert np.sum(found == 1) > 50 and np.sum(bound >= 2) > 5
    assert np.sum((a > 0) & (bound == 1) & (found == 1)) > 50     # alpha > 1: one sign change, one root


def test_unsure_signs_give_no_bound():
    b = ref.s_root_bound(np.array([2]), np.array([5]), np.array([0.0]), np.array([0.1]), np.array([-1.0]))
    assert b[0] >= ref.ROOT_BOUND_UNKNOWN


def _s_candidates_alpha_above_1(seed, N_max, alphas, C=4000):
    """(n, N, theta_i, kappa, p) of the candidates inside (85) of C random S problems, N in
    3..N_max - 1, alpha from alphas."""
    rng = np.random.default_rng(seed)
    N = rng.integers(3, N_max, C)
    n = np.array([rng.integers(1, x) for x in N])
    kappa, theta_i, status = ref.s_candidates(rng.uniform(0.01, 1.55, C), rng.uniform(0.01, 1.55, C), N, n)
    p = 1.0 / (rng.choice(alphas, C) - 1.0)
    ok = status == ref.STATUS["ok"]
    return tuple(v[ok] for v in (n, N, theta_i, kappa, p))


def test_derivative_cascade_agrees_with_the_grid():
    """alpha > 1 with one sign change of the coefficients: the grid-free derivative cascade
    (_bracket_cascade, which does not use the one-root rule of s_root_bound) finds the same
    roots as the 384-point grid search."""
    args = _s_candidates_alpha_above_1(5, 40, (1.1, 1.2, 1.25, 1.5, 2.0, 3.0, 5.0))
    t_lo, t_hi, _ = ref.s_tail_bounds(*args)
    m = ref._derivatives(args[4])
    cascade = ref.cascade_applies(ref.s_root_bound(*args), m, 8)
    assert cascade.sum() > 300
    i = np.nonzero(cascade)[0]
    sub = tuple(v[i] for v in args)
    lo, hi, count = ref._bracket_cascade(*sub, t_lo[i], t_hi[i], m[i], 8)
    glo, ghi, gcount = ref._bracket_grid(*sub, t_lo[i], t_hi[i], 384, 8)
    assert np.array_equal(count, gcount)
    assert (count == 1).sum() > 50
    d, gd = ref.s_refine_roots(*sub, lo, hi), ref.s_refine_roots(*sub, glo, ghi)
    assert np.array_equal(np.isnan(d), np.isnan(gd))
    np.testing.assert_allclose(d[~np.isnan(d)], gd[~np.isnan(gd)], rtol=1e-10)


def test_c_derivative_cascade_agrees_with_the_grid():
    """alpha > 1 C-shaped problems (72) with one sign change of the coefficients: the grid-free
    derivative cascade (_c_bracket_cascade, which does not use the one-root rule of
    c_root_bound) finds the same roots as the grid search of step 0.25 (_c_bracket_grid with
    the batch's grid size, as c_bracket_roots uses it)."""
    rng = np.random.default_rng(11)
    B = 400
    N = np.where(rng.random(B) < 0.05, 300, rng.integers(2, 61, B))
    theta0, theta1 = rng.uniform(0.01, np.pi - 0.01, B), rng.uniform(-np.pi + 0.01, 0.0, B)
    kappa = (theta0 - theta1) / N                               # explorer.pipeline.cshape.c_kappa
    a = rng.uniform(1.1, 5.0, B) - 1.0
    m = ref._derivatives(1.0 / a)
    cascade = ref.cascade_applies(ref.c_root_bound(N, theta0, kappa, a), m, 8)
    assert cascade.sum() > 300 and (m[cascade] >= 3).sum() > 25
    i = np.nonzero(cascade)[0]
    args = tuple(v[i] for v in (N, theta0, kappa, a))
    lo, hi, count = ref._c_bracket_cascade(*args, m[i], 8)
    M = int(np.ceil(2 * np.max(ref.c_span(N, a)) / 0.25)) + 1
    glo, ghi, gcount = (np.full((len(i), 8), np.nan), np.full((len(i), 8), np.nan), np.zeros(len(i), np.int32))
    for big in (False, True):                                   # N = 300 apart: less padding of the sums
        j = np.nonzero((args[0] == 300) == big)[0]
        glo[j], ghi[j], gcount[j] = ref._c_bracket_grid(*(v[j] for v in args), M, 8)
    assert np.array_equal(count, gcount)
    assert (count == 1).sum() > 100
    s, gs = ref.c_refine_roots(*args, lo, hi), ref.c_refine_roots(*args, glo, ghi)
    assert np.array_equal(np.isnan(s), np.isnan(gs))
    np.testing.assert_allclose(s[~np.isnan(s)], gs[~np.isnan(gs)], rtol=1e-10, atol=1e-10)


def test_sign_count_matches_c_sign_changes():
    """The host's sign count of the OpenCL C solve (a few sines a curve) against the count over
    every k: the same S^-(c) wherever both trust the signs; untrusted wherever the reference
    finds a sine within SIGN_TOL of 0 and the count is at most 1 (more goes to the grid
    anyway), but for a lone sine near 0 between trusted sines of opposite signs, where the
    count (1) holds whatever its sign; it may also give up where |kappa| >= pi/2."""
    from kernels.host import sign_count
    rng = np.random.default_rng(21)
    B = 4000
    N = rng.choice([1, 2, 7, 39, 300, 1000], B)
    theta0 = rng.uniform(-7.0, 7.0, B)
    kappa = rng.uniform(-12.0, 12.0, B) * rng.choice([1.0, 1e-3, 1e-9, 0.0], B, p=[0.5, 0.3, 0.1, 0.1]) / N
    z = rng.random(B) < 0.3                                  # a sine at 0, or within 1e-13 / 1e-11 of it
    k = rng.integers(0, N + 1)[z]
    m = rng.integers(-2, 3, z.sum())
    theta0[z] = m * np.pi + k * kappa[z] + rng.choice([0.0, 1e-13, -1e-13, 1e-11], z.sum())
    ref_count = ref.c_sign_changes(N, theta0, kappa)
    changes, unsure, _, _ = sign_count(N, theta0, kappa)
    known = ref_count != ref.ROOT_BOUND_UNKNOWN
    lone, trusted = lone_zero_sine(N, theta0, kappa, ref.SIGN_TOL)  # trusted: S^- without it
    assert unsure[~known & (changes <= 1) & ~lone].all()
    assert (~unsure & lone).sum() > 20                              # the lone ones are trusted
    assert np.array_equal(changes[~unsure & lone], trusted[~unsure & lone])
    both = known & ~unsure
    assert np.array_equal(changes[both], ref_count[both])
    assert not unsure[known & (np.abs(kappa) < 1.5)].any()
    assert (~known & (changes <= 1)).sum() > 200 and set(np.unique(ref_count[both])) >= {0, 1, 2, 3}


def test_s_one_sign_change_means_at_most_one_root():
    """alpha > 1 too: where the coefficients of (80) change sign at most once, (80) has at most
    one root in [t_lo, t_hi], and one exactly where its signs there differ (the kernel
    (j + delta)^p is sign-regular of order 2: reference.s_root_bound).  The derivative
    cascade (the grid where it would need more than 8 roots), which brackets without this
    rule, gives the counts it is checked against."""
    args = _s_candidates_alpha_above_1(6, 60, (1.05, 1.1, 1.25, 1.5, 2.0, 3.0, 11.0))
    bound = ref.s_root_bound(*args)
    m = ref._derivatives(args[4])
    one = (bound == 1) & (m >= 1)                                   # S^-(c) = 1, signs trusted
    assert one.sum() > 400
    t_lo, t_hi, certified = ref.s_tail_bounds(*args)
    f, _, _ = ref.s_residual(np.exp(np.stack([t_lo, t_hi], axis=1)), *args)
    ends = np.sign(f[:, 0]) * np.sign(f[:, 1])
    use = np.nonzero(one & certified & (ends != 0))[0]
    assert len(use) > 400
    count = np.zeros(len(use), np.int32)
    for k, oracle in ((m[use] <= 7, "cascade"), (m[use] > 7, "grid")):   # the cascade up to 1 + m <= 8 roots
        i = use[k]
        sub = tuple(v[i] for v in args) + (t_lo[i], t_hi[i])
        count[k] = (ref._bracket_cascade(*sub, m[i], 8) if oracle == "cascade" else ref._bracket_grid(*sub, 384, 8))[2]
    assert (m[use] > 7).sum() > 50 and (m[use] <= 7).sum() > 300
    assert np.array_equal(count, (ends[use] < 0).astype(count.dtype))
    assert set(np.unique(count)) == {0, 1}
    _, _, solved = ref.s_bracket_roots(*(v[use] for v in args), t_lo[use], t_hi[use])
    assert np.array_equal(solved, count)                            # the solve uses the rule
