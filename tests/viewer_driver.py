"""Drive a real viewer window through its glfw callbacks and print what happened (JSON).
Run by test_viewer.py in a process of its own; argv[1] is a folder for the saved view."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def place(glfw, win, x: float, y: float, misses: list) -> None:
    """Move the pointer to (x, y) and wait until the X server reports it there: the press
    callbacks read glfw.get_cursor_pos, and on a display shared with other tests' windows the
    pointer was seen elsewhere (the screen's centre) right after the warp, and a right-drag from
    there took theta1 to 6.5 instead of 22 (the test now has a display of its own).
    misses: the places asked for that never showed within 5 s (the test reports them)."""
    import time
    t = time.monotonic()
    while time.monotonic() - t < 5.0:
        glfw.set_cursor_pos(win, x, y)
        px, py = glfw.get_cursor_pos(win)
        if abs(px - x) < 1.0 and abs(py - y) < 1.0:     # X keeps whole pixels
            return
        glfw.poll_events()
        time.sleep(0.02)
    misses.append([x, y, *glfw.get_cursor_pos(win)])


def main(folder: str) -> None:
    import glfw
    from PIL import Image
    from explorer.io.scene import load_scene
    from explorer.viewer.state import ViewerState
    from explorer.viewer.window import DRAG_PX, Viewer
    scene = load_scene(ROOT / "scenes" / "figure11.toml")
    st = ViewerState(scene.problems, "numpy")
    v = Viewer(st, scene.title, (900, 600), folder)
    out = {"gl_errors": [v.ctx.error], "cursor_misses": []}
    try:
        v.draw()
        win = v.window
        v._on_key(win, glfw.KEY_3, 0, glfw.PRESS, 0)
        v._on_key(win, glfw.KEY_RIGHT, 0, glfw.PRESS, glfw.MOD_SHIFT)      # 10 steps of 0.5 deg
        out["after_key"] = st.edit.theta1
        panel = v.info.curves[0]
        cx, cy = panel.rect.x + panel.rect.w / 2, panel.rect.y + panel.rect.h / 2
        place(glfw, win, cx, cy, out["cursor_misses"])
        v._on_button(win, glfw.MOUSE_BUTTON_RIGHT, glfw.PRESS, 0)
        v._on_cursor(win, cx + 4 * DRAG_PX + 1, cy)                         # 4 more steps
        v._on_button(win, glfw.MOUSE_BUTTON_RIGHT, glfw.RELEASE, 0)
        out["after_drag"] = st.edit.theta1
        out["solved_theta1"] = math.degrees(st.family.problem.theta1)
        v.draw()
        z = st.zoom
        v._on_scroll(win, 0, 2)
        out["zoom_ratio"] = st.zoom / z
        v._on_key(win, glfw.KEY_R, 0, glfw.PRESS, 0)
        v._on_key(win, glfw.KEY_S, 0, glfw.PRESS, 0)
        out["reset_zoom"], out["save_requested"] = st.zoom, st.save_requested
        v.draw()
        hx, hy = v.info.curves[0].handles["theta1"]                        # left-drag the end tangent
        place(glfw, win, hx, hy, out["cursor_misses"])
        v._on_button(win, glfw.MOUSE_BUTTON_LEFT, glfw.PRESS, 0)
        before = st.edit.theta1
        v._on_cursor(win, hx, hy - 40)                                      # coalesced: applied per frame
        v._on_cursor(win, hx, hy - 60)
        v._apply_pending()
        out["handle_drag"] = [before, st.edit.theta1]
        v._on_button(win, glfw.MOUSE_BUTTON_LEFT, glfw.RELEASE, 0)
        v._on_key(win, glfw.KEY_Z, 0, glfw.PRESS, glfw.MOD_CONTROL)
        out["after_undo"] = st.edit.theta1
        v.draw()
        with Image.open(v.save_view()) as im:
            out["saved_shape"] = [im.height, im.width]
        out["framebuffer"] = list(glfw.get_framebuffer_size(win))
        out["gl_errors"].append(v.ctx.error)
    finally:
        v.close()
    print(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
