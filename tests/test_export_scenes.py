"""Scene curves, figure scenes, `dlac export` and `dlac flow`."""
import csv
import io
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from explorer.theory import smooth as sm
from explorer.cli import main
from explorer.theory.limits import hausdorff
from explorer.model.errors import InputError
from explorer.io.scene import load_scene, parse_scene
from explorer.pipeline.solve import solve_problems

SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"

SCENES = ["figure1", "figure6", "figure8", "figure10", "figure11", "limit_vs_energy", "flow"]


def _wrap(t: float) -> float:
    return (t + math.pi) % (2 * math.pi) - math.pi


def _direction(d) -> float:
    return math.atan2(d[1], d[0])


@pytest.mark.parametrize("name", SCENES)
def test_scenes_match_their_data(name):
    """Each figure scene's curves are the ones it describes.  Problems: every feasible member
    starts and ends at the scene's points with the scene's end tangents (the G1 data; a dLAC's
    tangent is its edge).  Curves: the polyline starts at `origin`; a dqac's first and last
    segments point at theta_lo + kappa/2 and theta_lo + (m - 1/2) kappa (explorer.theory.curves:
    segment n at theta_lo + (n + 1/2) kappa), a qac's end chords at theta_lo + h/2, theta_hi - h/2
    to a quarter of the sample step h (the chord's direction is the tangent's mean over it)."""
    sc = load_scene(SCENE_DIR / f"{name}.toml")
    feasible = 0
    for fam in solve_problems(sc.problems):
        pb = fam.problem
        chord = math.hypot(pb.x1 - pb.x0, pb.y1 - pb.y0)
        for s in (s for s in fam.solutions if s.status == "ok"):
            feasible += 1
            V, d = s.vertices, np.diff(s.vertices, axis=0)
            assert math.dist(V[0], (pb.x0, pb.y0)) < 1e-12 * chord and math.dist(V[-1], (pb.x1, pb.y1)) < 1e-12 * chord
            assert abs(_wrap(_direction(d[0]) - pb.theta0)) < 1e-12 and abs(_wrap(_direction(d[-1]) - pb.theta1)) < 1e-12
    assert feasible >= len(sc.problems)                 # each figure's problems have a feasible member
    for c in sc.curves:
        P = c.points()
        d = np.diff(P, axis=0)
        assert np.all(np.isfinite(P)) and math.dist(P[0], c.origin) == 0.0
        lo, hi = c.theta_range()
        if c.kind == "dqac":
            first, last, tol = lo + c.kappa / 2, lo + (len(d) - 0.5) * c.kappa, 1e-12
        else:
            h = (hi - lo) / (c.samples - 1)
            first, last, tol = lo + h / 2, hi - h / 2, h / 4
        assert abs(_wrap(_direction(d[0]) - first)) < tol, c.name
        assert abs(_wrap(_direction(d[-1]) - last)) < tol, c.name
    assert feasible + len(sc.curves) > 0


def test_figure1_clothoid_is_the_fresnel_curve():
    c = next(c for c in load_scene(str(SCENE_DIR / "figure1.toml")).curves if c.name.startswith("clothoid"))
    lo, hi = c.theta_range()                       # from the inflection: theta' = theta - lo
    P = c.points() - c.origin
    th = np.linspace(lo, hi, c.samples)
    ref = math.sqrt(2) * sm.clothoid(th - lo)      # q = (theta - lo)^(-1/2) = sqrt(2) (2 theta')^(-1/2)
    rot = np.exp(1j * lo) * (ref[:, 0] + 1j * ref[:, 1])
    assert np.max(np.abs(P[:, 0] + 1j * P[:, 1] - rot)) < 1e-12 * np.max(np.abs(rot))


def test_figure6_dqac_follows_its_qac():
    sc = load_scene(str(SCENE_DIR / "figure6.toml"))
    qacs = [c for c in sc.curves if c.kind == "qac"]
    dqacs = [c for c in sc.curves if c.kind == "dqac"]
    assert len(qacs) == len(dqacs) == 3
    for q, d in zip(qacs, dqacs):
        smooth, disc = q.points(), d.points() - d.origin
        lo, _ = q.theta_range()
        n = len(disc) - 1                          # vertex n at theta_lo + n kappa, O(kappa^2)
        at = sm.curve_points(q.qac().q, lo + d.kappa * np.arange(n + 1))
        size = np.ptp(smooth, axis=0).max()
        assert np.max(np.hypot(*(disc - at).T)) < 0.2 * d.kappa ** 2 * size
        upto = sm.curve_points(q.qac().q, np.linspace(lo, lo + n * d.kappa, 401))
        assert hausdorff(disc, upto) < 0.2 * d.kappa ** 2 * size


def test_figure10_keeps_members_violating_83():
    sc = load_scene(str(SCENE_DIR / "figure10.toml"))
    fams = solve_problems(sc.problems, all_n=True)
    for fam in fams:
        st = [s.status for s in fam.solutions]
        assert "violates_83" in st and "ok" in st
        assert all(s.status != "violates_84" for s in fam.solutions)    # (80) > 0 there


@pytest.mark.parametrize("body, needle", [
    ('[[curve]]\nkind = "spline"\nalpha = 1\ntheta = [0, 90]\n', "'kind'"),
    ('[[curve]]\nalpha = -1\nu0 = 0.5\ntheta = [-90, 90]\n', "domain"),
    ('[[curve]]\nkind = "dqac"\nalpha = 2\ntheta = [0, 90]\n', "missing key 'kappa'"),
    ('[[curve]]\nalpha = 2\ntheta = [0, 90]\nkappa = 3\n', "dqac"),
    ('[[curve]]\nalpha = 2\ntheta = 90\n', "'theta'"),
    ('[[curve]]\nalpha = 2\ntheta = [0, 90]\ncolour = 1\n', "unknown key 'colour'"),
])
def test_bad_curves(body, needle):
    import tomllib
    with pytest.raises(InputError, match=needle):
        parse_scene(tomllib.loads(body), "x.toml")


def test_export_json_is_the_whole_family(tmp_path, capsys):
    out = tmp_path / "f11.json"
    assert main(["export", str(SCENE_DIR / "figure11.toml"), "--format", "json", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    fams = solve_problems(load_scene(str(SCENE_DIR / "figure11.toml")).problems)
    assert [len(f["solutions"]) for f in doc["families"]] == [len(f.solutions) for f in fams]
    for fd, fam in zip(doc["families"], fams):
        assert fd["choice"] == fam.choice
        for sd, s in zip(fd["solutions"], fam.solutions):
            assert np.allclose(sd["vertices"], s.vertices) and np.allclose(sd["q"], s.q)
    assert doc["scene"]["sha256"] == load_scene(str(SCENE_DIR / "figure11.toml")).sha256


def test_export_csv_and_svg(tmp_path):
    scene = tmp_path / "c.toml"
    scene.write_text("[defaults]\ntheta0 = 60\ntheta1 = -30\n[[problem]]\nalpha = 0.5\nN = 6\n"
                     "[[problem]]\nalpha = -0.5\nN = 30\nend = [2.0, 1.0]\n")
    assert main(["export", str(scene), "--format", "csv", "--out", str(tmp_path / "a.csv"), "--smooth"]) == 0
    rows = list(csv.DictReader(io.StringIO((tmp_path / "a.csv").read_text())))
    fams = solve_problems(load_scene(str(scene)).problems)
    dlac = [r for r in rows if r["kind"] == "dlac"]
    assert len(dlac) == sum(f.problem.N + 2 for f in fams)
    assert {r["kind"] for r in rows} == {"dlac", "lac"}
    first = np.array([[float(r["x"]), float(r["y"])] for r in dlac if r["item"] == dlac[0]["item"]])
    assert np.allclose(first, fams[0].chosen.vertices)
    assert main(["export", str(SCENE_DIR / "figure6.toml"), "--format", "svg", "--out", str(tmp_path / "b.svg")]) == 0
    root = ET.parse(tmp_path / "b.svg").getroot()
    assert root.tag.endswith("svg")
    assert len(list(root.iter("{http://www.w3.org/2000/svg}polyline"))) == 6


def test_export_errors_are_one_line_and_write_nothing(tmp_path, capsys):
    target = tmp_path / "keep.svg"
    target.write_text("old")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[curve]]\nalpha = 'x'\ntheta = [0, 1]\n")
    assert main(["export", str(bad), "--format", "svg", "--out", str(target)]) == 2
    assert main(["export", str(SCENE_DIR / "figure11.toml"), "--format", "svg", "--out", str(tmp_path / "no" / "x.svg")]) == 2
    assert main(["export", str(SCENE_DIR / "figure11.toml"), "--format", "pdf"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(e.startswith("dlac: error:") for e in err)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "keep.svg"]


def test_flow_command(tmp_path, capsys):
    out = tmp_path / "flow"
    assert main(["flow", str(SCENE_DIR / "flow.toml"), "--steps", "40", "--every", "10", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["flow.csv", "frame_0000.json", "frame_0010.json", "frame_0020.json",
                     "frame_0030.json", "frame_0040.json", "summary.json"]
    summ = json.loads((out / "summary.json").read_text())
    by = {c["name"]: c for c in summ["curves"]}
    assert by["dqAC alpha = 2, c = -1 (stationary)"]["stationary"]
    assert not by["dLAC alpha = -0.5"]["stationary"]
    assert all(c["turning_error"] < 1e-10 and c["residual_42"] < 1e-12 for c in summ["curves"])
    frame = json.loads((out / "frame_0040.json").read_text())
    assert len(frame["curves"]) == 3 and frame["step"] == 40
    assert main(["flow", str(SCENE_DIR / "flow.toml"), "--steps", "40", "--power", "--out", str(tmp_path / "p")]) == 0
    summ = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert all(c["stationary"] for c in summ["curves"])
    assert main(["flow", str(SCENE_DIR / "figure11.toml"), "--steps", "3", "--out", str(tmp_path / "s")]) == 2
    assert "S-shaped" in capsys.readouterr().err and not (tmp_path / "s").exists()
