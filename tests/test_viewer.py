"""The live viewer: its state machine without a window, and the real glfw window under an X
display (Xvfb), driven by --script and read back with --screenshot."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from explorer.model.errors import DLACError
from explorer.viewer import palette as P
from explorer.viewer.state import ViewerState
from render_support import ROOT, color_mask, differing_share, load_png, solved

F11 = str(ROOT / "scenes" / "figure11.toml")


@pytest.fixture
def state():
    scene, _ = solved("figure11")
    return ViewerState(scene.problems, "numpy")


def test_keys_change_data_and_resolve(state):
    fam0 = state.family
    assert state.active == "theta1" and state.edit.theta1 == pytest.approx(15)
    state.key("right")
    assert state.edit.theta1 == pytest.approx(15.5) and state.family is not fam0
    state.key("4")
    state.key("shift+left")
    assert state.edit.N == 29 and state.family.problem.N == 29
    for _ in range(40):
        state.key("left")
    assert state.edit.N == 2                                   # N + 2 >= 4 vertices
    state.key("1")
    state.edit.alpha = 0.98
    state.key("right")
    assert state.edit.alpha == pytest.approx(1.02)             # alpha = 1 is skipped
    assert "(edited)" in state.problem().name


def test_bad_edit_keeps_last_family_and_says_why(state):
    state.key("2")
    fam = state.family
    state.edit.theta1 = 0.0
    state.edit.theta0 = 0.5
    state.key("left")                                          # theta0 = 0 = theta1: a segment
    assert state.family is fam and "straight segment" in state.message


def test_pick_cycles_and_clicks(state):
    from explorer.viewer.figure import build_figure
    fam = state.family
    ok = [i for i, s in enumerate(fam.solutions) if s.status == "ok"]
    state.key("tab")
    assert state.pick == ok[1]
    for _ in range(len(ok) - 1):
        state.key("tab")
    assert state.pick == ok[0]
    state.key("shift+tab")
    assert state.pick == ok[-1]
    _, info = build_figure("t", [fam], state.options(), (1200, 750))
    panel = info.curves[0]
    i, px = panel.members[3]
    mid = px[len(px) // 3]
    assert state.pick_at(mid[0] + 1, mid[1], panel) and state.pick == i
    assert not state.pick_at(panel.rect.x + 2, panel.rect.y + 2, panel)


def test_zoom_keeps_point_under_cursor(state):
    from explorer.viewer.figure import build_figure
    _, info = build_figure("t", [state.family], state.options(), (1200, 750))
    panel = info.curves[0]
    x, y = panel.rect.x + 300, panel.rect.y + 200
    before = panel.view.to_world(x, y)
    state.zoom_at(1.6, x, y, panel)
    _, info = build_figure("t", [state.family], state.options(), (1200, 750))
    assert info.curves[0].view.to_world(x, y) == pytest.approx(before, abs=1e-9)
    assert info.curves[0].view.scale == pytest.approx(panel.view.scale * 1.6)
    state.pan_by(50, 0, info.curves[0])
    _, info2 = build_figure("t", [state.family], state.options(), (1200, 750))
    assert info2.curves[0].view.to_world(x + 50, y) == pytest.approx(before, abs=1e-9)


def test_unknown_key_is_an_error(state):
    with pytest.raises(DLACError):
        state.key("F13")


def view(display, tmp_path, name, *args):
    shot = tmp_path / f"{name}.png"
    env = {**os.environ, "DISPLAY": display}
    env.pop("WAYLAND_DISPLAY", None)
    r = subprocess.run([sys.executable, "-m", "explorer", "view", F11, "--size", "1000x640",
                        "--screenshot", str(shot), "--frames", "3", *args],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["gl_error"] == "GL_NO_ERROR"
    return load_png(shot), summary


def test_window_screenshot_shows_the_curve(xdisplay, tmp_path):
    img, summary = view(xdisplay, tmp_path, "plain")
    assert img.shape == (640, 1000, 3)
    assert img.std() > 10 and len(np.unique(img.reshape(-1, 3), axis=0)) > 100   # not blank
    xs = {}
    for name, col in (("green", P.NEGATIVE), ("red", P.INFLECTION), ("blue", P.POSITIVE)):
        m = color_mask(img[60:560], col, 30)           # the card, below the title key
        assert m.sum() > 12, f"no {name} pixels"
        xs[name] = np.nonzero(m)[1].mean()
    assert xs["green"] < xs["red"] < xs["blue"]
    assert summary["feasible"] == 7 and summary["choice"] == 0


def test_window_script_edits_picks_and_toggles(xdisplay, tmp_path):
    base, _ = view(xdisplay, tmp_path, "base")
    img, summary = view(xdisplay, tmp_path, "edited", "--script", "3,right,right,tab,c,m,s",
                        "--save-dir", str(tmp_path))
    assert summary["theta1"] == pytest.approx(16.0)
    assert summary["pick"] is not None and summary["pick"] != summary["choice"]
    assert summary["comb"] and summary["map"]
    assert differing_share(base, img) > 0.05
    assert color_mask(img, P.COMB, 25).sum() > 50       # the comb's spikes
    saved = sorted(p for p in tmp_path.iterdir() if p.name.startswith("dlac-view-"))
    assert len(saved) == 1 and load_png(saved[0]).shape == (640, 1000, 3)


def test_view_without_display_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "explorer", "view", F11, "--screenshot", str(tmp_path / "s.png")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "cannot open a window" in lines[0]
    assert not list(tmp_path.iterdir())


def test_view_bad_script_key(tmp_path, capsys):
    from explorer.cli import main
    assert main(["view", F11, "--script", "3,warp"]) == 2
    assert "warp" in capsys.readouterr().err



def test_window_callbacks_drive_the_state(xdisplay, tmp_path):
    """The real window's callbacks (keys, right-drag re-solves, wheel zooms, save), in a process
    of their own: Mesa refuses a GLX context beside the suite's current EGL one."""
    env = {**os.environ, "DISPLAY": xdisplay}
    r = subprocess.run([sys.executable, str(ROOT / "tests" / "viewer_driver.py"), str(tmp_path)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["after_key"] == pytest.approx(20.0)
    assert out["after_drag"] == pytest.approx(22.0) and out["solved_theta1"] == pytest.approx(22.0)
    assert out["zoom_ratio"] == pytest.approx(1.15 ** 2)
    assert out["reset_zoom"] == 1.0 and out["save_requested"]
    assert out["saved_shape"] == list(reversed(out["framebuffer"]))
    assert out["gl_errors"] == ["GL_NO_ERROR", "GL_NO_ERROR"]
