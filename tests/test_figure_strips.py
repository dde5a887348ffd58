"""Canvas.strips (the live viewer's thin family members): one triangle strip a polyline,
shaded as the line shader shades a segment."""
import math
from dataclasses import replace

import numpy as np
import pytest

from explorer.figure.canvas import CURVES, Canvas
from explorer.figure.renderer import MARGIN, MITRE_LIMIT, Renderer, expand_strips


def _rows(polys, width=1.04, color=(0.2, 0.3, 0.6, 1.0)):
    cv = Canvas(400, 300)
    pts = np.concatenate(polys)
    cv.strips(pts, [len(p) for p in polys], width, np.tile(color, (len(polys), 1)))
    return cv, np.concatenate([r for _, r in cv.layer(CURVES).strips])


def test_two_vertices_a_point_and_joins_of_no_area():
    a = np.array([[10.0, 10.0], [50.0, 10.0], [90.0, 10.0]])
    b = np.array([[10.0, 60.0], [60.0, 90.0]])
    _, rows = _rows([a, b])
    v = expand_strips(rows)
    assert v.shape == (2 * 5 + 2, 8)
    e = max(0.52, 0.5) + MARGIN
    assert np.allclose(v[:6, 1], [10 + e, 10 - e] * 3) and np.allclose(v[:6, 0], [10, 10, 50, 50, 90, 90])
    assert np.allclose(v[:6, 2], [e, -e] * 3)
    assert np.array_equal(v[6], v[5]) and np.array_equal(v[7], v[8])          # the join: repeated vertices
    d = b[1] - b[0]
    nrm = np.array([-d[1], d[0]]) / np.hypot(*d)
    assert np.allclose(v[8, :2], b[0] + e * nrm) and np.allclose(v[9, :2], b[0] - e * nrm)


def test_the_mitre_bisects_the_turn_and_is_limited():
    turn = np.array([[0.0, 0.0], [40.0, 0.0], [40.0 + 40 * math.cos(0.6), 40 * math.sin(0.6)]])
    _, rows = _rows([turn])
    v = expand_strips(rows)
    e = 0.52 + MARGIN
    o = v[2, :2] - turn[1]
    assert math.isclose(np.hypot(*o), e / math.cos(0.3), rel_tol=1e-12)
    assert math.isclose(math.atan2(o[1], o[0]), math.pi / 2 + 0.3, rel_tol=1e-12)
    back = np.array([[0.0, 0.0], [40.0, 0.0], [0.0, 1.0]])                      # turning almost back
    v = expand_strips(_rows([back])[1])
    assert np.hypot(*(v[2, :2] - back[1])) <= MITRE_LIMIT * e * (1 + 1e-12)


def test_bad_counts_are_refused():
    cv = Canvas(10, 10)
    with pytest.raises(ValueError):
        cv.strips(np.zeros((3, 2)), [1, 2], 1.0, (0, 0, 0))
    with pytest.raises(ValueError):
        cv.strips(np.zeros((3, 2)), [2, 2], 1.0, (0, 0, 0))


@pytest.mark.parametrize("angle", [0.0, 0.35, 1.2])
def test_a_strip_shades_its_pixels_as_the_segment_does(gl, angle):
    """Away from its ends, a straight strip's pixels are those of the same segment drawn by the
    line shader (both the coverage of the distance to the line)."""
    from explorer.figure.raster import Target
    a = np.array([60.0, 150.0])
    u = np.array([math.cos(angle), math.sin(angle)])
    pts = np.array([a - 100 * u, a + 40 * u, a + 160 * u])            # two collinear segments: a join inside
    images = []
    for kind in ("strips", "segments"):
        cv = Canvas(400, 300)
        if kind == "strips":
            cv.strips(pts + [150, 0], [3], 1.04, [(0.1, 0.2, 0.7, 1.0)])
        else:
            cv.segments((pts + [150, 0])[:1], (pts + [150, 0])[2:], 1.04, (0.1, 0.2, 0.7, 1.0))
        r, t = Renderer(gl), Target(gl, 400, 300, samples=0)
        try:
            r.draw(cv, t.msaa)
            images.append(t.read().astype(int))
        finally:
            t.release()
            r.release()
    strip, seg = images
    yy, xx = np.mgrid[0:300, 0:400] + 0.5
    p0, p1 = pts[0] + [150, 0], pts[2] + [150, 0]
    along = (xx - p0[0]) * u[0] + (yy - p0[1]) * u[1]
    inner = (along > 4) & (along < np.hypot(*(p1 - p0)) - 4)          # off the ends
    assert (strip[inner] != 255).any()                                  # the line is there
    assert np.abs(strip[inner] - seg[inner]).max() <= 2


def test_the_live_viewer_draws_its_members_as_strips():
    from explorer.figure.figure import build_figure
    from explorer.model.problem import G1Problem
    from explorer.viewer.state import ViewerState
    st = ViewerState([G1Problem(0, 0, math.radians(60), 1, 0, math.radians(20), -2 / 3, 120)], "numpy")
    cv, _ = build_figure("t", [st.family], st.options(), (1000, 640))
    strips = cv.layer(CURVES).strips
    assert len(strips) == 1
    rows = strips[0][1]
    members = int(rows[:, 7].sum())
    assert members == len([s for s in st.family.solutions if s.status == "ok"]) - 1   # the chosen one drawn bold
    plain, _ = build_figure("t", [st.family], replace(st.options(), simplify=0.0), (1000, 640))
    assert plain.layer(CURVES).strips == []                             # renders (no simplify): segments
