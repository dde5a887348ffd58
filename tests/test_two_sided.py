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


# ---- near alpha = 0 and alpha = 1 (docs/two_sided_s.md (119)-(129)) ----------------------------

def _zeta_decimal(s, q, M: int = 40):
    """Hurwitz zeta(s, q) in `decimal` arithmetic: Euler-Maclaurin after M terms, 8 Bernoulli terms."""
    from decimal import Decimal as D
    bern = [D(1) / 6, D(-1) / 30, D(1) / 42, D(-1) / 30, D(5) / 66, D(-691) / 2730, D(7) / 6, D(-3617) / 510]
    x = M + q
    out = sum((j + q) ** (-s) for j in range(M)) + x ** (1 - s) / (s - 1) + x ** (-s) / 2
    fact, rising = D(1), D(1)
    for k, b in enumerate(bern, start=1):
        fact *= (2 * k - 1) * (2 * k)
        rising *= (s + 2 * k - 2) if k == 1 else (s + 2 * k - 3) * (s + 2 * k - 2)
        out += b / fact * rising * x ** (-s - 2 * k + 1)
    return out


def _delta_star_decimal(p: float):
    """The root of (109) in 50-digit decimals, as (120): delta^p / 2 + zeta(-p, 1 + delta) = 0, by
    geometric bisection; p the float64 p of the solve (its own digits matter at eps ~ 1e-11)."""
    from decimal import Decimal as D, localcontext
    with localcontext() as ctx:
        ctx.prec = 50
        P = D(p)
        f = lambda d: d ** P / 2 + _zeta_decimal(-P, 1 + d)  # noqa: E731
        eps = 1 + P
        lo, hi = eps / 8, D(10)
        for _ in range(70):
            mid = (lo * hi).sqrt()
            lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
        return float((lo * hi).sqrt())


@pytest.mark.parametrize("alpha", [-0.3, -1e-3, -5e-4, -1e-5, -1e-8, -1e-11])
def test_delta_star_near_the_pole(alpha):
    """(109) near p = -1 (alpha -> 0-): delta* against 50-digit decimal arithmetic ((120), its own
    Euler-Maclaurin) to 1e-12, and the asymptote (121) delta* = (eps/2)(1 + O(eps log eps))."""
    from explorer.model import forms
    d = ts.delta_star(alpha)
    ref = _delta_star_decimal(forms.p_of(alpha - 1.0))
    assert abs(d / ref - 1) < 1e-12
    eps = 1.0 + forms.p_of(alpha - 1.0)                         # exact (Sterbenz): the eps of the float p
    if eps < 1e-2:
        assert abs(d / (eps / 2) - 1) < 3 * eps * abs(math.log(eps))


def test_scaled_weights_are_97():
    """(122)-(124) for p > 0: the member's vertices rebuilt from (97) with its z_L, z_R (no scale)
    at p = 20 and p = 2, and log z consistent with z."""
    for alpha, th, N in [(1.05, math.radians(1.0), 60), (1.5, math.radians(10.0), 30)]:
        m = [m for m in ts.solve_two_sided(th, th, alpha, N, n=N // 2) if m.status == "ok"][0]
        q, V = rebuilt(m)
        assert np.abs(V - m.vertices).max() < 1e-10 and np.abs(q / m.q - 1).max() < 1e-10
        assert m.residuals["joint"] < 1e-12 and m.residuals["scale"] < 1e-12


def test_no_overflow_near_one():
    """alpha = 1.001 (p = 1000): (n + delta)^p, r^(1+p) and z_L = 1/C overflow float64 unscaled;
    with (122)-(126) the members exist, q_min within MIN_SEGMENT, log z_L finite."""
    from explorer.theory import two_sided_batch as tb
    th = math.radians(0.01)
    m = tb.chosen_members(np.full(2, th), np.full(2, th), np.array([40, 1280]), np.full(2, 1.001))
    assert m["found"].all() and np.all(np.isfinite(m["log_zl"])) and np.all(m["qmin"] >= 1e-300)
    assert np.all(m["log_zl"] < -2000)                         # z_L = e^log_zl underflows: log z carries it
    assert ts.mean_offset(1.001, 1280) > 1000 and ts.mean_offset(1 + 1 / 64, 1000) == 1.0   # (126)


@pytest.mark.parametrize("p,deg", [(20.0, 1.0), (50.0, 0.1), (100.0, 0.1)])
def test_smooth_theta_i_near_one(p, deg):
    """(125): the symmetric smooth S-LAC (lacg1.solve_s) has theta_I = -(p + 1) theta + O(theta^3)."""
    from explorer.model.problem import G1Problem
    from explorer.theory.lacg1 import solve_s
    th = math.radians(deg)
    (s,) = [s for s in solve_s(G1Problem(0, 0, th, 1, 0, th, 1 + 1 / p, 20)) if s.theta_i > -math.pi / 2]
    assert abs(s.theta_i / th / -(p + 1) - 1) < 1e-2


@pytest.mark.parametrize("alpha,deg,Ns", [(-1e-3, 30.0, (20, 40, 80, 160)), (-1e-5, 30.0, (20, 40, 80, 160)),
                                          (1.01, 0.1, (320, 640, 1280))])
def test_theta_i_converges_near_0_and_1(alpha, deg, Ns):
    """The chosen member's theta_I tends to the smooth S-LAC's (lacg1.solve_s) like 1/N near alpha = 0-
    and like p/N near alpha = 1+ (128): each doubling of N halves the error (0.4 .. 0.6)."""
    from explorer.model.problem import G1Problem
    from explorer.theory import two_sided_batch as tb
    from explorer.theory.lacg1 import solve_s
    th = math.radians(deg)
    (s,) = [s for s in solve_s(G1Problem(0, 0, th, 1, 0, th, alpha, 20)) if s.theta_i > -math.pi / 2]
    m = tb.chosen_members(np.full(len(Ns), th), np.full(len(Ns), th), np.array(Ns), np.full(len(Ns), alpha))
    assert m["found"].all()
    err = np.abs(m["theta_i"] - s.theta_i)
    assert np.all((err[1:] / err[:-1] > 0.4) & (err[1:] / err[:-1] < 0.6))


@pytest.mark.parametrize("edge,deg,N,slope", [(-1e-3, 30.0, 40, 2.0), (-1e-3, 25.0, 80, 2.0), (1 + 1 / 64, 0.5, 160, 200.0)])
def test_no_jump_at_the_old_alpha_edges(edge, deg, N, slope):
    """The rows used to stop at alpha = -1e-3 and 1 + 1/64: across them the chosen member keeps its n
    and theta_I, kappa_L move by O(d alpha)."""
    from explorer.theory import two_sided_batch as tb
    h = 1e-7
    al = np.array([edge - h, edge, edge + h])
    m = tb.chosen_members(np.full(3, math.radians(30.0 if edge < 0 else deg)), np.full(3, math.radians(deg)),
                          np.full(3, N), al)
    assert m["found"].all() and len(set(m["n"])) == 1
    assert np.abs(np.diff(m["theta_i"])).max() < slope * h and np.abs(np.diff(m["kappa_l"])).max() < slope * h


def test_near_one_band_has_no_smooth_member():
    """alpha = 1.001 .. 1.015, theta0 = theta1 = 30 deg: no smooth S-LAC in (111) ((125): it needs theta
    <~ (pi/2)(alpha - 1)/alpha) and no two-sided member either (brute force, every n)."""
    from explorer.model.problem import G1Problem
    from explorer.theory.lacg1 import solve_s
    th = math.radians(30.0)
    for alpha in (1.01, 1.015):
        assert not [s for s in solve_s(G1Problem(0, 0, th, 1, 0, th, alpha, 20)) if s.theta_i >= -math.pi / 2]
        assert not [m for m in ts.solve_two_sided(th, th, alpha, 20, grid=64) if m.status == "ok"]


def test_no_smooth_s_for_0_to_1():
    """(129): lacg1 has no S-LAC for 0 <= alpha <= 1, and the offset rule raises there."""
    from explorer.model.errors import DLACError
    from explorer.model.problem import G1Problem
    from explorer.theory.lacg1 import solve_s
    for alpha in (0.0, 0.5, 1.0):
        with pytest.raises(DLACError):
            solve_s(G1Problem(0, 0, 0.5, 1, 0, 0.5, alpha, 20))
        with pytest.raises(InputError):
            ts.delta_star(alpha)
