"""G2 splines (explorer.splines.g2) and their end conditions (free / clamped / natural).

The polish drives the joints' curvature jumps (140) and the natural ends' (142)/(143) to zero;
with clamped or natural ends a clothoid sampled at 7 points is reproduced like 1/N; where a
span's paper branch ends before the joints match (S spans on their branch's edge, data that
inflect next to a point) the polish makes those spans two-sided S members (docs/spline.md
(145)-(151)) and reaches G2 there too; bad end conditions are one clear error."""
from __future__ import annotations

import numpy as np
import pytest

import explorer
from explorer import DLACError
from explorer.cli import main
from explorer.io.scene import load_scene
from explorer.model.splinespec import SplineSpec
from explorer.splines import SearchOptions
from explorer.splines.spans import solve_flat
from kernels import available_backends, get_backend

FAST = next((b for b in ("opencl:pocl:0", "warp:cpu") if b in available_backends()), "numpy")
SCENE = "scenes/spline.toml"
pyclothoids = pytest.importorskip("pyclothoids")


def sampled(c, m):
    s = np.linspace(0.0, c.length, m)
    return np.array([[c.X(t), c.Y(t)] for t in s]), np.array([c.Theta(t) for t in s])


CLOTHOIDS = {      # (x0, y0, theta0, kappa0, dkappa, length): the natural end's curvature is 0
    ("clamped", "clamped"): (0.0, 0.0, 0.2, 0.3, 0.25, 4.0),
    ("natural", "clamped"): (0.0, 0.0, 0.2, 0.0, 0.35, 4.0),
    ("clamped", "natural"): (0.0, 0.0, 0.2, -1.0, 0.25, 4.0),
}


@pytest.mark.parametrize("ends", list(CLOTHOIDS))
def test_a_sampled_clothoid_is_reproduced_like_one_over_N(ends):
    from scipy.spatial import cKDTree
    c = pyclothoids.Clothoid.StandardParams(*CLOTHOIDS[ends])
    pts, th = sampled(c, 7)
    tree = cKDTree(sampled(c, 40001)[0])
    kw = {k: v for k, v, e in (("start_tangent", th[0], ends[0]), ("end_tangent", th[-1], ends[1]))
          if e == "clamped"}
    d = []
    for N in (10, 20, 40):
        r = explorer.spline(pts, alpha=-1, N=N, backend=FAST, ends=ends, **kw)
        assert r.g2_residual is not None and r.g2_residual <= 1e-9
        assert r.max_relative_jump() <= 1e-9
        assert all(s.shape == "C" for s in r.spans)
        d.append(float(np.max(tree.query(r.vertices())[0])))
    rates = np.array(d[:-1]) / np.array(d[1:])
    assert np.all((rates > 1.8) & (rates < 2.2)), (d, rates)       # 1/N (measured N d = 0.049 .. 0.070)
    assert 10 * d[0] < 0.1


def test_a_natural_end_is_the_zero_of_the_extrapolated_q_a():
    c = pyclothoids.Clothoid.StandardParams(*CLOTHOIDS[("natural", "clamped")])
    pts, th = sampled(c, 7)
    r = explorer.spline(pts, alpha=-1, N=20, backend=FAST, ends=("natural", "clamped"), end_tangent=th[-1])
    q = r.solutions()[0].q
    a = -2.0
    assert abs(3 * q[0] ** a - q[1] ** a) <= 1e-8 * q[1] ** a            # (141): q^a at the end point is 0
    assert abs(r.spans[0].curvature_start) < 0.6 * abs(r.solutions()[0].curvature[1])


def test_end_ratios_match_the_members_segments():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.4]])
    for t0, t1, shape in ((0.4, -0.3, "C"), (0.4, 0.3, "S")):
        N = np.array([24])
        ex, c0, c1, ci, code, u0, u1 = solve_flat(P, np.array([0]), np.array([1]), N, -1.0, np.array([0]),
                                                  np.array([t0]), np.array([t1]), FAST, ratios=True)
        sol = explorer.solve(0.0, 0.0, t0, 1.0, 0.0, t1, alpha=-1.0, N=24).chosen
        assert sol.shape == shape
        q = sol.q
        np.testing.assert_allclose([u0[0], u1[0]], [(q[1] / q[0]) ** -2.0, (q[-2] / q[-1]) ** -2.0], rtol=1e-9)


@pytest.mark.parametrize("name", ["spiral-like row", "closed row"])
def test_the_polish_makes_the_all_C_rows_G2(name):
    spec = next(sp for sp in load_scene(SCENE).splines if sp.name == name)
    plain = explorer.splines.solve(spec, FAST, SearchOptions(g2=False))
    g2 = explorer.splines.solve(spec, FAST, SearchOptions(search="grid"))     # the polish after the grid
    assert plain.max_relative_jump() > 1e-6
    assert g2.max_relative_jump() <= 1e-9 and "G2 polish: |F|" in g2.stop_reason
    assert g2.joint_term <= 1e-12 * g2.energy
    assert g2.energy <= plain.energy * 1.01                     # the least-norm steps (144) move little
    assert np.max(np.abs(np.angle(np.exp(1j * (g2.tangents - plain.tangents))))) < 1e-3
    for sp, sol in zip(g2.spans, g2.solutions()):           # the families' chosen members are the spans'
        assert sol.q[0] == pytest.approx(sp.q0, rel=1e-12) and sol.shape == sp.shape


def sine_row(N):
    x = np.arange(10.0)
    return SplineSpec.make(np.stack([x, 0.8 * np.sin(0.45 * x)], 1), alpha=-1.0, N=N, name=f"sine N={N}")


def rows():
    scene = {sp.name: sp for sp in load_scene(SCENE).splines}
    return {"sine24": sine_row(24), "sine39": sine_row(39), "gentle S": scene["gentle S"],
            "wave": explorer.splines.bench_case()[0]}


@pytest.fixture(scope="module")
def searched():
    """The default search (no polish) on the rows of issue 26 that inflect: (spec, tangents)."""
    return {k: (sp, explorer.splines.solve(sp, FAST, SearchOptions(g2=False)).tangents) for k, sp in rows().items()}


def polished(spec, phi):
    from explorer.splines.g2 import stage
    from explorer.splines.result import evaluate
    ph, codes, res, n, note = stage(spec, get_backend(FAST), phi, 1e-9)
    r = evaluate(spec, ph, FAST, codes=codes)
    r.stop_reason, r.g2_residual = note, res
    return r


@pytest.mark.parametrize("name", ["sine24", "sine39", "gentle S", "wave"])
@pytest.mark.parametrize("ends", ["free", "natural"])
def test_rows_that_inflect_are_G2_with_two_sided_S_spans(searched, name, ends):
    spec, phi = searched[name]
    spec = spec.with_ends(ends)
    r = polished(spec, phi)
    assert r.g2_residual <= 1e-9 and r.max_relative_jump() <= 1e-8, (r.stop_reason, r.max_relative_jump())
    assert "two-sided S" in r.stop_reason
    two = [sp for sp in r.spans if sp.two_sided]
    assert two and all(sp.shape == "S" and sp.kappa_r > 0 and sp.delta_r > 0 for sp in two)
    for sp, sol in zip(r.spans, r.solutions()):            # the families' chosen members are the spans'
        assert sol.q[0] == pytest.approx(sp.q0, rel=1e-12) and sol.shape == sp.shape
        assert sol.curvature[0] == pytest.approx(sp.curvature_start, rel=1e-9)
        assert sol.curvature[-1] == pytest.approx(sp.curvature_end, rel=1e-9)
        assert np.allclose(sol.vertices[[0, -1]], spec.points[[sp.start, sp.end]], atol=1e-12)
    if ends == "natural":                                   # (141) at both ends: paper C end spans
        q0, q1 = r.solutions()[0].q, r.solutions()[-1].q
        assert r.spans[0].shape == r.spans[-1].shape == "C"
        assert abs(3 * q0[0] ** -2.0 - q0[1] ** -2.0) <= 1e-8 * q0[1] ** -2.0
        assert abs(3 * q1[-1] ** -2.0 - q1[-2] ** -2.0) <= 1e-8 * q1[-2] ** -2.0


@pytest.mark.parametrize("name", ["sine24", "wave"])
def test_clamped_rows_that_inflect_are_G2(name):
    from explorer.splines import circle_tangents
    spec = rows()[name]
    ct = circle_tangents(spec.points)
    r = explorer.spline(spec.points, alpha=-1.0, N=int(spec.N[0]), backend=FAST, ends="clamped",
                        start_tangent=float(ct[0]), end_tangent=float(ct[-1]))
    assert r.g2_residual <= 1e-9 and r.max_relative_jump() <= 1e-8, r.stop_reason
    assert r.tangents[0] == ct[0] and r.tangents[-1] == ct[-1]


def test_two_sided_spans_are_named_in_the_table_and_the_text(searched):
    """dlac spline's Parquet rows carry two_sided, kappa_r and delta_r (null for the paper's
    members) and its text table marks the two-sided spans S2."""
    from explorer.cli.commands.spline import format_table
    from explorer.splines.table import spans_table
    spec, phi = searched["gentle S"]
    r = polished(spec, phi)
    t = spans_table([r]).to_pydict()
    two = [sp.two_sided for sp in r.spans]
    assert t["two_sided"] == two and any(two)
    assert [k is not None for k in t["kappa_r"]] == two and [d is not None for d in t["delta_r"]] == two
    assert [k for k, w in zip(t["kappa_r"], two) if w] == [sp.kappa_r for sp in r.spans if sp.two_sided]
    rows = [ln.split() for ln in format_table(r).splitlines() if ln.strip().split()[:1] in ([str(sp.index)] for sp in r.spans)]
    shapes = [row[2] for row in rows if len(row) > 5 and "-" in row[1]]
    assert shapes == ["S2" if w else sp.shape for sp, w in zip(r.spans, two)]


def test_the_two_sided_spline_follows_the_clothoids_at_its_tangents(searched):
    """Independent route: pyclothoids' G1 clothoid of every span at the G2 spline's tangents.  The
    spans' vertices lie within O(1/N) of them (measured N d = 0.020, 0.021), and the clothoid
    spline's curvature jumps at the dLAC's tangents halve with N at the C joints (1/N) and fall at
    the inflecting span's end (N^-0.55 measured: 0.0080, 0.0055, 0.0037 at N = 24, 48, 96)."""
    from dataclasses import replace
    from scipy.spatial import cKDTree
    spec24, phi = searched["sine24"]
    out = []
    for N in (24, 48):
        spec = replace(spec24, N=np.full(spec24.span_count, N))
        r = polished(spec, phi)
        assert r.g2_residual <= 1e-9
        s0, s1 = spec.span_points()
        P, t = spec.points, r.tangents
        cs = [pyclothoids.Clothoid.G1Hermite(P[a, 0], P[a, 1], t[a], P[b, 0], P[b, 1], t[b]) for a, b in zip(s0, s1)]
        d = max(float(np.max(cKDTree(np.array(c.SampleXY(4001)).T).query(sol.vertices)[0]))
                for c, sol in zip(cs, r.solutions()))
        k0 = np.array([c.Parameters[3] for c in cs])
        k1 = k0 + np.array([c.Parameters[4] * c.Parameters[5] for c in cs])
        out.append((d, np.abs(k0[1:] - k1[:-1]), [sp.two_sided for sp in r.spans]))
    (d24, j24, two24), (d48, j48, two48) = out
    assert two24 == two48 and sum(two24) == 1
    assert 24 * d24 < 0.05 and 1.6 < d24 / d48 < 2.4
    inflecting = two24.index(True) + 1                         # the joint at the two-sided span's end
    c = [k for k in range(len(j24)) if k != inflecting - 1 and k != inflecting]
    assert np.all((j24[c] / j48[c] > 1.6) & (j24[c] / j48[c] < 2.4)), (j24, j48)
    assert j48[inflecting - 1] < 0.8 * j24[inflecting - 1]


def test_two_sided_span_members_are_the_batch_two_sided_rows():
    """explorer.pipeline.twosided.span_members at the edge (112) picks against solve_batch's
    two-sided row (two_sided="always") of the same problems, and its curvatures, (141) ratios
    and vertices against span_solution's member, forward and reversed (146)."""
    from explorer.model.problems import Problems
    from explorer.pipeline.solve import solve_batch
    from explorer.pipeline.twosided import span_members, span_solution
    rng = np.random.default_rng(3)
    t0, t1 = rng.uniform(0.1, 0.8, 12), rng.uniform(0.1, 0.8, 12)      # S data in the chord frame
    pb = Problems.of(x0=np.zeros(12), y0=np.zeros(12), theta0=t0, x1=np.ones(12), y1=np.zeros(12), theta1=t1,
                     alpha=-1.0, N=30)
    b = solve_batch(pb, "numpy", two_sided="always")
    r = b.rows
    rows = np.flatnonzero(r["two_sided"] == 1)
    assert len(rows) >= 10
    p = r["problem"][rows]
    m = span_members(np.zeros(len(p)), 0.0 * p, t0[p], 1.0 + 0 * p, 0.0 * p, t1[p], 30, -1.0, r["n"][rows], False)
    assert np.all(m["found"])
    np.testing.assert_allclose(m["kappa_l"], r["kappa"][rows], rtol=1e-9)
    np.testing.assert_allclose(m["delta_l"], r["delta"][rows], rtol=1e-9)
    np.testing.assert_allclose(m["excess"], r["excess"][rows], rtol=1e-9, atol=1e-9)
    checked = 0
    for k in range(6):
        for rev in (False, True):
            a, c = float(rng.uniform(-0.9, 0.9)), float(rng.uniform(-0.9, 0.9))
            n = int(rng.integers(1, 24))
            mm = span_members([0.2], [0.1], [0.35 + a], [1.3], [0.5], [0.35 + c], 24, -1.0, n, [rev])
            if not mm["found"][0]:
                continue
            sol = span_solution(0.2, 0.1, 0.35 + a, 1.3, 0.5, 0.35 + c, 24, -1.0, n, rev)
            assert sol.n == n and sol.two_sided
            np.testing.assert_allclose([sol.curvature[0], sol.curvature[-1]], [mm["c0"][0], mm["c1"][0]], rtol=1e-9)
            np.testing.assert_allclose([(sol.q[1] / sol.q[0]) ** -2.0, (sol.q[-2] / sol.q[-1]) ** -2.0],
                                       [mm["u0"][0], mm["u1"][0]], rtol=1e-9)
            np.testing.assert_allclose(sol.vertices[[0, -1]], [[0.2, 0.1], [1.3, 0.5]], atol=1e-12)
            d = np.diff(sol.vertices, axis=0)
            ang = np.arctan2(d[:, 1], d[:, 0])
            assert abs(np.angle(np.exp(1j * (ang[0] - 0.35 - a)))) < 1e-9
            assert abs(np.angle(np.exp(1j * (ang[-1] - 0.35 - c)))) < 1e-9
            assert np.all(np.sign(sol.curvature[:n]) == np.sign(sol.curvature[0])) and sol.curvature[n] == 0
            assert np.all(np.sign(sol.curvature[n + 1:]) == -np.sign(sol.curvature[0]))
            checked += 1
    assert checked >= 4


def test_bad_end_conditions_are_one_clear_error():
    pts = [[0, 0], [1, 0.3], [2, 0.45], [3, 0.4]]
    with pytest.raises(DLACError, match="ends"):
        explorer.spline(pts, alpha=-1, N=20, ends="bogus")
    with pytest.raises(DLACError, match="ends"):
        explorer.spline(pts, alpha=-1, N=20, ends=("free", "natural", "free"))
    with pytest.raises(DLACError, match="clamped start needs its tangent"):
        explorer.spline(pts, alpha=-1, N=20, ends="clamped", end_tangent=0.0)
    with pytest.raises(DLACError, match="natural end has a free tangent"):
        explorer.spline(pts, alpha=-1, N=20, ends="natural", end_tangent=0.0)
    with pytest.raises(DLACError, match="alpha < 0"):
        explorer.spline(pts, alpha=0.5, N=20, ends="natural")
    with pytest.raises(DLACError, match="closed spline has no ends"):
        explorer.spline(pts, alpha=-1, N=20, closed=True, ends="natural")


def test_scene_key_and_cli_flag(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text('[[spline]]\npoints = [[0, 0], [1, 0.3], [2, 0.45], [3, 0.4]]\nalpha = -1\nN = 20\n'
                     'ends = ["natural", "free"]\n')
    assert load_scene(scene).splines[0].ends == ("natural", "free")
    assert main(["spline", str(scene), "--backend", FAST, "--json"]) == 0
    import json
    d = json.loads(capsys.readouterr().out)[0]
    assert d["ends"] == ["natural", "free"] and d["g2_residual"] <= 1e-9
    assert main(["spline", str(scene), "--backend", FAST, "--ends", "bogus"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ends" in err[0]
    assert main(["spline", str(scene), "--backend", FAST, "--ends", "clamped"]) == 2
    assert "clamped start needs its tangent" in capsys.readouterr().err
    scene.write_text('[[spline]]\npoints = [[0, 0], [1, 0.3], [2, 0.45]]\nalpha = -1\nN = 20\nends = "loose"\n')
    assert main(["spline", str(scene), "--backend", FAST]) == 2
    assert "ends" in capsys.readouterr().err


def test_a_two_sided_span_where_the_papers_family_is_empty():
    """The gentle S clamped at 0.3 / -0.1 rad, N = 25: the polished span 2 has no paper member
    (the hole around the symmetric S, docs/two_sided_s.md), its two-sided member is the span."""
    from explorer.model.problem import G1Problem
    from explorer.pipeline.solve import solve_problems
    spec = rows()["gentle S"]
    r = explorer.spline(spec.points, alpha=-1.0, N=25, start_tangent=0.3, end_tangent=-0.1, backend=FAST)
    assert r.g2_residual <= 1e-9 and r.max_relative_jump() <= 1e-8
    P, t = spec.points, r.tangents
    empty = [sp.index for sp in r.spans if sp.two_sided and solve_problems(
        [G1Problem(P[sp.start, 0], P[sp.start, 1], t[sp.start], P[sp.end, 0], P[sp.end, 1], t[sp.end], alpha=-1.0,
                   N=25)], backend=FAST, two_sided="never")[0].chosen is None]
    assert empty                                                   # no paper member there
    for j in empty:
        fam = r.families()[j]
        assert fam.chosen.two_sided and fam.chosen.vertices[-1] == pytest.approx(P[j + 1], abs=1e-12)
    assert len(r.vertices()) == 6 * 26 + 1


def test_without_a_two_sided_s_dlac_the_search_stands_and_says_why():
    """0 <= alpha <= 1 has no delta* (109) and no two-sided S-dLAC: where the paper's members
    reach no G2 state (the sine row from the circle tangents) the polish keeps the tangents."""
    from explorer.splines import circle_tangents
    from explorer.splines.g2 import stage
    x = np.arange(10.0)
    spec = SplineSpec.make(np.stack([x, 0.8 * np.sin(0.45 * x)], 1), alpha=0.5, N=24)
    phi = circle_tangents(spec.points)
    ph, codes, res, n, note = stage(spec, get_backend(FAST), phi, 1e-9)
    assert codes is None and res > 1e-9 and np.array_equal(ph, phi)
    assert "not reached" in note and "no two-sided S spans at alpha = 0.5" in note


def clothoid_g2_tangents(points, start, tol=1e-13):
    """The clothoid G2 spline through the points (pyclothoids' G1Hermite per span, free ends):
    least-norm Newton (144) on its joints' curvature jumps from `start`, central differences."""
    s0, s1 = np.arange(len(points) - 1), np.arange(1, len(points))

    def F(t):
        cs = [pyclothoids.Clothoid.G1Hermite(*points[a], t[a], *points[b], t[b]) for a, b in zip(s0, s1)]
        k0 = np.array([c.Parameters[3] for c in cs])
        return k0[1:] - (k0 + np.array([c.Parameters[4] * c.Parameters[5] for c in cs]))[:-1]

    t = np.array(start, float)
    for _ in range(30):
        f = F(t)
        if np.linalg.norm(f) < tol:
            break
        J = np.array([(F(t + 1e-7 * e) - F(t - 1e-7 * e)) / 2e-7 for e in np.eye(len(t))]).T
        t = t - J.T @ np.linalg.solve(J @ J.T, f)
    assert np.linalg.norm(F(t)) < 1e-12
    return t


def test_the_wave_converges_to_the_clothoid_G2_spline_like_one_over_N(searched):
    """Independent route: the G2 dLAC spline of the bench wave (three two-sided S spans whose
    inflections lie 0.34 - 0.39 into their spans) against the clothoid G2 spline through the same
    points: the tangents' largest difference halves with N (measured N x it = 0.081, 0.083)."""
    from dataclasses import replace
    spec39, phi = searched["wave"]
    err = []
    for N in (24, 48):
        r = polished(replace(spec39, N=np.full(spec39.span_count, N)), phi)
        assert r.g2_residual <= 1e-9 and sum(sp.two_sided for sp in r.spans) == 3
        if N == 24:
            ref = clothoid_g2_tangents(spec39.points, r.tangents)
        err.append(float(np.max(np.abs(np.angle(np.exp(1j * (r.tangents - ref)))))))
    assert 24 * err[0] < 0.1 and 1.7 < err[0] / err[1] < 2.3, err
