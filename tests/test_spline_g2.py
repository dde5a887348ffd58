"""G2 splines (explorer.splines.g2) and their end conditions (free / clamped / natural).

The polish drives the joints' curvature jumps (140) and the natural ends' (142)/(143) to zero;
with clamped or natural ends a clothoid sampled at 7 points is reproduced like 1/N; where a
span's branch ends before the joints match (the sine row through an inflection at a point) the
search's tangents stand and the result says so; bad end conditions are one clear error."""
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
from kernels import available_backends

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
    g2 = explorer.splines.solve(spec, FAST)
    assert plain.max_relative_jump() > 1e-6
    assert g2.max_relative_jump() <= 1e-9 and "G2 polish: |F|" in g2.stop_reason
    assert g2.joint_term <= 1e-12 * g2.energy
    assert g2.energy <= plain.energy * 1.01                     # the least-norm steps (144) move little
    assert np.max(np.abs(np.angle(np.exp(1j * (g2.tangents - plain.tangents))))) < 1e-3
    for sp, sol in zip(g2.spans, g2.solutions()):           # the families' chosen members are the spans'
        assert sol.q[0] == pytest.approx(sp.q0, rel=1e-12) and sol.shape == sp.shape


def test_where_the_polish_cannot_reach_G2_the_search_stands():
    x = np.arange(10.0)
    spec = SplineSpec.make(np.stack([x, 0.8 * np.sin(0.45 * x)], 1), alpha=-1.0, N=24, name="sine")
    plain = explorer.splines.solve(spec, FAST, SearchOptions(g2=False))
    r = explorer.splines.solve(spec, FAST)
    assert "not reached" in r.stop_reason and r.g2_residual > 1e-9
    np.testing.assert_array_equal(r.tangents, plain.tangents)
    assert r.energy == plain.energy


def test_random_starts_reach_G2_on_the_gentle_S_at_a_higher_energy():
    spec = next(sp for sp in load_scene(SCENE).splines if sp.name == "gentle S")
    plain = explorer.splines.solve(spec, FAST)
    assert "not reached" in plain.stop_reason
    r = explorer.splines.solve(spec, FAST, SearchOptions(g2_scatter=12))
    assert "G2 polish: |F|" in r.stop_reason and r.max_relative_jump() <= 1e-9
    assert r.energy > plain.energy                      # G2 costs energy here (measured 0.954 against 0.2408)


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
