"""The curve API (explorer.Curve): a dLAC member as DLACCurve (piecewise linear in arc length,
curvature of Remark 5.1 per segment) and the smooth LAC (SmoothLAC) with the same interface,
evaluated exactly; to_svg / to_dxf read back."""
from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import explorer
from explorer import DLACCurve, DLACError, InputError, OutputError

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def fig11():
    return explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(15), alpha=-2 / 3, N=39)


@pytest.fixture(scope="module")
def c_family():
    return explorer.solve(-1, 2, math.radians(100), 1, 3, math.radians(20), alpha=0.5, N=14)


def members(fam):
    return [(i, s, s.curve()) for i, s in enumerate(fam.solutions)]


def test_every_member_is_a_curve_through_its_vertices(fig11, c_family):
    for fam in (fig11, c_family):
        for _, s, c in members(fam):
            assert isinstance(c, explorer.Curve) and isinstance(c, DLACCurve)
            assert c.N == fam.problem.N and c.vertices.shape == (fam.problem.N + 2, 2)
            assert np.array_equal(c.vertices, s.vertices)
            assert c.length == pytest.approx(float(np.sum(s.q)), rel=1e-13)
            assert np.array_equal(c.point(c.knots[:-1]), s.vertices[:-1])        # vertices exactly
            assert np.array_equal(c.point(c.length), s.vertices[-1])
            pb = fam.problem
            assert c.start == pytest.approx([pb.x0, pb.y0], abs=1e-12)
            assert c.end == pytest.approx([pb.x1, pb.y1], abs=1e-12)


def test_point_is_linear_between_vertices(fig11):
    c = fig11.chosen.curve()
    rng = np.random.default_rng(3)
    k = rng.integers(0, c.N + 1, 200)
    t = rng.random(200)
    s = c.knots[k] + t * c.segment_lengths[k]
    expect = c.vertices[k] + t[:, None] * (c.vertices[k + 1] - c.vertices[k])
    assert np.allclose(c.point(s), expect, rtol=0, atol=1e-14)
    assert c.point(s.reshape(20, 10)).shape == (20, 10, 2)
    assert np.array_equal(c.segment(s), k)


def test_tangent_angle_and_curvature_follow_the_segment_convention(fig11, c_family):
    for fam in (fig11, c_family):
        for _, s, c in members(fam):
            d = np.diff(s.vertices, axis=0)
            unit = d / np.hypot(d[:, 0], d[:, 1])[:, None]
            mid = c.knots[:-1] + 0.5 * c.segment_lengths
            assert np.allclose(c.tangent(mid), unit, atol=1e-14)
            assert np.allclose(c.tangent(c.knots[:-1]), unit, atol=1e-14)     # a vertex: the segment it starts
            assert np.allclose(c.tangent(c.length), unit[-1], atol=1e-14)
            assert np.allclose(np.stack([np.cos(c.angle(mid)), np.sin(c.angle(mid))], -1), unit, atol=1e-13)
            assert np.array_equal(c.curvature(mid), s.curvature)             # Remark 5.1, Solution's values
            assert c.angle(0.0) == pytest.approx(fam.problem.theta0, abs=1e-12)
            assert math.remainder(c.angle(c.length) - fam.problem.theta1, 2 * math.pi) == pytest.approx(0, abs=1e-12)
            assert np.all(np.diff(c.angle(c.knots[:-1])) == pytest.approx(s.turning, abs=1e-12))


def test_remark51_curvature_from_the_vertices_alone(fig11, c_family):
    """Built from vertices only, the curvature (2/q_k) tan(kappa_k/2), kappa_k the mean turning
    at the segment's ends, is the Solution's: kappa of (71)/(82), 0 on the inflection edge."""
    for fam in (fig11, c_family):
        for _, s, _ in members(fam):
            raw = DLACCurve(s.vertices)
            assert np.allclose(raw.segment_curvature, s.curvature, rtol=1e-9, atol=1e-9)
            if s.shape == "S":
                assert abs(raw.segment_curvature[s.n]) < 1e-9 * np.abs(s.curvature).max()
                assert np.all(np.sign(raw.segment_curvature[:s.n]) == np.sign(s.turning[0]))
            expect = np.full(len(s.q), math.tan(s.kappa / 2))           # |curvature| q_k / 2 = tan(kappa/2)
            if s.shape == "S":
                expect[s.n] = 0.0
            assert np.allclose(np.abs(raw.segment_curvature) * s.q / 2, expect, rtol=1e-9, atol=1e-12)


def test_sample_is_equally_spaced_in_arc_length(fig11):
    c = fig11.chosen.curve()
    smp = c.sample(101)
    assert isinstance(smp, explorer.Samples)
    assert smp.s[0] == 0 and smp.s[-1] == c.length and np.allclose(np.diff(smp.s), c.length / 100)
    assert np.array_equal(smp.points, c.point(smp.s)) and smp.points.shape == (101, 2)
    assert np.array_equal(smp.curvature, c.curvature(smp.s))
    with pytest.raises(DLACError):
        c.sample(1)


@pytest.mark.parametrize("bad", [-1e-6, 1.5, float("nan")])
def test_arc_length_outside_the_curve_is_an_error(fig11, bad):
    c = fig11.chosen.curve()
    with pytest.raises(InputError):
        c.point(bad * c.length if math.isfinite(bad) else bad)
    assert np.array_equal(c.point(c.length * (1 + 1e-14)), c.vertices[-1])     # rounding at the end: clamped


def test_bad_vertices():
    with pytest.raises(InputError):
        DLACCurve([[0, 0], [0, 0], [1, 0]])
    with pytest.raises(InputError):
        DLACCurve([[0, 0, 0]])


PROBLEMS = [  # (x0, y0, theta0, x1, y1, theta1, alpha)
    (0, 0, math.radians(60), 1, 0, math.radians(-30), -0.5),       # C
    (1, 2, math.radians(100), 3, 1, math.radians(40), -1.0),       # C, rotated
    (0, 0, math.radians(40), 1, 0, math.radians(20), -1.0),        # S, clothoid slope
    (0, 0, math.radians(-60), 2, 1, math.radians(-10), 2.0),       # S, mirrored frame, alpha > 1
]


@pytest.mark.parametrize("data", PROBLEMS)
def test_smooth_lac_has_the_same_interface_evaluated_exactly(data):
    x0, y0, t0, x1, y1, t1, alpha = data
    lacs = explorer.solve_lac(*data)
    assert lacs
    for c in lacs:
        assert isinstance(c, explorer.Curve) and isinstance(c, explorer.SmoothLAC)
        L = c.length
        assert c.start == pytest.approx([x0, y0], abs=1e-13) and c.end == pytest.approx([x1, y1], abs=1e-12)
        assert c.angle(0.0) == pytest.approx(t0, abs=1e-12)
        assert math.remainder(c.angle(L) - t1, 2 * math.pi) == pytest.approx(0, abs=1e-12)
        s = np.linspace(0.03, 0.97, 9) * L
        h = 1e-5 * L
        dp = (c.point(s + h) - c.point(s - h)) / (2 * h)                     # d gamma/ds = tangent
        assert np.allclose(dp, c.tangent(s), atol=1e-8)
        assert np.allclose(np.hypot(*c.tangent(s).T), 1.0, atol=1e-15)
        da = (c.angle(s + h) - c.angle(s - h)) / (2 * h)                     # d angle/ds = curvature
        assert np.allclose(da, c.curvature(s), rtol=1e-5, atol=1e-8)
        smp = c.sample(7)
        assert np.allclose(smp.points, c.point(smp.s), atol=1e-14)
        assert np.allclose(smp.curvature, c.curvature(smp.s), rtol=1e-14, atol=0)
        e0, e1 = c.end_curvatures
        assert c.curvature(0.0) == pytest.approx(e0, rel=1e-12)
        assert c.curvature(L) == pytest.approx(e1, rel=1e-12)
        # the arc length really is arc length: a fine polyline through point(s) has length L
        fine = c.point(np.linspace(0, L, 20001))
        assert float(np.sum(np.hypot(*np.diff(fine, axis=0).T))) == pytest.approx(L, rel=1e-7)


def test_dlac_converges_to_the_smooth_lac_as_a_curve():
    """The same interface lets one compare: the C-shaped dLAC of N segments approaches the
    smooth LAC of the same data in length and in position at equal arc-length fractions."""
    data = (0, 0, math.radians(60), 1, 0, math.radians(-30))
    lac = explorer.solve_lac(*data, alpha=-0.5)[0]
    errs = []
    for N in (40, 80, 160):
        c = explorer.solve(*data, alpha=-0.5, N=N).chosen.curve()
        t = np.linspace(0, 1, 51)
        errs.append(float(np.max(np.hypot(*(c.point(t * c.length) - lac.point(t * lac.length)).T))))
        assert c.length == pytest.approx(lac.length, rel=5.0 / N)
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.02


def _svg_points(root, layer):
    g = [e for e in root.iter(f"{SVG}g") if e.get("id") == layer][0]
    return [np.array([[float(v) for v in p.split(",")] for p in pl.get("points").split()])
            for pl in g.iter(f"{SVG}polyline")]


def test_curve_to_svg_and_dxf_read_back(fig11, tmp_path):
    import ezdxf
    c = fig11.chosen.curve()
    text = c.to_svg(tmp_path / "c.svg")
    assert (tmp_path / "c.svg").read_text() == text
    (pts,) = _svg_points(ET.fromstring(text), "curve")
    assert np.abs(pts - c.vertices).max() <= 1e-12
    data = c.to_dxf(tmp_path / "c.dxf")
    assert (tmp_path / "c.dxf").read_bytes() == data
    doc = ezdxf.read(io.StringIO(data.decode()))
    (pl,) = doc.modelspace().query("LWPOLYLINE")
    assert pl.dxf.layer == "curve" and np.abs(np.array(pl.get_points("xy")) - c.vertices).max() <= 1e-12
    lac = explorer.solve_lac(0, 0, math.radians(60), 1, 0, math.radians(15), -2 / 3, shape="S")[0]
    (pts,) = _svg_points(ET.fromstring(lac.to_svg()), "curve")
    assert np.abs(pts - lac.sample(len(pts)).points).max() <= 1e-12
    with pytest.raises(OutputError):
        c.to_svg(tmp_path / "no" / "c.svg")


def test_help_explains_every_field_with_equation_numbers():
    import dataclasses
    for cls in (explorer.Solution, explorer.Family, explorer.Rejected, explorer.SmoothLAC):
        doc = cls.__doc__
        for f in dataclasses.fields(cls):
            assert f"\n    {f.name} :" in doc or f" {f.name}," in doc or f"{f.name} :" in doc, (cls.__name__, f.name)
    doc = explorer.Solution.__doc__
    for eq in ("(78)", "(79)", "(80)", "(72)", "(82)", "(89)", "(87)", "(92)", "(91)", "Remark 5.1"):
        assert eq in doc, eq
    for obj in (explorer.Curve, explorer.DLACCurve, explorer.Curve.point, explorer.Curve.curvature,
                explorer.Curve.sample, explorer.Curve.to_svg, explorer.Curve.to_dxf, explorer.solve_lac):
        assert obj.__doc__ and len(obj.__doc__) > 20
