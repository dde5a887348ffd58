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

from explorer.model.errors import DLACError, InputError
from explorer.figure import palette as P
from explorer.viewer.state import ViewerState
from render_support import ROOT, color_mask, differing_share, load_png, solved

F11 = str(ROOT / "scenes" / "figure11.toml")


@pytest.fixture
def state():
    scene, _ = solved("figure11")
    return ViewerState(scene.problems, "numpy", map_resolution=12)     # the design map (m): 144 problems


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
    from explorer.figure.figure import build_figure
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
    from explorer.figure.figure import build_figure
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
    img, summary = view(xdisplay, tmp_path, "edited", "--script", "3,right,right,tab,c,m,s", "--map-resolution", "32",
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



def test_window_callbacks_drive_the_state(private_xdisplay, tmp_path):
    """The real window's callbacks (keys, right-drag re-solves, wheel zooms, save), in a process
    of their own (Mesa refuses a GLX context beside the suite's current EGL one), on a display of
    its own (it moves the pointer)."""
    env = {**os.environ, "DISPLAY": private_xdisplay}
    r = subprocess.run([sys.executable, str(ROOT / "tests" / "viewer_driver.py"), str(tmp_path)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["cursor_misses"] == [], "the X server did not report the pointer where it was put"
    assert out["after_key"] == pytest.approx(20.0)
    assert out["after_drag"] == pytest.approx(22.0) and out["solved_theta1"] == pytest.approx(22.0)
    assert out["zoom_ratio"] == pytest.approx(1.15 ** 2)
    assert out["reset_zoom"] == 1.0 and out["save_requested"]
    before, after = out["handle_drag"]
    assert after > before + 1 and out["after_undo"] == pytest.approx(before)   # up turns it counter-clockwise
    assert out["saved_shape"] == list(reversed(out["framebuffer"]))
    assert out["gl_errors"] == ["GL_NO_ERROR", "GL_NO_ERROR"]


# ---------------------------------------------------------------------------------------------
# design by hand: handles, snapping, undo, the design-space map, scripts, frames
# ---------------------------------------------------------------------------------------------

def frame_info(state, size=(1200, 750)):
    from explorer.figure.figure import build_figure
    state.update_map()
    return build_figure("t", [state.family], state.options(), size, sweep_axes=state.sweep_axes)[1]


def tangent_tip_px(state, info, handle, degrees):
    """The pixel where the tangent handle points at `degrees` (the arrow's length kept)."""
    from explorer.figure.curve_panel import TANGENT_LENGTH
    L = TANGENT_LENGTH * state.family.frame.ell
    u = np.array([math.cos(math.radians(degrees)), math.sin(math.radians(degrees))])
    w = np.asarray(state.edit.end) + L * u if handle == "theta1" else np.asarray(state.edit.start) - L * u
    return info.curves[0].view.to_px(w)


def end_tangent(sol) -> float:
    d = sol.vertices[-1] - sol.vertices[-2]
    return math.degrees(math.atan2(d[1], d[0]))


@pytest.mark.parametrize("panels", ["", "c", "mc"])
def test_dragging_the_end_tangent_handle_turns_the_curve(state, panels):
    for k in panels:                                          # side panels change width as the curve does
        state.key(k)
    info = frame_info(state)
    first = info
    x, y = info.curves[0].handles["theta1"]
    state.press(x, y, info)
    assert state.gesture.kind == "handle" and state.view_lock is not None
    for deg in (18, 24, 30):                                  # the family re-solves on every move
        target = tangent_tip_px(state, first, "theta1", deg)  # the mouse: pixels of the screen
        state.move(*target, info)
        assert state.edit.theta1 == pytest.approx(deg, abs=1e-9)
        assert math.degrees(state.family.problem.theta1) == pytest.approx(deg, abs=1e-9)
        assert end_tangent(state.family.chosen) == pytest.approx(deg, abs=1e-9)   # the last segment follows
        info = frame_info(state)
        assert info.curves[0].handles["theta1"] == pytest.approx(target, abs=1e-6)   # under the mouse
    state.release(*target, info)
    assert len(state.history) == 1                            # one drag, one undo step
    state.key("ctrl+z")
    assert state.edit.theta1 == pytest.approx(15) and end_tangent(state.family.chosen) == pytest.approx(15)
    state.key("y")
    assert state.edit.theta1 == pytest.approx(30) and end_tangent(state.family.chosen) == pytest.approx(30)


def test_start_tangent_and_points_follow_the_mouse_and_snap(state):
    info = frame_info(state)
    x, y = info.curves[0].handles["theta0"]
    state.press(x, y, info)
    state.move(*tangent_tip_px(state, info, "theta0", 52.37), info, shift=True)
    assert state.edit.theta0 == 52.0                          # shift: whole degrees
    d = state.family.chosen.vertices[1] - state.family.chosen.vertices[0]
    assert math.degrees(math.atan2(d[1], d[0])) == pytest.approx(52.0, abs=1e-9)
    state.release(0, 0, info)
    info = frame_info(state)
    view = info.curves[0].view
    x, y = info.curves[0].handles["end"]
    state.press(x, y, info)
    target = view.to_px(np.array([1.1234, 0.0567]))
    state.move(*target, info)
    assert state.edit.end == pytest.approx((1.1234, 0.0567), abs=1e-9)
    assert info.curves[0].view == frame_info(state).curves[0].view          # the view holds still
    assert frame_info(state).curves[0].handles["end"] == pytest.approx(target, abs=1e-9)
    state.move(*target, info, shift=True)                     # 0.01 of the chord (1.0 at the press)
    assert state.edit.end == (1.12, 0.06)
    sol = state.family.chosen
    assert sol.vertices[-1] == pytest.approx((1.12, 0.06), abs=1e-9)
    state.release(*target, info)
    assert len(state.history) == 2
    state.key("u")
    assert state.edit.end == (1.0, 0.0) and state.edit.theta0 == 52.0
    state.key("u")
    assert state.edit.theta0 == 60.0 and state.message == ""
    state.key("u")
    assert state.message == "nothing to undo"
    state.key("ctrl+shift+z")
    assert state.edit.theta0 == 52.0


def test_key_edits_undo_and_a_new_edit_clears_redo(state):
    state.key("right")
    state.key("right")
    assert state.edit.theta1 == pytest.approx(16)
    state.key("ctrl+z")
    assert state.edit.theta1 == pytest.approx(15.5) and len(state.future) == 1
    state.key("left")
    assert state.edit.theta1 == pytest.approx(15) and state.future == []


def test_a_drag_off_the_handles_pans_and_a_click_picks(state):
    info = frame_info(state)
    panel = info.curves[0]
    i, px = panel.members[3]
    x, y = px[len(px) // 3]
    assert state.handle_at(x, y, panel) is None
    state.press(x, y, info)
    state.release(x + 1, y, info)
    assert state.pick == i and state.history == []
    state.press(x, y, info)
    state.move(x + 40, y, info)
    state.release(x + 40, y, info)
    assert state.pan[0] < 0 and state.history == []


def test_script_events_parse_and_bad_ones_are_one_line():
    from explorer.viewer.script import parse_script
    ev = parse_script("3, drag:theta1:30:shift, drag:end:1.2:-0.1:steps=5, click:design:40:-15,ctrl+z,"
                      "hover:design:1:2")
    assert [(e.kind, e.name) for e in ev] == [("key", "3"), ("drag", "theta1"), ("drag", "end"),
                                               ("click", "design"), ("key", "ctrl+z"), ("hover", "design")]
    assert ev[5].values == (1.0, 2.0)
    assert ev[1].values == (30.0,) and ev[1].shift and ev[2].values == (1.2, -0.1) and ev[2].steps == 5
    for bad, needle in (("drag:nope:1", "unknown handle"), ("drag:theta1", "DEGREES"), ("drag:end:1", "X:Y"),
                        ("drag:end:1:x", "not a number"), ("drag:theta0:5:steps=0", "steps"),
                        ("click:map:1:2", "click:design"), ("hover:design:1", "hover:design"),
                        ("warp", "unknown key")):
        with pytest.raises(InputError, match=needle):
            parse_script(bad)


def test_simplified_members_stay_within_the_tolerance():
    from explorer.figure.curve_panel import simplify_polyline
    _, fams = solved("figure11")
    for fam in fams:
        for s in fam.solutions:
            px = s.vertices * 900.0                       # a chord of 900 pixels
            out = simplify_polyline(px, 0.25)
            assert np.array_equal(out[0], px[0]) and np.array_equal(out[-1], px[-1])
            assert len(out) <= len(px)
            # every original vertex lies within the tolerance (and its rounding) of the simplified line
            a, b = out[:-1], out[1:]
            ab = b - a
            L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
            t = np.clip(((px[:, None, 0] - a[:, 0]) * ab[:, 0] + (px[:, None, 1] - a[:, 1]) * ab[:, 1]) / L2, 0, 1)
            d = np.hypot(a[:, 0] + t * ab[:, 0] - px[:, None, 0], a[:, 1] + t * ab[:, 1] - px[:, None, 1]).min(axis=1)
            assert d.max() <= 0.25 * 1.5
    line = np.stack([np.linspace(0, 500, 200), np.zeros(200)], axis=1)
    assert len(simplify_polyline(line, 0.25)) < 40                    # straight: long chords (<= 24 px)
    assert np.array_equal(simplify_polyline(line, 0.0), line)


def test_renderer_cache_draws_the_same_pixels(gl, state):
    """The viewer's renderer starts a frame from its copy of the unchanged first draw calls:
    every frame of a drag has the pixels of a full redraw."""
    from explorer.figure.figure import build_figure
    from explorer.figure.raster import Target
    from explorer.figure.renderer import Renderer
    cached, plain = Renderer(gl, cache=True), Renderer(gl)
    t1, t2 = Target(gl, 800, 500, samples=0), Target(gl, 800, 500, samples=0)
    try:
        info = frame_info(state, (800, 500))
        x, y = info.curves[0].handles["theta1"]
        state.press(x, y, info)
        reused = []
        for deg in (16, 17, 19, 22, 22):
            state.move(*tangent_tip_px(state, info, "theta1", deg), info)
            canvas, _ = build_figure("t", [state.family], state.options(), (800, 500))
            cached.draw(canvas, t1.msaa)
            plain.draw(canvas, t2.msaa)
            assert np.array_equal(t1.read(), t2.read())
            reused.append(cached.reused)
        assert reused[0] == 0 and min(reused[2:]) >= 2           # the page and the grid come from the copy
    finally:
        for x in (t1, t2):
            x.release()
        cached.release()
        plain.release()


def test_frame_time_times_drag_frames(gl):
    from explorer.viewer.interactive import frame_time
    stats = {}
    t = frame_time("numpy", 24, 3, (640, 400), ctx=gl, stats=stats)
    assert t.shape == (3,) and np.all(t > 0)
    assert stats["backend"] == "numpy" and stats["solve"].shape == (3,) and np.all(stats["solve"] <= t)
    with pytest.raises(DLACError):
        frame_time("numpy", 24, 0, ctx=gl)


def test_map_frame_time_on_auto_solves_the_map_where_dlac_view_does(gl):
    """map_frame_time("auto") solves the map on kernels.auto_choice(), as `dlac view --backend
    auto` does (it solved 256 x 256 on the numpy reference: 51 s a frame)."""
    from explorer.viewer.interactive import map_frame_time
    from explorer.viewer.solver import race_candidates
    from kernels import auto_choice
    stats = {}
    t = map_frame_time("auto", 8, N=12, repeats=1, size=(640, 400), ctx=gl, stats=stats)
    assert t.shape == (1,) and stats["backend"] == auto_choice()
    assert stats["curve_backend"] in race_candidates()              # the curve panel's: raced, as dlac view's


def test_auto_backend_is_the_fastest_of_the_candidates():
    from explorer.viewer.solver import FrameSolver, fastest_backend, race_candidates
    from kernels import auto_choice
    cands = race_candidates()
    assert cands[0] == auto_choice() and cands[-1] == "numpy" and len(set(cands)) == len(cands)
    solver = FrameSolver("auto")
    assert solver.backend in solver.times and solver.times[solver.backend] == min(solver.times.values())
    pb = state_problem()
    name, times = fastest_backend(pb, ["numpy", "nonesuch"])
    assert name == "numpy" and list(times) == ["numpy"]                # a backend that fails is skipped
    assert solver.solve(pb).problem == pb


def state_problem():
    from explorer.model.problem import G1Problem
    return G1Problem(0, 0, math.radians(50), 1, 0, math.radians(20), -0.5, 16)


def test_window_drag_turns_the_end_tangent(xdisplay, tmp_path):
    """`--script drag:...` drags the handles through the window's input path; the curve's end
    tangent (its last segment) follows the end-tangent handle."""
    img, summary = view(xdisplay, tmp_path, "drag", "--backend", "numpy", "--script",
                        "drag:theta1:30:shift,drag:end:1.1:0.1:shift:steps=6")
    assert summary["theta1"] == 30.0 and summary["chosen_tangents"][1] == pytest.approx(30.0, abs=1e-9)
    assert summary["end"] == pytest.approx([1.1, 0.1], abs=1e-12) and summary["held_view"]
    assert summary["undo"] == 2 and summary["backend"] == "numpy"
    frames = summary["drag_frames"]
    assert frames["frame_ms"]["count"] == 26 and frames["solve_ms"]["count"] == 26
    assert frames["size"] == [1000, 640]
    img2, s2 = view(xdisplay, tmp_path, "undone", "--backend", "numpy", "--script",
                    "drag:theta1:30:shift,ctrl+z")
    assert s2["theta1"] == pytest.approx(15.0) and s2["redo"] == 1


def test_status_fields_wrap_as_the_greedy_fit():
    """figure._wrap_fields takes a status line that fits whole as one line without measuring
    its prefixes: the lines are those of the greedy fit field by field, at every width."""
    from explorer.figure.canvas import Canvas
    from explorer.figure.figure import STATUS_SEP, _wrap_fields

    cv = Canvas(800, 600)

    def greedy(text, size, width):
        out, cur = [], ""
        for part in text.split(STATUS_SEP):
            trial = cur + STATUS_SEP + part if cur else part
            if cur and cv.text_size(trial, size)[0] > width:
                out.append(cur)
                cur = part
            else:
                cur = trial
        return out + ([cur] if cur else [])

    texts = ["", "warp:cpu: solve 61.4 ms, frame 33.0 ms",
             STATUS_SEP.join(["α = −2/3   θ₀ = 60°   ▸ θ₁ = 25°   N = 300", "32 feasible",
                              "n = 180, δ = 2677, E = 600 (min E)", "warp:cpu: solve 21.4 ms, frame 40.2 ms",
                              "AV To fi"])]
    lines = set()
    for text in texts:
        full = cv.text_size(text, 11)[0]
        for width in (0, 40, 120, 300, full - 1, full, full + 1, 2000):
            got = _wrap_fields(cv, text, 11, width)
            assert got == greedy(text, 11, width)
            lines.add(len(got))
    assert {0, 1, 2} <= lines and max(lines) >= 4          # empty, whole, wrapped, one field a line


def test_the_windows_own_loop_does_not_wait_for_the_map(private_xdisplay):
    """Viewer.run by hand (no script, no screenshot) draws frames while a design map of 0.4 s is
    solved: the first frame at once without a map, then with the first map, a changed alpha's
    frame at once beside the older map ("under way"), and the new map when the worker has it
    (the loop woken by it); a process of its own (tests/viewer_live_driver.py)."""
    env = {**os.environ, "DISPLAY": private_xdisplay}
    r = subprocess.run([sys.executable, str(ROOT / "tests" / "viewer_live_driver.py")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    frames = out["frames"]
    assert out["rc"] == 0 and out["live"]
    assert frames[0]["shown"] is None and frames[0]["ms"] < 400           # not waited for
    behind = [f for f in frames if f["behind"]]
    assert behind and all(f["status"] for f in behind)
    assert all(f["ms"] < 400 for f in frames)                              # no frame waited for a map
    last = frames[-1]
    assert last["shown"] == last["edit"] != out["start"] and not last["behind"]
    assert last["t"] < 19                                                  # woken, not timed out
