"""The thin members' simplification (curve_panel._keep_masks) computed from strided views keeps
the same vertices, bit for bit, as numpy's own reductions (the form it had before)."""
import numpy as np
import pytest

from explorer.figure import curve_panel as C


def _keep_masks_numpy(px, tol):
    """The masks as numpy's reductions give them (explorer 7658def's _keep_masks)."""
    M, P = px.shape[:2]
    S = P - 1
    d = np.diff(px, axis=1)
    L = np.hypot(d[..., 0], d[..., 1])
    heading = np.arctan2(d[..., 1], d[..., 0])
    phi = np.abs((np.diff(heading, axis=1) + np.pi) % (2 * np.pi) - np.pi)
    W = C.SIMPLIFY_WINDOW
    nw = -(-S // W)
    Lp = np.zeros((M, nw * W))
    Lp[:, :S] = L
    turn = np.zeros((M, nw * W))
    turn[:, :S - 1] = phi
    stride = np.ones((M, nw), np.int64)
    for k in (2, 4, 8):
        Lk = Lp.reshape(M, -1, k).sum(axis=2)
        Tk = turn.reshape(M, -1, k)[:, :, :-1].sum(axis=2)
        ok = (Lk * Tk / 4.0 <= tol) & (Lk <= C.SIMPLIFY_MAX_PX)
        stride = np.where(ok.reshape(M, nw, W // k).all(axis=2), k, stride)
    j = np.arange(P)
    keep = (j % W) % stride[:, np.minimum(j // W, nw - 1)] == 0
    keep[:, -1] = True
    return keep


@pytest.mark.parametrize("seed", range(6))
def test_run_sums_are_numpys_sums(seed):
    rng = np.random.default_rng(seed)
    M, n = int(rng.integers(1, 40)), int(rng.integers(1, 60))
    for k in (2, 4, 8):
        a = rng.random((M, n * k)) * rng.choice([1e-3, 1.0, 30.0, 1e4])
        v = a.reshape(M, -1, k)
        assert np.array_equal(C._run_sums(a, k, k), v.sum(axis=2))
        assert np.array_equal(C._run_sums(a, k, k - 1), v[:, :, :-1].sum(axis=2))


def test_wrap_pi_is_remainder():
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-2 * np.pi, 2 * np.pi, 200_000),
                        [-np.pi, np.pi, 0.0, -0.0, 2 * np.pi, -2 * np.pi, np.nextafter(np.pi, 0),
                         np.nextafter(-np.pi, 0), np.nextafter(-np.pi, -4)]])
    y = x + np.pi
    assert np.array_equal(np.abs(C._wrap_pi(y) - np.pi), np.abs(y % (2 * np.pi) - np.pi))


@pytest.mark.parametrize("seed", range(40))
def test_keep_masks_equal_numpys(seed):
    rng = np.random.default_rng(100 + seed)
    M, P = int(rng.integers(1, 40)), int(rng.integers(4, 400))
    t = np.cumsum(rng.normal(0, rng.choice([0.01, 0.1, 1.0]), (M, P)), axis=1)
    step = rng.uniform(0.1, 10, (M, P))
    px = np.cumsum(np.stack([np.cos(t) * step, np.sin(t) * step], -1), axis=1)
    for tol in (0.1, 0.25, 1.0):
        keep = C._keep_masks(px, tol)
        assert keep.any(axis=1).all()
        assert np.array_equal(keep, _keep_masks_numpy(px, tol))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 301, 302])
def test_median_is_numpys(n):
    rng = np.random.default_rng(n)
    for _ in range(200):
        x = rng.random(n) * rng.choice([1e-3, 1.0, 1e3])
        assert C._median(x) == float(np.median(x))
    assert np.isnan(C._median(np.array([1.0, np.nan, 2.0])))


def test_points_in_each_counts_as_points_in():
    from explorer.figure.layout import Rect
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 100, (5000, 2))
    rects = [Rect(60, 5, 30, 20), Rect(5, 5, 30, 20), Rect(60, 70, 30, 20), Rect(5, 70, 30, 20), Rect(0, 0, 100, 100)]
    assert C._points_in_each(pts, rects) == [C._points_in(pts, r) for r in rects]
    assert C._points_in_each(pts[:0], rects) == [0] * 5
