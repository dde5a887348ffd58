"""Two-sided S-dLAC (explorer.theory.two_sided, docs/two_sided_s.md (97)-(112)) against routes
of its own: the vertices rebuilt from the returned parameters by (97)/(98) and summed with
math.fsum, the tangents from atan2 of the end segments; the paper's members from explorer.solve;
the clothoid from pyclothoids' G1Hermite; zeta from direct partial sums."""
from __future__ import annotations

import math

import numpy as np
import pytest

import explorer
from explorer.model.errors import InputError
from explorer.theory import two_sided as ts
from support import hausdorff

TH0 = math.radians(30.0)
STEP = math.radians(1.0)


def rebuilt(m):
    """Vertices from (n, theta_I, kappa_L, kappa_R, z, delta) alone: (97), (98), (73)."""
    p = 1.0 / (m.alpha - 1.0)
    q, phi = [], []
    for k in range(m.N + 1):
        if k <= m.n:
            q.append(m.z_l * (m.n - k + m.delta_l) ** p)
            phi.append(m.theta_i + (m.n - k) * m.kappa_l)
        else:
            q.append(m.z_r * (k - m.n + m.delta_r) ** p)
            phi.append(m.theta_i + (k - m.n) * m.kappa_r)
    x = [0.0] + [math.fsum(qi * math.cos(f) for qi, f in zip(q[:k], phi[:k])) for k in range(1, m.N + 2)]
    y = [0.0] + [math.fsum(qi * math.sin(f) for qi, f in zip(q[:k], phi[:k])) for k in range(1, m.N + 2)]
    return np.array(q), np.stack([x, y], 1)


@pytest.mark.parametrize("seed", range(6))
def test_g1_hermite_conditions(seed):
    """Every member: endpoint (1, 0), both tangents, the tangent balance (100), the joint (99) and
    the common scale (102), rebuilt independently, to ~1e-12."""
    rng = np.random.default_rng(seed)
    th0, th1 = rng.uniform(0.1, 1.3, 2)
    alpha = float(rng.uniform(-3.0, -0.2))
    N = int(rng.choice([5, 20, 61]))
    ms = ts.solve_two_sided(th0, th1, alpha, N)
    assert ms and ms[0].status == "ok"
    p = 1.0 / (alpha - 1.0)
    for m in ms:
        q, V = rebuilt(m)
        assert np.allclose(q, m.q, rtol=1e-12, atol=0)
        assert np.abs(V - m.vertices).max() < 1e-12
        assert math.hypot(V[-1, 0] - 1.0, V[-1, 1]) < 1e-12
        d0, d1 = V[1] - V[0], V[-1] - V[-2]
        assert abs(math.atan2(d0[1], d0[0]) - th0) < 1e-12
        assert abs(math.atan2(d1[1], d1[0]) - th1) < 1e-12
        assert abs(th0 - m.n * m.kappa_l + (N - m.n) * m.kappa_r - th1) < 1e-12          # (100)
        assert abs(m.z_l * m.delta_l ** p / (m.z_r * m.delta_r ** p) - 1.0) < 1e-12        # (99)
        assert abs(m.z_l * m.kappa_l ** (-1 - p) / (m.z_r * m.kappa_r ** (-1 - p)) - 1.0) < 1e-12   # (102)
        assert abs(math.sqrt(m.delta_l * m.delta_r) - ts.delta_star(alpha)) < 1e-12         # (104), (109)


@pytest.mark.parametrize("N", [20, 39, 40, 80])
def test_band_filled_and_continuous(N):
    """theta0 = 30 deg, theta1 = 20..40 deg by 1 deg (the band where explorer.solve has no member at
    N = 20, 40, 80): a chosen admissible member at every step; the n = N // 2 branch has one admissible
    member at every step whose vertices and parameters move less than 0.3 and 0.5 times the step
    (measured 0.15-0.18 and 0.26)."""
    prev = None
    for t1 in range(20, 41):
        th1 = math.radians(t1)
        assert ts.solve_two_sided(TH0, th1, -1.0, N)[0].status == "ok"
        (m,) = [m for m in ts.branch(TH0, th1, -1.0, N, N // 2) if m.status == "ok"]
        if prev is not None:
            assert np.abs(m.vertices - prev.vertices).max() < 0.3 * STEP
            for key in ("theta_i", "kappa_l", "kappa_r", "z_l", "z_r", "delta_l", "delta_r"):
                assert abs(getattr(m, key) - getattr(prev, key)) < 0.5 * STEP, key
        prev = m


@pytest.mark.parametrize("N", [20, 40])
def test_continuous_through_symmetry(N):
    """theta1 = 29.5..30.5 deg by 0.1 deg: the chosen member keeps n = N/2 and moves in proportion
    to the step; at theta1 = theta0 its sides are equal (the n = N/2 member of (81))."""
    step = math.radians(0.1)
    prev = None
    for t1 in np.linspace(29.5, 30.5, 11):
        m = ts.solve_two_sided(TH0, math.radians(t1), -1.0, N)[0]
        assert m.n == N // 2
        if prev is not None:
            assert np.abs(m.vertices - prev.vertices).max() < 0.3 * step
        if abs(t1 - 30.0) < 1e-9:
            assert abs(m.ratio - 1.0) < 1e-12
        prev = m


@pytest.mark.parametrize("N,bound", [(20, 2e-3), (40, 5e-4), (80, 1.5e-4)])
def test_choice_switch_is_small(N, bound):
    """Where the chosen n changes, the two members (same data, n and n +- 1) differ by O(1/N^2)
    (measured 1.1e-3, 2.8e-4, 7.3e-5: 0.42 / N^2)."""
    worst = 0.0
    for t1 in np.arange(20.0, 40.01, 1.0):
        ms = ts.solve_two_sided(TH0, math.radians(t1), -1.0, N)
        b = ms[0]
        s = min((m for m in ms[1:] if abs(m.n - b.n) == 1 and m.status == "ok"), key=lambda m: abs(math.log(m.ratio)))
        if abs(math.log(s.ratio)) - abs(math.log(b.ratio)) < 0.05:
            worst = max(worst, hausdorff(b.vertices, s.vertices))
    assert 0.0 < worst < bound


@pytest.mark.parametrize("x,alpha,N", [((30, 20), -1.0, 20), ((30, 40), -1.0, 20), ((30, 22), -1.0, 40),
                                       ((60, 15), -2 / 3, 39), ((60, 30), -2 / 3, 39), ((60, 45), -2 / 3, 39),
                                       ((50, 10), -0.4, 60)])
def test_reproduces_paper_members(x, alpha, N):
    """Every admissible member of explorer.solve (the paper's (78)-(82)) is the two-sided member with
    equal sides, and lies on the free-offset branch (delta = the paper's delta gives ratio 1)."""
    th0, th1 = map(math.radians, x)
    fam = explorer.solve(0, 0, th0, 1, 0, th1, alpha=alpha, N=N)
    paper = [s for s in fam.solutions if s.status == "ok" and not s.two_sided]
    assert paper
    for s in paper:
        eq = [m for m in ts.equal_sides(th0, th1, alpha, N, s.n) if abs(m.delta_l / s.delta - 1) < 1e-8]
        assert len(eq) == 1 and eq[0].status == "ok"
        assert np.abs(eq[0].vertices - s.vertices).max() < 1e-10
        assert abs(eq[0].energy - s.energy) < 1e-9 * s.energy
        br = [m for m in ts.branch(th0, th1, alpha, N, s.n, delta=s.delta) if abs(m.ratio - 1) < 1e-9]
        assert len(br) == 1 and np.abs(br[0].vertices - s.vertices).max() < 1e-10


@pytest.mark.parametrize("t1", [25.0, 30.0, 35.0])
def test_converges_to_clothoid(t1):
    """alpha = -1: Hausdorff distance to pyclothoids' G1Hermite clothoid decreases at every doubling
    of N = 20..160, like 1/N (N d = 0.07..0.10 measured; slope of log d over log N within 1 +- 0.15)."""
    clothoids = pytest.importorskip("pyclothoids")
    th1 = math.radians(t1)
    c = clothoids.Clothoid.G1Hermite(0, 0, TH0, 1, 0, th1)
    X, Y = c.SampleXY(3000)
    W = np.stack([X, Y], 1)
    Ns = np.array([20, 40, 80, 160])
    d = np.array([hausdorff(ts.solve_two_sided(TH0, th1, -1.0, int(N))[0].vertices, W) for N in Ns])
    assert np.all(np.diff(d) < 0)
    assert np.all((0.03 < Ns * d) & (Ns * d < 0.15))
    slope = np.polyfit(np.log(Ns), np.log(d), 1)[0]
    assert -1.15 < slope < -0.85


@pytest.mark.parametrize("alpha", [-1.0, -2 / 3, -0.2, -4.0])
def test_offset_rule_and_energy(alpha):
    """(109) holds against partial sums of zeta; (110) is the per-branch direct sum of (87)."""
    p = 1.0 / (alpha - 1.0)
    d = ts.delta_star(alpha)
    J = 200000
    j = np.arange(J, dtype=float)
    zeta = math.fsum((j + d) ** p) - (J + d) ** (1 + p) / (1 + p) + 0.5 * (J + d) ** p    # Euler-Maclaurin tail
    assert abs(zeta - 0.5 * d ** p) < 1e-6 * d ** p
    m = ts.solve_two_sided(math.radians(40), math.radians(25), alpha, 30)[0]
    a = alpha - 1.0

    def side(q, z):
        return sum((q[k + 1] / q[k]) ** a + (q[k] / q[k + 1]) ** a + (z * z / (q[k] * q[k + 1])) ** a
                   for k in range(len(q) - 1))
    direct = side(m.q[: m.n + 1], m.z_l) + side(m.q[m.n:], m.z_r)
    assert abs(direct - m.energy) < 1e-9 * m.energy


def test_bad_input():
    with pytest.raises(InputError):
        ts.delta_star(0.5)
    with pytest.raises(InputError):
        ts.solve_two_sided(0.3, -0.2, -1.0, 20)
    with pytest.raises(InputError):
        ts.solve_two_sided(0.3, 0.2, -1.0, 1)
    with pytest.raises(InputError):
        ts.solve_two_sided(0.3, 0.2, float("nan"), 20, delta=0.1)
    from explorer.model.problem import G1Problem
    with pytest.raises(InputError):
        ts.solve_problem(G1Problem(0, 0, 0.5, 1, 0, -0.5, -1.0, 20))


@pytest.mark.parametrize("mirror", [False, True])
def test_world_frame(mirror):
    """solve_problem: a rotated, scaled, translated (and mirrored) S problem; the world vertices
    start and end at the given points along the given tangents."""
    from explorer.model.problem import G1Problem
    c, s, L = math.cos(0.7), math.sin(0.7), 2.5
    sg = -1.0 if mirror else 1.0
    th0, th1 = 0.7 + sg * math.radians(35), 0.7 + sg * math.radians(28)
    pb = G1Problem(1.0, -2.0, th0, 1.0 + L * c, -2.0 + L * s, th1, -1.0, 30)
    (m, V), *_ = ts.solve_problem(pb)
    assert m.status == "ok"
    assert np.abs(V[0] - [1.0, -2.0]).max() < 1e-12 and np.abs(V[-1] - [1.0 + L * c, -2.0 + L * s]).max() < 1e-12
    d0, d1 = V[1] - V[0], V[-1] - V[-2]
    assert abs(math.atan2(d0[1], d0[0]) - th0) < 1e-12 and abs(math.atan2(d1[1], d1[0]) - th1) < 1e-12


@pytest.mark.parametrize("N", [19, 39, 79])
def test_odd_N_symmetric_tie(N):
    """Odd N, theta1 = theta0: n = (N -+ 1)/2 are point-mirror images with ratios r and 1/r; (112)
    takes the smaller n, and the two differ by O(1/N^2) (measured 0.38-0.40 / N^2)."""
    ms = ts.solve_two_sided(TH0, TH0, -1.0, N)
    a = ms[0]
    (b,) = [m for m in ms if m.n == N - a.n and m.status == "ok"]
    assert a.n == (N - 1) // 2 and abs(a.ratio * b.ratio - 1.0) < 1e-12
    assert np.abs((np.array([1.0, 0.0]) - b.vertices[::-1]) - a.vertices).max() < 1e-12   # the point mirror
    assert hausdorff(a.vertices, b.vertices) < 0.6 / N ** 2
