"""search = "direct" (explorer.splines.direct): the G2 equations solved from the circle tangents,
the free ends by the Lagrange conditions (docs/spline.md (160)-(166)); where it does not
converge, the grid search and the polish (the same result as search = "grid").  search = "auto"
(the default): the direct state, and where the spline inflects also the grid + polish's, the G2
state of least J (181)."""
from __future__ import annotations

import numpy as np
import pytest

import explorer
from explorer.io.scene import load_scene
from explorer.model.splinespec import SplineSpec
from explorer.splines import SearchOptions, solve
from explorer.splines.direct import STENCIL9, _derivs, direct, lagrange
from explorer.splines.search import start_tangents
from kernels import available_backends, get_backend

FAST = next((b for b in ("opencl:pocl:0", "warp:cpu") if b in available_backends()), "numpy")


def scene(name):
    return next(s for s in load_scene("scenes/spline.toml").splines if s.name == name)


def angle_diff(a, b):
    return float(np.max(np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))))


def test_the_stencil_derivatives_are_those_of_a_quadratic():
    """(164): the 3 x 3 stencil's central differences are exact on a quadratic in (a, b)."""
    eps = 1e-3
    f = lambda a, b: 1.0 + 2.0 * a - 3.0 * b + 0.5 * a * a + 4.0 * a * b - 1.5 * b * b  # noqa: E731
    Q = np.array([f(0.1 + eps * s[0], -0.2 + eps * s[1]) for s in STENCIL9])[None, None]
    q0, qa, qb, qaa, qbb, qab = (float(v[0, 0]) for v in _derivs(Q, eps))
    assert (q0, qa, qb) == pytest.approx((f(0.1, -0.2), 2.0 + 0.1 + 4.0 * -0.2, -3.0 + 4.0 * 0.1 + 3.0 * 0.2),
                                         rel=1e-9)
    assert (qaa, qbb, qab) == pytest.approx((1.0, -3.0, 4.0), rel=1e-6)


def test_a_free_end_is_the_least_energy_G2_state():
    """The spiral-like row (all C spans), free ends: the Lagrange conditions (161)/(162) hold at
    the result, and moving the free end tangent along the G2 states (the end clamped there, the
    rest polished) raises the energy on both sides (a minimum, not a saddle)."""
    spec = scene("spiral-like row")
    be = get_backend(FAST)
    phi0 = start_tangents(spec, "circle")
    phi, codes, res, solved, note, ok = direct(spec, be, phi0, 1e-9)
    assert ok and res <= 1e-9 and "Lagrange" in note, note
    r = explorer.splines.evaluate(spec, phi, be, codes=codes)
    assert r.max_relative_jump() <= 1e-8
    energies = []
    for d in (-2e-3, 2e-3):
        fixed = {0: float(phi[0] + d), spec.point_count - 1: float(phi[-1])}
        clamped = SplineSpec.make(spec.points, alpha=spec.alpha, N=spec.N, fixed=fixed, ends="clamped")
        q = solve(clamped, be)
        assert q.g2_residual <= 1e-9
        energies.append(q.energy)
    assert min(energies) > r.energy


def test_the_default_equals_the_grid_where_direct_converges():
    """The spiral-like row free, the gentle S clamped (a two-sided S span): the default call's
    tangents are the grid search's + polish's within 1e-6 rad, the energy within 1e-6."""
    for name, kw in (("spiral-like row", {}), ("gentle S", {"ends": "clamped"})):
        spec = scene(name)
        if kw:
            from explorer.splines import circle_tangents
            ct = circle_tangents(spec.points)
            kw = dict(ends="clamped", start_tangent=float(ct[0]), end_tangent=float(ct[-1]))
        d = explorer.spline(spec.points, alpha=-1, N=int(spec.N[0]), backend=FAST, search="direct", **kw)
        assert d.stop_reason.startswith("direct G2"), d.stop_reason
        g = explorer.spline(spec.points, alpha=-1, N=int(spec.N[0]), backend=FAST, search="grid", **kw)
        assert angle_diff(d.tangents, g.tangents) <= 1e-6
        assert d.energy == pytest.approx(g.energy, rel=1e-6)
        assert d.max_relative_jump() <= max(g.max_relative_jump(), 1e-8)
        assert d.problems_solved < g.problems_solved
        a = explorer.spline(spec.points, alpha=-1, N=int(spec.N[0]), backend=FAST, **kw)     # the default, auto
        assert a.energy <= g.energy * (1 + 1e-12) and a.max_relative_jump() <= 1e-8


def test_where_direct_does_not_converge_the_grid_result_stands():
    """A row whose free-end G2 state needs two-sided S spans where there are none (the sine row
    of issue 26 at alpha = 0.5: no delta* (109), docs/two_sided_s.md): the Lagrange solve on the
    paper's members does not converge; the default call is then the grid search + polish,
    bitwise, and says so."""
    x = np.arange(10.0)
    pts = np.stack([x, 0.8 * np.sin(0.45 * x)], 1)
    spec = SplineSpec.make(pts, alpha=0.5, N=24)
    be = get_backend(FAST)
    opt = dict(max_levels=8, first_levels=4, stage_levels=2)
    d = solve(spec, be, SearchOptions(**opt))
    g = solve(spec, be, SearchOptions(search="grid", **opt))
    assert "direct G2 not converged" in d.stop_reason
    assert np.array_equal(d.tangents, g.tangents) and d.energy == g.energy


def test_the_wave_reaches_a_lower_G2_state_than_the_grid():
    """The bench wave, free ends (docs/spline.md (171)-(176)): the default call converges
    directly (one two-sided S span) to a G2 state whose J is below the grid search + polish's
    (today's 124.24: three two-sided spans) - checked against that route here -; at it the
    Lagrange residuals (161)/(162), evaluated afresh, vanish, the joints' jumps are at rounding,
    and clamping either end tangent 2e-3 rad off it (the rest polished on the same branches)
    raises X: a constrained minimum, not a saddle."""
    from explorer.splines.g2 import TWO, polish
    spec, _ = explorer.splines.bench_case()
    be = get_backend(FAST)
    d = solve(spec, be, SearchOptions(search="direct"))
    assert d.stop_reason.startswith("direct G2 (Lagrange"), d.stop_reason
    assert d.max_relative_jump() <= 1e-12 and d.g2_residual <= 1e-9
    g = solve(spec, be, SearchOptions(search="grid"))
    assert g.max_relative_jump() <= 1e-9
    assert d.energy < g.energy
    phi, codes, res, solved, note, ok = direct(spec, be, start_tangents(spec, "circle"), 1e-9,
                                               explorer.splines.tangents.cubic_tangents(spec.points))
    assert ok and np.array_equal(phi, d.tangents)
    assert np.count_nonzero(codes >= TWO) == 1
    st, its, _ = lagrange(spec, be, phi, codes, 1e-9, max_iter=0)
    assert st.fnorm <= 1e-12 and st.rnorm <= 1e-8
    for end in (0, spec.point_count - 1):
        for off in (-2e-3, 2e-3):
            fixed = {0: float(phi[0]), spec.point_count - 1: float(phi[-1])}
            fixed[end] += off
            clamped = SplineSpec.make(spec.points, alpha=spec.alpha, N=spec.N, fixed=fixed, ends="clamped")
            start = phi.copy()
            start[end] += off
            (q,), _ = polish(clamped, be, start[None], clamped.ends, codes=codes[None], tol=1e-12)
            assert q.norm <= 1e-9
            assert q.energy > st.energy


def test_the_secant_roots_are_the_bracketed_ones():
    """(175): the two-sided members at tangents 1e-7 .. 2e-4 rad from a solved one, their root of
    (106) followed by the secant method from the solved root, equal span_members' (the bracketed
    roots) to rounding, forward and reversed."""
    from explorer.pipeline.twosided import span_members
    from explorer.splines.twolocal import near_members
    spec, _ = explorer.splines.bench_case()
    from explorer.splines.g2 import edge_choice
    from explorer.splines.tangents import cubic_tangents
    P, j = spec.points, 4                               # span 4 of the wave: the data inflect
    phi = cubic_tangents(P)
    t0, t1 = phi[j], phi[j + 1]
    d = np.array([0.0, 1e-7, -2e-4, 1e-4, 2e-4])
    cases = [(n, rev) for rev in (True, False) for n in [edge_choice(spec, phi, j, rev)[0]] if n is not None]
    assert cases
    for n, rev in cases + [(cases[0][0] + 2, cases[0][1])]:
        c = span_members([P[j, 0]], [P[j, 1]], [t0], [P[j + 1, 0]], [P[j + 1, 1]], [t1], 39, -1.0, [n], [rev])
        assert c["found"][0]
        k = len(d)
        a, b = t0 + d, t1 - d[::-1]
        full = span_members(np.full(k, P[j, 0]), np.full(k, P[j, 1]), a, np.full(k, P[j + 1, 0]), np.full(k, P[j + 1, 1]),
                            b, 39, -1.0, np.full(k, n), np.full(k, rev))
        near = near_members(np.full(k, P[j, 0]), np.full(k, P[j, 1]), a, np.full(k, P[j + 1, 0]),
                            np.full(k, P[j + 1, 1]), b, 39, -1.0, np.full(k, n), np.full(k, rev),
                            np.full(k, c["theta_i"][0]))
        f = full["found"]
        assert np.array_equal(near["found"], f) and np.count_nonzero(f) >= 3      # beside a branch's edge: both none
        for key in ("excess", "c0", "c1", "u0", "u1"):
            assert np.allclose(near[key][f], full[key][f], rtol=1e-12, atol=1e-14), key


def test_the_followed_roots_are_members_ats():
    """(179): at the wave's solution, span_values with the two-sided roots of a state 3e-3 rad away (its centres and
    stencils followed by the secant, where the centre's root is the only one members_at brackets)
    equals span_values without them (centres bracketed, stencils by (175)) to rounding, and
    reports every centre followed; _edges from the roots of a call at such nearby tangents gives
    the same edges and excesses as without them."""
    import explorer.splines.g2 as g2
    from explorer.splines.direct import _edges
    spec, _ = explorer.splines.bench_case()
    be = get_backend(FAST)
    phi = solve(spec, be).tangents
    pairs = [(4, False), (4, True), (3, False)]
    edge, excess, _ = _edges(spec, phi, pairs, stencil=True)
    codes = np.full((1, spec.span_count), -1, np.int64)
    codes[0, 4] = g2.two_code(int(edge[0]), False)
    at = {}
    g2.span_values(spec, be, phi[None] + 3e-3, 1e-4, codes, STENCIL9, roots=at)     # a state nearby
    assert np.isfinite(at["theta_i"][0, 4])
    phis = phi[None] + np.array([[0.0], [2e-3]])
    codes2 = np.repeat(codes, 2, axis=0)
    seen = []
    follow = g2._two_followed

    def spy(*a):
        out = follow(*a)
        seen.append(out[0])
        return out
    g2._two_followed = spy
    try:
        here = {}
        got, _, _ = g2.span_values(spec, be, phis, 1e-4, codes2, STENCIL9, near=np.repeat(at["theta_i"], 2, axis=0),
                                   roots=here)
    finally:
        g2._two_followed = follow
    want, _, _ = g2.span_values(spec, be, phis, 1e-4, codes2, STENCIL9)
    assert len(seen) == 1 and np.all(seen[0][::len(STENCIL9)])              # both centres followed
    for g, w in zip(got, want):
        assert np.allclose(g, w, rtol=1e-12, atol=1e-13, equal_nan=True)
    cache = {}
    _edges(spec, phi + 3e-3, pairs, cache=cache)
    assert any(np.any(np.isfinite(v)) for v in cache.values())
    e2, x2, _ = _edges(spec, phi, pairs, stencil=True, cache=cache)
    assert np.array_equal(e2, edge)
    fin = np.isfinite(excess)
    assert np.array_equal(np.isfinite(x2), fin) and np.allclose(x2[fin], excess[fin], rtol=1e-12)


def test_the_cubic_start():
    """(171): the natural cubic spline's tangents: a straight row gives its direction, a row
    symmetric about the y axis mirrored tangents, a closed row the periodic spline's (a regular
    polygon: the circle's tangents by symmetry)."""
    from explorer.splines.tangents import cubic_tangents
    line = np.stack([np.linspace(0, 3, 5), 0.5 * np.linspace(0, 3, 5)], 1)
    assert np.allclose(cubic_tangents(line), np.arctan2(0.5, 1.0))
    x = np.array([-2.0, -1.2, 0.0, 1.2, 2.0])
    phi = cubic_tangents(np.stack([x, 0.3 * x * x], 1))
    assert angle_diff(phi, -phi[::-1]) <= 1e-12
    t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t)], 1)
    assert angle_diff(cubic_tangents(ring, closed=True), t + np.pi / 2) <= 1e-12



def random_row(seed: int, k: int, ends: str) -> SplineSpec:
    """The k-th 6-point row of a random generator (x steps 0.6 .. 1.4, y in +-0.5), N = 24."""
    rng = np.random.default_rng(seed)
    for _ in range(k + 1):
        x, y = np.cumsum(rng.uniform(0.6, 1.4, 6)), rng.uniform(-0.5, 0.5, 6)
    return SplineSpec.make(np.stack([x, y], 1), alpha=-1.0, N=24, ends=ends)


@pytest.mark.parametrize("seed,k,ends", [(30, 2, "free"), (30, 2, "natural")])
def test_the_default_reaches_the_grids_energy_on_random_rows(seed, k, ends):
    """A random row where the direct solve alone converges to another G2 state of the paper's
    members far above the grid search + polish's (seed 30's third row: J 45.7 free / 321 natural
    against 0.386 / 87.6; 7 of 30 such rows on warp:cpu, docs/spline.md (181)): the default
    ("auto") returns a G2 state whose J is at most both, the grid's here, and says so."""
    spec = random_row(seed, k, ends)
    be = get_backend(FAST)
    a = solve(spec, be)
    d = solve(spec, be, SearchOptions(search="direct"))
    g = solve(spec, be, SearchOptions(search="grid"))
    assert g.g2_residual <= 1e-9 and g.max_relative_jump() <= 1e-8
    assert g.energy < 0.5 * d.energy            # the case: the direct state alone is far above
    assert a.energy <= min(d.energy, g.energy) * (1 + 1e-12), (a.energy, d.energy, g.energy)
    assert a.max_relative_jump() <= 1e-8
    assert g.problems_solved < a.problems_solved <= d.problems_solved + g.problems_solved
    if ends == "free":                          # (183): the direct solve's starts bounded by the grid's J
        assert a.problems_solved < d.problems_solved + g.problems_solved
    assert "auto: the grid search + polish taken, J = " in a.stop_reason, a.stop_reason
    assert a.route == "grid" and d.route == "direct"


def test_the_default_keeps_the_direct_state_where_it_is_lower_and_skips_the_grid_on_plain_rows():
    """The bench wave inflects: the default runs both and keeps the direct state (J 48.4 against
    the grid's 124.24, 124.056 after (182)), bit for bit the direct solve's; the spiral-like row
    (its polyline turns one way, all C spans) runs the direct solve alone."""
    be = get_backend(FAST)
    spec, _ = explorer.splines.bench_case()
    a, d = solve(spec, be), solve(spec, be, SearchOptions(search="direct"))
    assert np.array_equal(a.tangents, d.tangents) and a.energy == d.energy
    assert a.problems_solved > d.problems_solved
    assert "auto: the direct G2 state taken, J = 48.4349 (the grid search + polish: J = 124.056)" in a.stop_reason
    assert a.route == d.route == "direct"
    spec = scene("spiral-like row")
    a, d = solve(spec, be), solve(spec, be, SearchOptions(search="direct"))
    assert np.array_equal(a.tangents, d.tangents) and a.problems_solved == d.problems_solved
    assert "grid" not in a.stop_reason and all(s.shape == "C" for s in a.spans)


def test_the_grids_state_moves_to_the_least_X_along_its_G2_states():
    """(182): on a random row where the grid search + polish's state is taken (seed 20's second,
    free ends: J 75.62 against the direct state's 98.74), the Lagrange solve on its branches moves
    it to the least X of the G2 states about it: J 75.196, lower than the polish left it, with the
    Lagrange residuals (161)/(162), evaluated afresh, at rounding and the joints' jumps too."""
    from explorer.splines.direct import refine
    from explorer.splines.g2 import stage
    from explorer.splines.search import search
    spec = random_row(20, 1, "free")
    be = get_backend(FAST)
    a = solve(spec, be)
    g = solve(spec, be, SearchOptions(search="grid"))
    assert "then Lagrange (182)" in a.stop_reason and "auto: the grid search + polish taken" in a.stop_reason
    assert a.energy < g.energy * (1 - 5e-3) and a.max_relative_jump() <= 1e-8
    phi, *_ = search(spec, be, SearchOptions(search="grid"))
    phi, codes, res, _, _ = stage(spec, be, phi, 1e-9)
    assert np.array_equal(phi, g.tangents)
    st, _ = refine(spec, be, phi, codes, 1e-9)
    assert np.array_equal(st.phi, a.tangents)
    again, its, _ = lagrange(spec, be, st.phi, st.codes, 1e-9, max_iter=0)
    assert again.fnorm <= 1e-10 and again.rnorm <= 1e-6
    square = random_row(20, 1, "natural")               # natural ends: no free end to move along
    assert refine(square, be, phi, codes, 1e-9) == (None, 0)
