"""dLAC splines (explorer.spline): the search, its quality against Bessel tangents, the limit
to clothoid arcs, the pieces (DP, interpolation, signs of the end curvatures), scenes, the CLI
and bad input."""
from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

import explorer
from explorer import DLACError, InputError
from explorer.cli import main
from explorer.io.scene import parse_scene
from explorer.model.splinespec import SplineSpec, distribute
from explorer.splines import bessel_tangents, circle_tangents, dp, evaluate
from explorer.splines.interp import chebyshev_nodes, linear_matrix, poly_matrix
from explorer.splines.spans import solve_pairs
from kernels import available_backends

# the search solves some thousand G1 problems a spline: on the fastest CPU backend here
FAST = next((b for b in ("opencl:pocl:0", "warp:cpu") if b in available_backends()), "numpy")


def gentle_s():
    t = np.linspace(0, 1, 7)
    return np.stack([6 * t, 0.8 * np.tanh(3 * (t - 0.43))], 1)


def spiral():
    th = np.linspace(0, 1.6 * np.pi, 9)
    r = np.exp(0.25 * th)
    return np.stack([r * np.cos(th), r * np.sin(th)], 1)


def closed_row():
    th = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    return np.stack([2.0 * np.cos(th), 1.2 * np.sin(th) + 0.15 * np.cos(2 * th)], 1)


ROWS = {"gentle S": (gentle_s, False), "spiral": (spiral, False), "closed": (closed_row, True)}


def wrap(x):
    return np.angle(np.exp(1j * np.asarray(x)))


# ---------------------------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("alpha", [-1.0, 2.0])
@pytest.mark.parametrize("closed", [False, True])
def test_points_on_a_circle_give_the_circles_tangents(alpha, closed):
    """Equally spaced points on a circle, one N: at the circle's tangents every span is the
    symmetric C member (q_k constant: excess 0) and the curvatures match (J = 0, the least J);
    the search finds them from tangents off by up to 0.3 rad."""
    th = np.linspace(0.2, 2 * np.pi + 0.2, 8, endpoint=False) if closed else np.linspace(0.2, 2.6, 6)
    pts = np.stack([1.0 + 2.0 * np.cos(th), -0.5 + 2.0 * np.sin(th)], 1)
    true = th + np.pi / 2
    rng = np.random.default_rng(3)
    start = true + rng.uniform(-0.3, 0.3, len(th))
    r = explorer.spline(pts, alpha=alpha, N=21, closed=closed, backend=FAST, initial=start)
    assert np.max(np.abs(wrap(r.tangents - true))) < 1e-5
    assert r.energy < 1e-8
    assert all(s.shape == "C" for s in r.spans)
    assert np.max(np.abs(r.joint_curvature_jumps)) * r.scale < 1e-5


def test_symmetric_row_gives_symmetric_tangents():
    """A row symmetric about the y axis: reflecting and reversing it maps the spline to itself,
    so the tangents satisfy phi_i = -phi_(K - i) (mod 2 pi) - to the search's accuracy (its S
    spans flatten J near the optimum: it stops within about 1e-5 rad of it)."""
    x = np.linspace(-3, 3, 7)
    pts = np.stack([x, 0.3 * x ** 2 - 0.02 * x ** 4], 1)
    r = explorer.spline(pts, alpha=-1.0, N=31, backend=FAST)
    assert np.max(np.abs(wrap(r.tangents + r.tangents[::-1]))) < 1e-4
    assert abs(wrap(r.tangents[3])) < 1e-4           # the middle tangent is horizontal
    assert [s.shape for s in r.spans] == [s.shape for s in r.spans[::-1]]
    ex = np.array([s.excess for s in r.spans])
    assert np.allclose(ex, ex[::-1], rtol=1e-2, atol=1e-6)


def test_fixed_tangents_are_kept():
    pts = gentle_s()
    r = explorer.spline(pts, alpha=-1.0, N=25, start_tangent=0.3, end_tangent=-0.1, backend=FAST)
    assert r.tangents[0] == 0.3 and r.tangents[-1] == -0.1
    free = explorer.spline(pts, alpha=-1.0, N=25, backend=FAST)
    assert free.energy <= r.energy + 1e-12          # fixing tangents cannot lower the optimum


def test_dp_is_the_exact_minimum_of_small_chains():
    rng = np.random.default_rng(1)
    for _ in range(30):
        m = int(rng.integers(1, 4))
        sizes = rng.integers(1, 4, m + 1)
        E = [rng.uniform(0, 1, (sizes[j], sizes[j + 1])) for j in range(m)]
        for e in E:
            e[rng.uniform(size=e.shape) < 0.2] = np.inf
        C0 = [rng.normal(size=(sizes[j], sizes[j + 1])) for j in range(m)]
        C1 = [rng.normal(size=(sizes[j], sizes[j + 1])) for j in range(m)]
        cost, path = dp.chain(E, C0, C1, 3.0)
        brute = min(dp.chain_cost(E, C0, C1, 3.0, q) for q in itertools.product(*[range(s) for s in sizes]))
        if math.isinf(brute):
            assert math.isinf(cost)
        else:
            assert cost == pytest.approx(brute, rel=1e-12, abs=1e-12)
            assert dp.chain_cost(E, C0, C1, 3.0, path) == pytest.approx(cost, rel=1e-12, abs=1e-12)


def test_interpolation_matrices():
    nodes = chebyshev_nodes(7)
    x = np.linspace(-1, 1, 33)
    L = poly_matrix(nodes, x)
    for deg in range(7):                             # exact for polynomials of degree < 7
        assert np.allclose(L @ nodes ** deg, x ** deg, atol=1e-13)
    assert np.allclose(poly_matrix(nodes, nodes), np.eye(7))
    Ll = linear_matrix(nodes, x)
    assert np.allclose(Ll.sum(1), 1.0) and np.allclose(Ll @ (2 * nodes + 1), 2 * x + 1)


def test_end_curvatures_match_the_solutions():
    """The joints' curvatures come from the rows (q_0, q_N by (78) / beta, signed by the frame's
    mirror); they agree with Solution.curvature[0] and [-1] of the same members, C and S,
    mirrored or not."""
    pts = np.array([[0.0, 0.0], [1.0, 0.3], [2.0, -0.2], [3.1, 0.4]])
    angles = [np.array([0.9, -0.6]), np.array([-0.9, 0.7]), np.array([0.4, 0.3]), np.array([-0.5, -0.2])]
    s0, s1 = np.arange(3), np.arange(1, 4)
    A = [angles[j % 4] for j in range(3)]
    B = [angles[(j + 1) % 4][::-1] for j in range(3)]
    pairs = solve_pairs(pts, s0, s1, np.full(3, 25), -2.0 / 3.0, A, B, FAST)
    shapes = set()
    for j in range(3):
        for a, b in itertools.product(range(2), range(2)):
            if not np.isfinite(pairs.excess[j][a, b]):
                continue
            # the spline solves the paper's members only (solve_batch two_sided="never")
            fam = explorer.solve_problems([explorer.G1Problem(*pts[j], A[j][a], *pts[j + 1], B[j][b], -2.0 / 3.0, 25)],
                                          two_sided="never")[0]
            sol = fam.chosen
            shapes.add((sol.shape, fam.frame.mirror))
            assert pairs.c0[j][a, b] == pytest.approx(sol.curvature[0], rel=1e-9)
            assert pairs.c1[j][a, b] == pytest.approx(sol.curvature[-1], rel=1e-9)
            assert pairs.excess[j][a, b] == pytest.approx(sol.energy - 2 * 25, rel=1e-9, abs=1e-12)
    assert {s for s, _ in shapes} == {"C", "S"} and {m for _, m in shapes} == {True, False}


# ---------------------------------------------------------------------------------------------
# quality
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("row", sorted(ROWS))
def test_quality_against_bessel_tangents(row):
    """Against the G1 spline with Bessel's tangents on the same points: lower total energy and
    smaller joint curvature jumps; with the default (large) w the largest jump is within 1e-2
    of the mean |curvature|."""
    make, closed = ROWS[row]
    pts = make()
    spec = SplineSpec.make(pts, alpha=-1.0, N=39, closed=closed)
    assert spec.weight >= 1e4
    r = explorer.splines.solve(spec, FAST)
    base = evaluate(spec, bessel_tangents(pts, closed), FAST)
    assert r.energy < base.energy
    defect = sum(sp.excess for sp in r.spans if sp.two_sided)   # (110)'s 4/delta* a two-sided span, docs/spline.md (151)
    assert r.fairing - defect < base.fairing
    assert np.max(np.abs(r.joint_curvature_jumps)) < np.max(np.abs(base.joint_curvature_jumps))
    assert r.max_relative_jump() <= 1e-2
    assert r.problems_solved > 0 and r.converged


def test_spans_approach_clothoid_arcs():
    """alpha = -1, N growing: each span (C-shaped) approaches the clothoid G1Hermite of the same
    data (pyclothoids, Bertolazzi-Frego); the largest Hausdorff distance falls like 1/N."""
    Clothoid = pytest.importorskip("pyclothoids").Clothoid
    from explorer.theory.limits import fit_rate, hausdorff
    pts = closed_row()
    Ns, dist = [9, 19, 39], []
    for N in Ns:
        r = explorer.spline(pts, alpha=-1.0, N=N, closed=True, backend=FAST)
        worst = 0.0
        for sp, sol in zip(r.spans, r.solutions()):
            assert sp.shape == "C"
            P0, P1 = pts[sp.start], pts[sp.end]
            c = Clothoid.G1Hermite(P0[0], P0[1], r.tangents[sp.start], P1[0], P1[1], r.tangents[sp.end])
            s = np.linspace(0.0, c.length, 1501)
            ref = np.array([[c.X(t), c.Y(t)] for t in s])
            worst = max(worst, hausdorff(sol.vertices, ref) / np.hypot(*(P1 - P0)))
        dist.append(worst)
    assert dist[0] > dist[1] > dist[2]
    assert 0.85 < fit_rate(np.array(Ns), np.array(dist)) < 1.15


# ---------------------------------------------------------------------------------------------
# model, scenes, API
# ---------------------------------------------------------------------------------------------

def test_estimates():
    th = np.linspace(0.1, 1.9, 5)
    pts = np.stack([np.cos(th), np.sin(th)], 1)
    assert np.allclose(wrap(circle_tangents(pts) - (th + np.pi / 2)), 0, atol=1e-12)
    assert np.allclose(wrap(bessel_tangents(pts)[1:-1] - (th[1:-1] + np.pi / 2)), 0, atol=1e-12)
    line = np.stack([np.arange(4.0), 2 * np.arange(4.0)], 1)
    assert np.allclose(circle_tangents(line), math.atan2(2, 1))
    assert np.allclose(bessel_tangents(line), math.atan2(2, 1))


def test_N_total_distribution():
    ell = np.array([1.0, 2.0, 3.0, 0.5])
    N = distribute(100, ell)
    assert N.sum() == 100 and np.all(N >= 2)
    assert list(np.argsort(N)) == list(np.argsort(ell))
    spec = SplineSpec.make([[0, 0], [1, 0], [3, 1]], alpha=-1, N_total=60)
    assert spec.N.sum() == 60


def test_scene_spline_tables():
    doc = {"angles": "degrees", "spline": [
        {"name": "a", "points": [[0, 0], [1, 1], [2, 0], [3, 1]], "alpha": "-2/3", "N": [20, 21, 22],
         "start_tangent": 90, "fixed": {"2": -45}, "weight": 100},
        {"points": [[0, 0], [2, 0], [1, 2]], "alpha": -1, "N_total": 60, "closed": True}]}
    sc = parse_scene(doc, "t.toml")
    a, b = sc.splines
    assert a.name == "a" and a.alpha == pytest.approx(-2 / 3) and list(a.N) == [20, 21, 22]
    assert a.fixed == {0: pytest.approx(math.pi / 2), 2: pytest.approx(-math.pi / 4)} and a.weight == 100
    assert b.closed and b.span_count == 3 and b.N.sum() == 60 and b.weight >= 1e4
    assert len(sc.problems) == 0


@pytest.mark.parametrize("spline, message", [
    ({"points": [[0, 0]], "alpha": -1, "N": 9}, "at least 2 points"),
    ({"points": [[0, 0], [1, 0], [2, 1]], "alpha": -1, "N": 9, "closed": True, "fixed": {"5": 0}},
     "the spline has points 0..2"),
    ({"points": [[0, 0], [1, 0], [1, 0], [2, 1]], "alpha": -1, "N": 9}, "span 1 (point 1 -> point 2): the points coincide"),
    ({"points": [[0, 0], [1, 0], [1, 1], [0, 0]], "alpha": -1, "N": 9, "closed": True}, "do not repeat the first point"),
    ({"points": [[0, 0], [1, 0]], "alpha": -1, "N": 9}, "needs a fixed tangent"),
    ({"points": [[0, 0], [1, 0], [2, 1]], "alpha": -1}, "exactly one of 'N'"),
    ({"points": [[0, 0], [1, 0], [2, 1]], "alpha": -1, "N": [9]}, "lists 1 values for 2 spans"),
    ({"points": [[0, 0], [1, 0], [2, 1]], "alpha": 1, "N": 9}, "alpha = 1"),
    ({"points": [[0, 0], [1, 0], [2, 1]], "alpha": -1, "N": 9, "tension": 3}, "unknown key 'tension'"),
    ({"points": [[0, 0], [1, 0], [2, 1]], "alpha": -1, "N": 9, "start_tangent": 0, "fixed": {"0": 1}},
     "both give the tangent at point 0"),
])
def test_bad_splines(spline, message):
    with pytest.raises(InputError, match="spline 1") as e:
        parse_scene({"spline": [spline]}, "t.toml")
    assert message in str(e.value)


def test_no_feasible_span_names_the_span():
    """Span 1's fixed tangents are S data with theta0 = theta1: (82) gives kappa = 0 for every
    n != N/2, and N = 2 has only n = 1 = N/2.  With free tangents: a zigzag at N = 2 keeps every
    candidate pair of span 0 S-shaped (and (86) needs N >= 55)."""
    with pytest.raises(DLACError, match=r"span 1 \(point 1 -> point 2\): no feasible S-shaped dLAC"):
        explorer.spline([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], alpha=-1.0, N=2, fixed={0: -0.3, 1: 0.3, 2: 0.3},
                        backend=FAST)
    zigzag = dict(alpha=-1.0, N=2, start_tangent=0.0, end_tangent=0.0, backend=FAST, window=0.05)
    with pytest.raises(DLACError, match=r"span 0 \(point 0 -> point 1\): no feasible dLAC at any candidate"):
        explorer.spline([[0.0, 0.0], [1.0, 0.4], [2.0, -0.4], [3.0, 0.4]], search="grid", **zigzag)
    # the default's last chance (docs/spline.md (176)) makes every span two-sided (n = 1): a G2 spline
    r = explorer.spline([[0.0, 0.0], [1.0, 0.4], [2.0, -0.4], [3.0, 0.4]], **zigzag)
    assert all(sp.two_sided for sp in r.spans) and r.max_relative_jump() <= 1e-12


def test_api_results_and_bench_case():
    spec, opts = explorer.splines.bench_case()
    assert spec.span_count == 10 and opts.M == 64 and set(spec.N) == {39}
    r = explorer.spline(closed_row(), alpha=-0.5, N=15, closed=True, backend=FAST)
    fams = r.families()
    assert len(fams) == r.spec.span_count == len(r.spans)
    for sp, fam in zip(r.spans, fams):
        sol = fam.chosen
        assert sol.shape == sp.shape and sol.energy == pytest.approx(sp.energy, rel=1e-12)
        assert sol.curvature[0] == pytest.approx(sp.curvature_start, rel=1e-9)
    V = r.vertices()
    assert np.allclose(V[0], V[-1], atol=1e-9)          # closed: back to the first point
    d = r.to_dict()
    assert set(d) >= {"points", "closed", "alpha", "tangents", "spans", "energy", "joint_curvature_jumps",
                      "problems_solved"}
    assert len(d["tangents"]) == 8 and len(d["joint_curvature_jumps"]) == 8
    with pytest.raises(DLACError, match="unexpected keyword"):
        explorer.spline(closed_row(), alpha=-1, N=9, closed=True, tension=1)
    with pytest.raises(InputError):
        explorer.spline(closed_row(), alpha=-1, N=9, closed=True, samples=1)


# ---------------------------------------------------------------------------------------------
# the CLI
# ---------------------------------------------------------------------------------------------

SCENE = """
title = "splines"
angles = "degrees"
[[spline]]
name = "arc"
points = [[0, 0], [1, 0.5], [2, 0.6], [3, 0.3]]
alpha = -1
N = 15
[[spline]]
name = "loop"
points = [[0, 0], [2, 0], [2, 2], [0, 2]]
alpha = -0.5
N_total = 48
closed = true
"""


def test_cli_spline(tmp_path, capsys):
    pq = pytest.importorskip("pyarrow.parquet")
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out, exp, csv = tmp_path / "s.parquet", tmp_path / "s.json", tmp_path / "s.csv"
    assert main(["spline", str(scene), "--backend", FAST, "--json", "-o", str(out), "--export", str(exp)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [d["name"] for d in data] == ["arc", "loop"]
    for d in data:
        assert len(d["tangents"]) == len(d["points"])
        assert len(d["spans"]) == len(d["points"]) - (0 if d["closed"] else 1)
        assert {"shape", "N", "energy", "vertices"} <= set(d["spans"][0])
        assert d["problems_solved"] > 0 and len(d["joint_curvature_jumps"]) == len(d["joints"])
    t = pq.read_table(out)
    assert t.num_rows == 3 + 4 and t.schema.metadata[b"dlac.table"] == b"splines"
    assert json.loads(exp.read_text())["splines"][1]["closed"] is True
    assert main(["spline", str(scene), "--backend", FAST, "--export", str(csv), "--baseline"]) == 0
    text = capsys.readouterr().out
    assert "arc: 4 points, 3 spans" in text and "Bessel tangents" in text
    lines = csv.read_text().splitlines()
    assert lines[0] == "spline,name,span,vertex,x,y,curvature" and len(lines) == 1 + 3 * 17 + 4 * 14


@pytest.mark.parametrize("body, message", [
    ("[[spline]]\npoints = [[0, 0]]\nalpha = -1\nN = 9\n", "at least 2 points"),
    ("[[spline]]\npoints = [[0, 0], [1, 0], [1, 0]]\nalpha = -1\nN = 9\n", "span 1 (point 1 -> point 2)"),
    ("[[problem]]\nalpha = -1\nN = 9\ntheta0 = 30\ntheta1 = -30\n", "holds no [[spline]]"),
])
def test_cli_spline_errors(tmp_path, capsys, body, message):
    scene = tmp_path / "bad.toml"
    scene.write_text(body)
    assert main(["spline", str(scene), "--backend", FAST]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dlac: error: ") and message in err and len(err.strip().splitlines()) == 1
    assert main(["spline", str(scene), "-o", str(tmp_path / "x.txt")]) == 2
    assert "must end with .parquet or .json or .csv" in capsys.readouterr().err


def test_cli_spline_render(tmp_path):
    from render_support import load_png
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "s.png"
    assert main(["spline", str(scene), "--backend", FAST, "--render", str(out), "--size", "640x700"]) == 0
    img = load_png(out)
    assert img.shape == (700, 640, 3) and img.std() > 10
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.png", "s.toml"]


def test_an_open_rows_level_without_a_feasible_chain_shrinks_its_window():
    """alpha = 2 on a sine row (7 points, N = 24): a level of the grid search whose DP finds no
    chain of feasible spans shrinks its window and goes on (before, the open row's empty cut was
    indexed as a closed spline's: IndexError); the default's state is at or below it, G2."""
    x = np.arange(7.0)
    pts = np.stack([x, 0.6 * np.sin(0.9 * x)], 1)
    g = explorer.spline(pts, alpha=2.0, N=24, backend=FAST, search="grid")
    assert any(not np.isfinite(lv.model_cost) for lv in g.levels)
    assert g.max_relative_jump() <= 1e-8
    a = explorer.spline(pts, alpha=2.0, N=24, backend=FAST)
    assert a.energy <= g.energy * (1 + 1e-12) and a.max_relative_jump() <= 1e-8
