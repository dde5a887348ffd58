"""`dlac render` draws every scene: [[curve]] entries (a scene of curves alone: one panel of
them; with problems: a card beside the problem cards), members kept although they violate
(83)/(84) dashed red (Fig. 10), and --choose."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from explorer.cli import main
from explorer.io.scene import load_scene
from explorer.pipeline.solve import solve_problems
from explorer.figure import FigureOptions, figure_for_scene, render_canvas
from explorer.figure import palette as P
from explorer.figure.curveplot import COLOURS
from render_support import color_mask, load_png

SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"


def figure(name, size=(1000, 625), **solve_kw):
    sc = load_scene(name)
    fams = solve_problems(sc.problems, **solve_kw)
    return sc, fams, figure_for_scene(sc, fams, FigureOptions(), size)


@pytest.mark.parametrize("name", ["figure1", "figure6"])
def test_scene_of_curves_alone_is_drawn(name, gl, tmp_path):
    """Figs. 1 and 6 have no G1 problem: every [[curve]] is drawn and named (no blank PNG)."""
    out = tmp_path / f"{name}.png"
    assert main(["render", name, "-o", str(out), "--size", "1000x625"]) == 0
    img = load_png(out)
    sc = load_scene(name)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50
    for k in range(min(len(sc.curves), len(COLOURS))):
        assert color_mask(img, COLOURS[k], 30).sum() > 15, f"curve colour {k} missing"
    _, _, (canvas, info) = figure(name)
    assert all(c.name in canvas.strings for c in sc.curves)
    assert [kind for kind, _ in info.cards] == ["curves"]


def test_problems_and_curves_share_the_figure(gl):
    """flow.toml: one G1 problem and two [[curve]] entries: a problem card and a curves card."""
    sc, fams, (canvas, info) = figure("flow")
    kinds = [k for k, _ in info.cards]
    assert kinds.count("problem") == len(fams) == 1 and kinds.count("curves") == 1
    rects = dict((k, r) for k, r in info.cards)
    a, b = rects["problem"], rects["curves"]
    assert a.right <= b.x or b.right <= a.x                          # side by side, not overlapping
    assert all(c.name in canvas.strings for c in sc.curves) and "scene curves" in canvas.strings
    img = render_canvas(canvas, gl)
    r = b
    sub = img[int(r.y):int(r.bottom), int(r.x):int(r.right)]
    assert color_mask(sub, COLOURS[0], 30).sum() > 40 and color_mask(sub, COLOURS[1], 30).sum() > 20


def test_rejected_members_drawn_dashed_red(gl):
    """figure10 asks for include_rejected: the members violating (83) are drawn (red, in the
    panel beyond the chosen curve's own red inflection edge) and counted in the legend."""
    _, fams_ok, (cv_ok, info_ok) = figure("figure10")                   # without: only ok members
    sc, fams, (canvas, info) = figure("figure10", all_n=True)
    img, img_ok = render_canvas(canvas, gl), render_canvas(cv_ok, gl)
    assert sum(s.status == "violates_83" for f in fams for s in f.solutions) == len(fams)
    for k in info.curves:
        r = info.curves[k].rect
        red = color_mask(img[int(r.y):int(r.bottom), int(r.x):int(r.right)], P.INFLECTION, 40).sum()
        r0 = info_ok.curves[k].rect
        red0 = color_mask(img_ok[int(r0.y):int(r0.bottom), int(r0.x):int(r0.right)], P.INFLECTION, 40).sum()
        assert red > red0 + 50, (k, red, red0)
    assert sum("violating (83)/(84): dashed red" in s for s in canvas.strings) == len(fams)


def test_render_cli_includes_rejected_and_choose(tmp_path, capsys):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert main(["render", "figure10", "-o", str(a), "--size", "600x375"]) == 0            # the scene's include_rejected
    assert main(["render", str(SCENE_DIR / "figure11.toml"), "--include-rejected", "-o", str(b), "--size", "600x375"]) == 0
    assert a.stat().st_size > 0 and b.stat().st_size > 0
    c = tmp_path / "c.png"
    assert main(["render", "limit_vs_energy", "--choose", "limit", "--out", str(c), "--size", "600x375"]) == 0
    assert main(["render", "limit_vs_energy", "--choose", "nope", "-o", str(c)]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_choose_limit_highlights_the_limit_member():
    sc = load_scene("limit_vs_energy")
    fams = solve_problems(sc.problems, criterion="limit")
    canvas, info = figure_for_scene(sc, fams, FigureOptions(), (1200, 750))
    assert any("limit-consistent" in s for s in canvas.strings)
    assert any(t.strip() == "limit" for t in canvas.strings)         # the legend's mark of the chosen row
    energy = solve_problems(sc.problems)[0]
    assert fams[0].choice != energy.choice
