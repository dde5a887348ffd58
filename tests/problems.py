"""Seeded random batches of G1 problems for the backend tests, and close_with_nans."""
from __future__ import annotations

import math

import numpy as np

from explorer.model.problem import G1Problem

ALPHAS = (-2.0 / 3.0, -0.5, -2.0, 0.5, 1.5, 3.0)
NS = (4, 9, 17, 39, 60)


def random_problems(count: int, seed: int = 20240611) -> list[G1Problem]:
    """C and S mixed (about half each): random chord, tangents, alpha and N."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        x0, y0 = rng.uniform(-2, 2, 2)
        ang, length = rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 5.0)
        t0, t1 = rng.uniform(0.05, 1.45, 2) * rng.choice([-1.0, 1.0], 2)
        out.append(G1Problem(float(x0), float(y0), float(ang + t0),
                             float(x0 + length * math.cos(ang)), float(y0 + length * math.sin(ang)),
                             float(ang + t1), float(rng.choice(ALPHAS)), int(rng.choice(NS)), f"r{i}"))
    return out


def close_with_nans(a, b, rtol=1e-9, atol=0.0):
    """b matches a: same shape, NaN where a is NaN, within rtol/atol elsewhere (the tests' one
    tolerance comparison)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b)), "NaN patterns differ"
    ok = ~np.isnan(a)
    np.testing.assert_allclose(b[ok], a[ok], rtol=rtol, atol=atol)


def lone_zero_sine(N, theta0, kappa, sign_tol):
    """Curves whose coefficients sin(theta0 - k kappa) (72) change sign once with exactly one of
    them within sign_tol of 0, not at an end: their S^- is 1 whatever that sine's sign."""
    N, theta0, kappa = np.asarray(N), np.asarray(theta0, float), np.asarray(kappa, float)
    k = np.arange(int(N.max()) + 1)
    sines = np.sin(theta0[:, None] - k * kappa[:, None])
    active = k <= N[:, None]
    tiny = active & (np.abs(sines) < sign_tol)
    sg = np.where(active & ~tiny, np.sign(sines), 0.0)
    changes = np.array([np.sum(np.diff(r[r != 0]) != 0) for r in sg])
    ends = (np.abs(np.sin(theta0)) >= sign_tol) & (np.abs(np.sin(theta0 - N * kappa)) >= sign_tol)
    return (tiny.sum(axis=1) == 1) & (changes == 1) & ends, changes
