"""Offscreen renders on EGL: golden images, determinism, Fig. 11's colours where expected,
and the geometry drawn (framing, comb, log-curvature graph, parameter and design maps)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from explorer.figure import FigureOptions, figure_for_scene, render_canvas
from explorer.figure import palette as P
from render_support import ROOT, color_mask, solved

GOLDEN_SCENES = ("figure11", "figure8")      # their [render] tables name the sizes and variants


def render(name, size, map_=False, comb=False, ctx=None, **kw):
    scene, fams = solved(name)
    canvas, info = figure_for_scene(scene, fams, FigureOptions(map=map_, comb=comb, **kw), size)
    return render_canvas(canvas, ctx), canvas, info


@pytest.mark.parametrize("scene", GOLDEN_SCENES)
def test_golden(scene, gl, dlac_golden):
    """Every render variant of the scene against tests/golden/<scene>[.variant].png and its
    numbers against <scene>.json, through the project's pytest plugin (explorer.regress)."""
    result = dlac_golden.check_scene(ROOT / "scenes" / f"{scene}.toml", ctx=gl)
    assert [v.id for v in result.variants][0] == scene


def test_render_is_deterministic(gl):
    """Two renders, in two contexts, give the same pixels (llvmpipe is deterministic)."""
    from explorer.figure.gl import create_context
    a, _, _ = render("figure11", (640, 400), True, True, gl)
    other = create_context()
    try:
        b, _, _ = render("figure11", (640, 400), True, True, other)
        assert other.error == "GL_NO_ERROR"
    finally:
        other.release()
    assert np.array_equal(a, b)


def test_chosen_curve_colours_in_order(gl):
    """Fig. 11: on the chosen S-curve, green (negative turning) runs left of the red inflection
    edge, blue (positive) right of it; all three appear in every panel."""
    img, canvas, info = render("figure11", (1200, 750), ctx=gl)
    for k, panel in info.curves.items():
        r = panel.rect
        sub = img[int(r.y):int(r.bottom), int(r.x):int(r.right)]
        xs = {}
        for name, col in (("green", P.NEGATIVE), ("red", P.INFLECTION), ("blue", P.POSITIVE)):
            m = color_mask(sub, col, 30)
            assert m.sum() > 15, f"panel {k}: no {name} pixels"
            xs[name] = np.nonzero(m)[1].mean()
        assert xs["green"] < xs["red"] < xs["blue"], xs


def test_not_blank_and_framed(gl):
    img, canvas, info = render("figure8", (800, 500), ctx=gl)
    assert img.std() > 10 and len(np.unique(img.reshape(-1, 3), axis=0)) > 100
    _, fams = solved("figure8")
    for k, panel in info.curves.items():
        px = panel.view.to_px(fams[k].chosen.vertices)
        r = panel.rect
        assert np.all((px[:, 0] >= r.x) & (px[:, 0] <= r.right) & (px[:, 1] >= r.y) & (px[:, 1] <= r.bottom))



def test_framing_is_tight():
    """Automatic framing: the curves with their end tangents fill the panel on one axis."""
    from explorer.figure.curve_panel import tangent_arrows
    scene, fams = solved("figure11")
    _, info = figure_for_scene(scene, fams, FigureOptions(), (1600, 1000))
    for k, panel in info.curves.items():
        fam = fams[k]
        pts = [fam.solutions[i].vertices for i, _ in panel.members]
        pts += [np.array(a) for a in tangent_arrows(fam, 0.11 * fam.frame.ell)]
        px = panel.view.to_px(np.concatenate(pts))
        r = panel.rect
        assert np.all((px[:, 0] >= r.x) & (px[:, 0] <= r.right) & (px[:, 1] >= r.y) & (px[:, 1] <= r.bottom))
        span = px.max(0) - px.min(0)
        assert max(span[0] / r.w, span[1] / r.h) > 0.8


def test_view_keeps_aspect_ratio():
    from explorer.figure.layout import Rect, View
    v = View.fit((0, 0), (2, 1), Rect(0, 0, 300, 300), pad=0.0)
    p = v.to_px(np.array([[0, 0], [2, 0], [0, 1]]))
    assert p[1, 0] - p[0, 0] == pytest.approx(2 * (p[0, 1] - p[2, 1]))     # one scale both axes
    assert p[1, 0] - p[0, 0] == pytest.approx(300)
    assert v.to_world(*p[2]) == pytest.approx((0, 1))


def test_every_feasible_member_drawn_and_legend_labels():
    scene, fams = solved("figure11")
    canvas, info = figure_for_scene(scene, fams, FigureOptions(), (1600, 1000))
    for k, fam in enumerate(fams):
        ok = [i for i, s in enumerate(fam.solutions) if s.status == "ok"]
        assert sorted(i for i, _ in info.curves[k].members) == ok
        for i in ok:
            s = fam.solutions[i]
            assert any(t.startswith(f"n = {s.n} ") and "E = " in t for t in canvas.strings)
    assert len([s for s in canvas.strings if s.startswith("n = ")]) == sum(len(f.solutions) for f in fams)
    assert scene.title in canvas.strings


def test_empty_family_says_why(gl, tmp_path):
    """No feasible dLAC is not an error: the panel says so, with Family.reason()."""
    from explorer.io.scene import parse_scene
    from explorer.pipeline.solve import solve_problems
    scene = parse_scene({"defaults": {"alpha": "1/2", "N": 3, "theta0": 60, "theta1": 45},   # no two-sided member
                         "problem": [{"name": "too coarse"}]})
    fams = solve_problems(scene.problems)
    assert fams[0].choice is None
    canvas, _ = figure_for_scene(scene, fams, FigureOptions(map=True, comb=True), (800, 500))
    assert "no feasible dLAC" in canvas.strings
    reason = fams[0].reason()
    assert " ".join(s for s in canvas.strings if s in reason)         # the reason, wrapped
    words = set(" ".join(canvas.strings).split())
    assert {"Lemma", "7.1"} <= words
    img = render_canvas(canvas, gl)
    assert color_mask(img, P.INFLECTION, 30).sum() > 20                 # the red message


def test_comb_spikes_follow_curvature():
    """Comb of Remark 5.1: normal to each segment, length proportional to |curvature|, on the
    side away from the centre of curvature; the longest spike has the given length."""
    from explorer.figure.curve_panel import comb_tips
    _, fams = solved("figure11")
    sol = fams[0].chosen
    base, tips = comb_tips(sol, 0.2)
    spike = tips - base
    d = sol.vertices[1:] - sol.vertices[:-1]
    t = d / np.hypot(*d.T)[:, None]
    L = np.hypot(*spike.T)
    k = np.abs(sol.curvature)
    assert np.allclose(np.sum(spike * t, axis=1), 0, atol=1e-12)
    assert L.max() == pytest.approx(0.2)
    assert np.allclose(L, 0.2 * k / k.max())
    cross = t[:, 0] * spike[:, 1] - t[:, 1] * spike[:, 0]            # > 0: spike on the left
    nz = k > 0
    assert np.all(np.sign(cross[nz]) == -np.sign(sol.curvature[nz]))
    assert L[sol.n] == 0.0                                           # the inflection edge


def test_log_curvature_graph_slope_is_alpha():
    """The LCG of a dLAC is a line of slope alpha (to discretisation error that falls with N)."""
    from explorer.figure.curvature_panel import fitted_slope, lcg_points
    _, f11 = solved("figure11")
    for fam in f11:
        assert fitted_slope(lcg_points(fam.chosen)) == pytest.approx(-2 / 3, abs=2e-3)
    _, f8 = solved("figure8")
    for alpha in (0.5, -0.5):
        errs = [abs(fitted_slope(lcg_points(f.chosen)) - alpha) for f in f8 if f.problem.alpha == alpha]
        assert errs == sorted(errs, reverse=True) and errs[-1] < 0.01      # N = 2, 6, 14, 30


def test_s_map_signs_roots_and_status():
    from kernels import reference as ref
    from explorer.figure.param_map import s_map
    _, fams = solved("figure11")
    fam = fams[0]
    md = s_map(fam)
    fr, pb = fam.frame, fam.problem
    cols = md.x.astype(int)
    kappa, _, st = ref.s_candidates(fr.theta0, fr.theta1, pb.N, cols)
    for j, n in enumerate(cols):                       # column status from (82)-(84)
        name = ref.STATUS_NAMES[int(st[j])]
        if name != "ok":
            assert np.all(md.status[j] == name)
    sols = [s for s in fam.solutions if s.status == "ok"]
    assert len([r for r in md.roots if r[2] == "ok"]) == len(sols)
    assert sum(1 for r in md.roots if r[3]) == 1       # the chosen one
    for s in sols:                                     # (80) changes sign across every root
        j = int(np.nonzero(cols == s.n)[0][0])
        i = int(np.searchsorted(md.y, math.log10(s.delta)))
        if 1 <= i < len(md.y) - 1:
            assert md.f_pos[j, i - 1] != md.f_pos[j, i + 1] or md.f_pos[j, i - 1] != md.f_pos[j, i]
    band = fam.n_range
    inside = (md.x >= band[0]) & (md.x <= band[1])
    assert np.all(md.status[inside][:, -1] != "violates_83")


def test_c_map_marks_the_problem_root():
    from explorer.figure.param_map import c_map
    _, fams = solved("figure8")
    fam = fams[-1]
    md = c_map(fam)
    (x, y, status, chosen), = md.roots
    assert x == fam.problem.N and chosen and status == "ok"
    assert y == pytest.approx(fam.problem.a * math.log(fam.chosen.beta))
    j = int(np.nonzero(md.x == fam.problem.N)[0][0])
    i = int(np.searchsorted(md.y, y))
    assert md.f_pos[j, i - 2] != md.f_pos[j, i + 2]


def test_design_grid_of_a_sweep(gl):
    from explorer.io.scene import parse_scene
    from explorer.pipeline.solve import solve_problems
    from explorer.figure.design_map import design_grid
    scene = parse_scene({"defaults": {"alpha": "-2/3", "N": 24},
                         "sweep": {"theta0": [20, 50], "theta1": [-40, 20, 45]}})
    fams = solve_problems(scene.problems)
    g = design_grid(fams)
    assert g.shape.shape == (2, 3)
    for f in fams:
        i = list(g.theta0).index(round(math.degrees(f.problem.theta0), 9))
        j = list(g.theta1).index(round(math.degrees(f.problem.theta1), 9))
        assert g.shape[i, j] == f.shape
        assert g.count[i, j] == sum(s.status == "ok" for s in f.solutions)
        assert (f.chosen is None and np.isnan(g.energy[i, j])) or g.energy[i, j] == f.chosen.energy
    assert set(g.shape[:, 0]) == {"C"} and set(g.shape[:, 1]) == {"S"}
    canvas, info = figure_for_scene(scene, fams, FigureOptions(map=True), (1200, 750))
    assert info.cards[0][0] == "design" and "design space" in canvas.strings
    img = render_canvas(canvas, gl)
    r = info.cards[0][1]
    sub = img[int(r.y):int(r.bottom), int(r.x):int(r.right)]
    assert color_mask(sub, P.SHAPE_S, 60).sum() > 100 and color_mask(sub, P.SHAPE_C, 60).sum() > 100


def test_alpha_sweep_map_traces_roots():
    from explorer.io.scene import parse_scene
    from explorer.pipeline.solve import solve_problems
    from explorer.figure.param_map import alpha_map
    scene = parse_scene({"defaults": {"alpha": -1, "N": 39, "theta0": 60, "theta1": 30},
                         "sweep": {"alpha": [-1.5, -1.0, -0.5]}})
    fams = solve_problems(scene.problems)
    md = alpha_map(fams)
    n = int(md.title.split("n = ")[1].split(":")[0])
    for f in fams:                                     # every family's root at that n lies on the trace
        for s in f.solutions:
            if s.n == n:
                near = md.trace[np.abs(md.trace[:, 0] - f.problem.alpha) < 0.03]
                assert np.min(np.abs(near[:, 1] - math.log10(s.delta))) < 0.05
