"""`dlac export --format svg|dxf`: the curves in their own coordinates, read back and compared
to the solved curves to 1e-12 (SVG: viewBox in world units, y up by one group transform, layer
groups, non-scaling strokes, a legend group, metadata in <desc>; DXF: one LWPOLYLINE per curve
on the layers chosen / family / rejected / smooth / scene_curves, a LINE per end tangent)."""
from __future__ import annotations

import io
import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from explorer.cli import main
from explorer.io.export import tangent_segments
from explorer.io.scene import load_scene
from explorer.pipeline.solve import solve_problems

SVG = "{http://www.w3.org/2000/svg}"
TOL = 1e-12


def solved(name, all_n=False):
    sc = load_scene(name)
    return sc, solve_problems(sc.problems, all_n=all_n)


def parse_points(text):
    return np.array([[float(v) for v in p.split(",")] for p in text.split()])


def layers(root):
    """layer id -> [(polyline element, points)]"""
    curves = [g for g in root.iter(f"{SVG}g") if g.get("id") == "curves"][0]
    out = {}
    for g in curves.findall(f"{SVG}g"):
        out[g.get("id")] = [(p, parse_points(p.get("points"))) for p in g.findall(f"{SVG}polyline")]
    return out


def close(a, b):
    return a.shape == b.shape and float(np.max(np.abs(a - b))) <= TOL


def test_svg_world_coordinates_layers_legend_and_desc(tmp_path):
    out = tmp_path / "f10.svg"
    assert main(["export", "figure10", "--format", "svg", "--all-members", "--smooth", "-o", str(out)]) == 0
    sc, fams = solved("figure10", all_n=True)
    root = ET.parse(out).getroot()
    curves = [g for g in root.iter(f"{SVG}g") if g.get("id") == "curves"][0]
    assert curves.get("transform") == "scale(1 -1)"                   # y up
    L = layers(root)
    assert set(L) == {"chosen", "family", "rejected", "smooth", "tangents"}
    chosen = [pts for _, pts in L["chosen"]]
    assert len(chosen) == len(fams)
    for fam, pts in zip(fams, chosen):
        assert close(pts, fam.chosen.vertices)
    family = [pts for _, pts in L["family"]]
    rejected = [pts for _, pts in L["rejected"]]
    for fam in fams:
        for j, s in enumerate(fam.solutions):
            if j == fam.choice:
                continue
            pool = family if s.status == "ok" else rejected
            assert any(close(pts, s.vertices) for pts in pool), (fam.problem.name, j, s.status)
    assert len(rejected) == sum(s.status != "ok" for f in fams for s in f.solutions) > 0
    tangents = [pts for _, pts in L["tangents"]]
    expect = [seg for fam in fams for seg in tangent_segments(fam)]
    assert len(tangents) == len(expect) and all(close(a, b) for a, b in zip(tangents, expect))
    for _, layer in L.items():
        for el, _ in layer:
            assert el.get("vector-effect") == "non-scaling-stroke"
    # the viewBox (in world units, y flipped) holds every point
    x, y, w, h = (float(v) for v in root.get("viewBox").split())
    allp = np.concatenate([pts for layer in L.values() for _, pts in layer])
    assert np.all((allp[:, 0] >= x) & (allp[:, 0] <= x + w) & (-allp[:, 1] >= y) & (-allp[:, 1] <= y + h))
    legend = [g for g in root.findall(f"{SVG}g") if g.get("id") == "legend"]
    assert len(legend) == 1 and legend[0] is not curves
    texts = [t.text for t in legend[0].iter(f"{SVG}text")]
    assert any("rejected" in t for t in texts) and any(t.startswith("chosen:") for t in texts)
    meta = json.loads(root.find(f"{SVG}desc").text)
    assert meta["format"] == "dlac-svg/1" and meta["scene_sha256"] == sc.sha256 and meta["scene"] == "figure10"


def test_svg_scene_curves_keep_their_coordinates(tmp_path):
    out = tmp_path / "f6.svg"
    assert main(["export", "figure6", "--format", "svg", "--output", str(out)]) == 0
    sc = load_scene("figure6")
    L = layers(ET.parse(out).getroot())
    assert set(L) == {"scene_curves"}
    got = [pts for _, pts in L["scene_curves"]]
    assert len(got) == len(sc.curves)
    for c, pts in zip(sc.curves, got):
        assert close(pts, c.points())


def test_dxf_reads_back_with_ezdxf(tmp_path):
    import ezdxf
    out = tmp_path / "f10.dxf"
    assert main(["export", "figure10", "--format", "dxf", "--all-members", "--smooth", "-o", str(out)]) == 0
    sc, fams = solved("figure10", all_n=True)
    doc = ezdxf.readfile(out)
    names = {layer.dxf.name for layer in doc.layers}
    assert {"chosen", "family", "rejected", "smooth", "scene_curves", "tangents"} <= names
    msp = doc.modelspace()
    by_layer = {}
    for e in msp.query("LWPOLYLINE"):
        by_layer.setdefault(e.dxf.layer, []).append(np.array(e.get_points("xy")))
    for fam, pts in zip(fams, by_layer["chosen"]):
        assert close(pts, fam.chosen.vertices)
    for fam in fams:
        for j, s in enumerate(fam.solutions):
            if j != fam.choice:
                pool = by_layer["family" if s.status == "ok" else "rejected"]
                assert any(close(p, s.vertices) for p in pool)
    n_curves = len(fams) + sum(len(f.solutions) - 1 for f in fams) + len(by_layer["smooth"])
    assert len(msp.query("LWPOLYLINE")) == n_curves and len(by_layer["smooth"]) == len(fams)
    lines = [np.array([[e.dxf.start.x, e.dxf.start.y], [e.dxf.end.x, e.dxf.end.y]]) for e in msp.query("LINE")]
    expect = [seg for fam in fams for seg in tangent_segments(fam)]
    assert len(lines) == len(expect) and all(close(a, b) for a, b in zip(lines, expect))
    assert all(e.dxf.layer == "tangents" for e in msp.query("LINE"))
    first = msp.query('LWPOLYLINE[layer=="chosen"]')[0]
    assert first.get_xdata("DLAC")[0].value == fams[0].problem.name
    assert doc.header.custom_vars.get("dlac.scene_sha256") == sc.sha256


def test_dxf_scene_curves_and_stdout(tmp_path, capsys):
    import ezdxf
    assert main(["export", "figure1", "--format", "dxf"]) == 0
    doc = ezdxf.read(io.StringIO(capsys.readouterr().out))
    sc = load_scene("figure1")
    got = [np.array(e.get_points("xy")) for e in doc.modelspace().query("LWPOLYLINE")]
    assert all(e.dxf.layer == "scene_curves" for e in doc.modelspace().query("LWPOLYLINE"))
    assert len(got) == len(sc.curves) and all(close(p, c.points()) for p, c in zip(got, sc.curves))


def test_choose_energy_and_limit_draws_both(tmp_path):
    out = tmp_path / "lve.svg"
    assert main(["export", "limit_vs_energy", "--format", "svg", "--choose", "energy,limit", "-o", str(out)]) == 0
    sc = load_scene("limit_vs_energy")
    energy = solve_problems(sc.problems)[0]
    limit = solve_problems(sc.problems, criterion="limit")[0]
    assert energy.choice != limit.choice
    L = layers(ET.parse(out).getroot())
    got = [pts for _, pts in L["chosen"]]
    assert len(got) == 2
    assert any(close(p, energy.chosen.vertices) for p in got) and any(close(p, limit.chosen.vertices) for p in got)
    titles = [el.find(f"{SVG}title").text for el, _ in L["chosen"]]
    assert any(t.startswith("minimum energy") for t in titles) and any(t.startswith("limit-consistent") for t in titles)
    assert main(["export", "limit_vs_energy", "--format", "svg", "--choose", "energy,nope"]) == 2


@pytest.mark.parametrize("fmt", ["svg", "dxf"])
def test_world_frame_is_kept_for_a_moved_problem(tmp_path, fmt):
    """A problem far from the origin, rotated: the file holds the world coordinates."""
    scene = tmp_path / "w.toml"
    scene.write_text("[[problem]]\nalpha = -0.5\nN = 12\ntheta0 = 130\ntheta1 = 40\nstart = [1000.25, -20.5]\n"
                     "end = [1003.0, -18.0]\n")
    out = tmp_path / f"w.{fmt}"
    assert main(["export", str(scene), "--format", fmt, "-o", str(out)]) == 0
    fam = solve_problems(load_scene(str(scene)).problems)[0]
    if fmt == "svg":
        (pts,) = [p for _, p in layers(ET.parse(out).getroot())["chosen"]]
    else:
        import ezdxf
        (e,) = ezdxf.readfile(out).modelspace().query("LWPOLYLINE")
        pts = np.array(e.get_points("xy"))
    assert close(pts, fam.chosen.vertices)
    assert pts[0] == pytest.approx([1000.25, -20.5], abs=1e-12) and math.isclose(pts[-1][1], -18.0, abs_tol=1e-12)
