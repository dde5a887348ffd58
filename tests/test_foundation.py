"""The numpy reference and the solve API against the paper (Sec. 7) and against itself."""
import math
from pathlib import Path

import numpy as np
import pytest

import explorer
from explorer import InputError
from explorer.io.scene import load_scene
from kernels import reference as ref
from explorer.model import forms

SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"

FIG11 = load_scene(str(SCENE_DIR / "figure11.toml"))


def fig11_families():
    return explorer.solve_problems(FIG11.problems)


def test_figure11_solution_counts():
    # The paper reports 6, 3 and 2 solutions; every root of (80) in (0, inf) gives 7, 3 and 2:
    # the seventh for theta1 = 15 deg is n = 31 with delta ~ 8.4e-5 (README, "Fig. 11").
    fams = fig11_families()
    assert [len(f.solutions) for f in fams] == [7, 3, 2]
    assert [f.shape for f in fams] == ["S", "S", "S"]
    assert [s.n for s in fams[0].solutions] == list(range(25, 32))
    assert [s.n for s in fams[1].solutions] == [23, 24, 25]
    assert [s.n for s in fams[2].solutions] == [21, 22]
    # "As n increases, delta decreases" and the lowest energy is the first (left) curve
    for f in fams:
        deltas = [s.delta for s in f.solutions]
        assert deltas == sorted(deltas, reverse=True)
        assert f.choice == 0
        assert f.chosen.energy == min(s.energy for s in f.solutions)


def test_figure11_every_root_found_by_dense_scan():
    """An independent dense scan of (80) over 1e-14..1e14 finds no root the solver missed."""
    for fam, pb in zip(fig11_families(), FIG11.problems):
        fr = pb.frame()
        n = np.arange(1, pb.N)
        kappa, theta_i, status = ref.s_candidates(fr.theta0, fr.theta1, pb.N, n)
        ok = status == ref.STATUS["ok"]
        delta = np.logspace(-14, 14, 60001)[None, :].repeat(ok.sum(), 0)
        f, _, _ = ref.s_residual(delta, n[ok], np.full(ok.sum(), pb.N), theta_i[ok], kappa[ok],
                                 np.full(ok.sum(), 1 / pb.a))
        changes = np.sum(np.sign(f[:, 1:]) != np.sign(f[:, :-1]), axis=1)
        found = {m: sum(1 for s in fam.solutions if s.n == m) for m in n[ok]}
        found = {m: c + sum(1 for r in fam.rejected if r.n == m and r.delta is not None) for m, c in found.items()}
        assert dict(zip(n[ok].tolist(), changes.tolist())) == found


def test_tail_bounds_certify_no_root_outside():
    fr = FIG11.problems[0].frame()
    n = np.arange(20, 33)
    kappa, ti, status = ref.s_candidates(fr.theta0, fr.theta1, 39, n)
    sel = status == 0
    args = (n[sel], np.full(sel.sum(), 39), ti[sel], kappa[sel], np.full(sel.sum(), -0.6))
    t_lo, t_hi, cert = ref.s_tail_bounds(*args)
    assert cert.all()
    for side, t0 in (("lo", t_lo), ("hi", t_hi)):
        tt = t0[:, None] + (np.linspace(-60, 0, 400) if side == "lo" else np.linspace(0, 60, 400))[None, :]
        f, _, _ = ref.s_residual(np.exp(tt), *args)
        assert np.all(np.sign(f) == np.sign(f[:, :1])), side


def test_energy_closed_form_equals_direct_sum_and_riccati_holds():
    fams = fig11_families() + explorer.solve_problems(load_scene(str(SCENE_DIR / "figure8.toml")).problems)
    for fam in fams:
        for s in fam.solutions:
            assert s.energy_direct == pytest.approx(s.energy, rel=1e-9)          # (89) == (87)
            r = s.riccati_residual.copy()
            if s.n is not None:
                r[s.n - 1] = 0.0 if abs(r[s.n - 1]) < 1e-9 * (2 + 2 / s.delta) else r[s.n - 1]
            assert np.max(np.abs(r)) < 1e-9                                       # (91) / (53)
            assert s.endpoint_error <= 1e-12 * fam.frame.ell
            assert np.allclose(s.vertices[0], [fam.problem.x0, fam.problem.y0], atol=1e-15)


def test_s_structure_matches_paper():
    fam = fig11_families()[1]
    for s in fam.solutions:
        n = s.n
        # turning -kappa at vertices 1..n, +kappa at n+1..N; q_k^a linear on each side (90)
        assert np.allclose(s.turning[:n], -s.kappa) and np.allclose(s.turning[n:], s.kappa)
        Q = s.q ** fam.problem.a
        assert np.allclose(np.diff(Q[: n + 1]), -s.z ** fam.problem.a, rtol=1e-10)
        assert np.allclose(np.diff(Q[n:]), s.z ** fam.problem.a, rtol=1e-10)
        # the tangents: first segment at theta0, last at theta1
        d0, d1 = s.vertices[1] - s.vertices[0], s.vertices[-1] - s.vertices[-2]
        assert math.atan2(d0[1], d0[0]) == pytest.approx(math.radians(60), abs=1e-12)
        assert math.atan2(d1[1], d1[0]) == pytest.approx(math.radians(30), abs=1e-12)
        # (83), (84): the inflection edge points into [-pi/2, 0]
        e = s.vertices[n + 1] - s.vertices[n]
        assert -math.pi / 2 - 1e-12 <= math.atan2(e[1], e[0]) <= 1e-12
        assert np.all(s.curvature[:n] < 0) and s.curvature[n] == 0 and np.all(s.curvature[n + 1:] > 0)


def test_lemma71_both_orderings_by_reversal():
    """theta0 < theta_N (Lemma 7.1's second case) is the reversed curve: n -> N - n, same delta."""
    fwd = explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(15), alpha=-2 / 3, N=39)
    rev = explorer.solve(0, 0, math.radians(15), 1, 0, math.radians(60), alpha=-2 / 3, N=39)
    assert sorted(39 - s.n for s in fwd.solutions) == sorted(s.n for s in rev.solutions)
    for a in fwd.solutions:
        b = next(s for s in rev.solutions if s.n == 39 - a.n)
        assert b.delta == pytest.approx(a.delta, rel=1e-10)
        assert b.energy == pytest.approx(a.energy, rel=1e-10)
        # the reversed polyline, reflected across x = 1/2 and across the chord, is the original
        mirrored = np.c_[1 - b.vertices[::-1, 0], -b.vertices[::-1, 1]]
        assert np.allclose(mirrored, a.vertices, atol=1e-12)


@pytest.mark.parametrize("t0,t1", [(60, 15), (-60, -15), (40, -25), (-40, 25), (10, -30), (170, -120)])
def test_turning_senses(t0, t1):
    fam = explorer.solve(0, 0, math.radians(t0), 1, 0, math.radians(t1), alpha=-0.5, N=30)
    assert fam.solutions
    for s in fam.solutions:
        d0, d1 = s.vertices[1] - s.vertices[0], s.vertices[-1] - s.vertices[-2]
        assert math.atan2(d0[1], d0[0]) == pytest.approx(math.radians(t0), abs=1e-11)
        assert math.atan2(d1[1], d1[0]) == pytest.approx(math.radians(t1), abs=1e-11)
        assert np.allclose(s.vertices[-1], [1, 0], atol=1e-12)


def test_similarity_invariance():
    base = explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=-2 / 3, N=39)
    rot, scale, shift = 0.7, 3.5, np.array([-2.0, 5.0])
    R = np.array([[math.cos(rot), -math.sin(rot)], [math.sin(rot), math.cos(rot)]])
    p1 = shift + scale * R @ np.array([1.0, 0.0])
    moved = explorer.solve(shift[0], shift[1], math.radians(60) + rot, p1[0], p1[1],
                           math.radians(30) + rot, alpha=-2 / 3, N=39)
    assert [s.n for s in moved.solutions] == [s.n for s in base.solutions]
    for a, b in zip(base.solutions, moved.solutions):
        assert b.delta == pytest.approx(a.delta, rel=1e-10)
        assert b.z == pytest.approx(scale * a.z, rel=1e-10)      # z refers to l = |end - start|
        assert b.energy == pytest.approx(a.energy, rel=1e-10)
        assert np.allclose(b.vertices, shift + scale * a.vertices @ R.T, atol=1e-11)
    # C-shaped too
    c0 = explorer.solve(0, 0, 0.5, 1, 0, -0.9, alpha=0.5, N=20).chosen
    c1 = explorer.solve(shift[0], shift[1], 0.5 + rot, p1[0], p1[1], -0.9 + rot, alpha=0.5, N=20).chosen
    assert c1.beta == pytest.approx(c0.beta, rel=1e-10)
    assert np.allclose(c1.vertices, shift + scale * c0.vertices @ R.T, atol=1e-11)


def test_c_shape_structure():
    fam = explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(-30), alpha=-0.5, N=30)
    s = fam.chosen
    Q = s.q ** (-1.5)
    assert np.allclose(np.diff(Q, 2), 0, atol=1e-9 * np.abs(Q).max())        # (74)
    assert s.beta == pytest.approx(s.q[-1] / s.q[0], rel=1e-12)
    assert np.allclose(s.turning, -math.radians(90) / 30)
    assert fam.notes == []                                                      # exactly one root


def test_clothoid_convergence_rate():
    """alpha = -1 is the clothoid: the dLAC vertices approach pyclothoids' G1 fit at rate ~1/N."""
    clothoids = pytest.importorskip("pyclothoids")
    th0, th1 = math.radians(30), math.radians(-50)
    c = clothoids.Clothoid.G1Hermite(0, 0, th0, 1, 0, th1)
    s = np.linspace(0, c.length, 40001)
    P = np.array([[c.X(v), c.Y(v)] for v in s])

    def error(N):
        V = explorer.solve(0, 0, th0, 1, 0, th1, alpha=-1, N=N).chosen.vertices
        return np.sqrt(((V[:, None, :] - P[None, :, :]) ** 2).sum(-1)).min(1).max()

    e40, e80 = error(40), error(80)
    assert e80 < e40
    assert 1.8 < e40 / e80 < 2.2


def test_empty_family_is_not_an_exception_but_has_a_reason():
    fam = explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(45), alpha=0.5, N=8)   # no two-sided member
    assert fam.choice is None and fam.solutions == []
    assert "Lemma 7.1" in fam.reason() and "(86)" in fam.reason()


@pytest.mark.parametrize("kwargs,match", [
    (dict(alpha=-0.5, N=1), "N must be"),
    (dict(alpha=float("nan"), N=10), "finite"),
    (dict(alpha=-0.5, N=10, x1=0.0), "coincide"),
])
def test_bad_input_raises_dlac_error(kwargs, match):
    args = dict(x0=0.0, y0=0.0, theta0=0.5, x1=1.0, y1=0.0, theta1=-0.5)
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        explorer.solve(args.pop("x0"), args.pop("y0"), args.pop("theta0"), args.pop("x1"),
                       args.pop("y1"), args.pop("theta1"), **args)


def test_tangent_along_chord_has_no_curve_and_says_why():
    fam = explorer.solve(0, 0, 0.0, 1, 0, math.radians(-30), alpha=-0.5, N=30)
    assert fam.solutions == [] and "along the chord" in fam.reason()


def test_straight_chord_is_an_error():
    with pytest.raises(InputError):
        explorer.solve(0, 0, 0.0, 2, 0, 0.0, alpha=-0.5, N=10)


def test_c_evaluate_matches_per_curve_sums():
    """The batched c_evaluate equals (87) and (53) summed curve by curve, for mixed N."""
    rng = np.random.default_rng(5)
    N = rng.integers(2, 40, 60)
    a = rng.choice([-2.0, -1.5, -0.5, 0.5, 2.0], 60)
    theta0 = rng.uniform(0.1, 1.4, 60)
    kappa = (theta0 + rng.uniform(0.1, 1.4, 60)) / N
    lo, hi, _ = ref.c_bracket_roots(N, theta0, kappa, a)
    s = ref.c_refine_roots(N, theta0, kappa, a, lo, hi)[:, 0]
    keep = np.isfinite(s)
    args = (s[keep], np.ones(keep.sum()), N[keep], theta0[keep], kappa[keep], a[keep])
    beta, q0, energy, e_dir, res, status = ref.c_evaluate(*args)
    q, _ = ref.c_segment_lengths(*args)
    assert keep.sum() > 40 and np.all(status == ref.STATUS["ok"])
    for i in range(keep.sum()):
        qi = q[i, : N[keep][i] + 1]
        assert e_dir[i] == pytest.approx(forms.energy_direct_from_q(qi, a[keep][i])[0], rel=1e-12)
        assert e_dir[i] == pytest.approx(energy[i], rel=1e-9)
        assert res[i] == pytest.approx(np.max(np.abs(forms.riccati_residual_from_q(qi, a[keep][i])), initial=0), abs=1e-12)


def _mixed_s_batch(rng, C=40):
    N = rng.choice([3, 8, 24, 61, 120], C)
    n = np.array([rng.integers(0, k + 1) for k in N])
    kappa = rng.uniform(0.01, 0.2, C)
    theta_i = -rng.uniform(0.0, 1.5, C)
    p = rng.choice([-3.0, -0.7, 0.5, 2.0, 40.0, -50.0], C)
    delta = np.exp(rng.uniform(-4, 4, (C, 3)))
    return delta, n, N, theta_i, kappa, p


def test_s_residual_sums_at_once_and_term_by_term_give_the_same_bits(monkeypatch):
    """(80)'s sums over every term in one array (few lanes) and term by term over the rows with
    N >= k (many lanes) are the same operations in the same order: the same bits."""
    args = _mixed_s_batch(np.random.default_rng(11), C=60)
    monkeypatch.setattr(ref, "SMALL_SUMS", 1 << 40)
    at_once = ref.s_residual(*args)
    monkeypatch.setattr(ref, "SMALL_SUMS", 0)
    by_term = ref.s_residual(*args)
    for a, b in zip(at_once, by_term):
        assert np.array_equal(a, b, equal_nan=True)


@pytest.mark.parametrize("small_sums", [0, 1 << 40], ids=["term-by-term", "at-once"])
def test_s_residual_and_refine_rows_do_not_depend_on_their_batch(monkeypatch, small_sums):
    """The reference's (80) sums on a batch of mixed N (term k on the rows with N >= k alone)
    and its root refinement (the lanes not yet converged alone) give each row the bits it gets
    alone: the straightforward sum over every k <= N of that one row."""
    monkeypatch.setattr(ref, "SMALL_SUMS", small_sums)
    C = 40
    delta, n, N, theta_i, kappa, p = _mixed_s_batch(np.random.default_rng(7), C)
    f, g, df = ref.s_residual(delta, n, N, theta_i, kappa, p)
    for i in range(C):
        fi, gi, dfi = ref.s_residual(delta[i:i + 1], n[i:i + 1], N[i:i + 1], theta_i[i:i + 1], kappa[i:i + 1],
                                     p[i:i + 1])
        assert np.array_equal(fi[0], f[i]) and np.array_equal(gi[0], g[i]) and np.array_equal(dfi[0], df[i])
        if abs(p[i]) <= ref.P_BIG:                       # the plain sum of (80) and (79), scaled by rho^-p
            j = np.abs(np.arange(N[i] + 1) - n[i])[:, None]
            rho = delta[i] if p[i] < 0 else 1.0 + delta[i]
            w = ((j + delta[i]) / rho) ** p[i]
            phi = theta_i[i] + j * kappa[i]
            np.testing.assert_allclose(f[i], np.sum(w * np.sin(phi), axis=0), rtol=1e-9, atol=1e-12 * float(np.max(np.sum(w, 0))))
            np.testing.assert_allclose(g[i], np.sum(w * np.cos(phi), axis=0), rtol=1e-9, atol=1e-12 * float(np.max(np.sum(w, 0))))
    lo, hi = np.log(delta[:, :2]) - 0.5, np.log(delta[:, :2]) + 0.5
    lo[::3, 1] = np.nan                                  # lanes without a bracket
    r = ref.s_refine_roots(n, N, theta_i, kappa, p, lo, hi)
    for i in range(0, C, 10):
        ri = ref.s_refine_roots(n[i:i + 1], N[i:i + 1], theta_i[i:i + 1], kappa[i:i + 1], p[i:i + 1],
                                lo[i:i + 1], hi[i:i + 1])
        assert np.array_equal(ri[0], r[i], equal_nan=True)
