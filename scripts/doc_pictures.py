"""The pictures of docs/regress.md and docs/viewer.md, reproducibly (offscreen GL, EGL):

    python scripts/doc_pictures.py [--out docs/gallery]

regress_diff.png: the diff image `dlac regress` writes for a deliberate regression -- Fig. 11's
second problem with theta1 = 32 instead of 30 degrees, against tests/golden/figure11.png.
viewer_drag.png: `dlac view` mid-drag -- the end-tangent handle of Fig. 11's first problem
dragged from 15 to 27 degrees (the view held, the handle highlighted, the family re-solved).
live_map.png: `dlac view`'s live design map (m) -- 256 x 256 problems at Fig. design_space's
alpha = -2/3, N = 24, solved in one batch on the automatic backend -- after a click on the cell
theta0 = 30, theta1 = 50 degrees: its S-shaped family in the curve panel, the cell framed
(what `dlac view design_space --script m,click:design:30:50` shows).
(scripts/gallery.py makes the other pictures of docs/gallery/.)
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from explorer.io.atomic import write_bytes_atomic                       # noqa: E402
from explorer.io.scene import load_scene                                # noqa: E402
from explorer.regress import Settings, run                              # noqa: E402
from explorer.figure import create_context, encode_png                  # noqa: E402
from explorer.viewer.interactive import Painter, drag_path             # noqa: E402
from explorer.viewer.state import ViewerState                          # noqa: E402


def regress_diff(out: Path, ctx):
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "figure11.toml"
        text = (ROOT / "scenes" / "figure11.toml").read_text()
        assert 'theta1 = 30\n' in text
        scene.write_text(text.replace("theta1 = 30\n", "theta1 = 32\n", 1))          # one parameter
        res, = run([scene], Settings(golden=ROOT / "tests" / "golden", out=Path(tmp) / "out"), ctx=ctx)
        print(res.message)
        shutil.copyfile(res.variants[0].diff, out / "regress_diff.png")


def viewer_drag(out: Path, ctx, size=(1280, 800)):
    scene = load_scene(ROOT / "scenes" / "figure11.toml")
    state = ViewerState(scene.problems, "numpy", 0)
    state.key("c")
    painter = Painter(ctx)
    try:
        info = painter.paint(state, scene.title, size)
        x, y = info.curves[0].handles["theta1"]
        state.press(x, y, info)
        for p in drag_path(state, info, "theta1", 27.0, 12):           # 12 moves: 15 -> 27 degrees
            t = time.perf_counter()
            state.move(float(p[0]), float(p[1]), info)
            info = painter.paint(state, scene.title, size)
            ctx.finish()
            state.frame_ms = 1e3 * (time.perf_counter() - t)           # shown by the next frame
        write_bytes_atomic(out / "viewer_drag.png", encode_png(painter.target.read()))
    finally:
        painter.release()


def live_map(out: Path, ctx, size=(1200, 750)):
    from kernels import auto_choice
    scene = load_scene(ROOT / "scenes" / "design_space.toml")
    state = ViewerState(scene.problems, "numpy", 0, sweep_axes=scene.sweep_axes, map_backend=auto_choice())
    state.key("m")
    painter = Painter(ctx)
    try:
        info = painter.paint(state, scene.title, size)
        ax, _ = info.maps[0]
        x, y = float(ax.x(30.0)), float(ax.y(50.0))
        state.move(x, y, info)                                         # hover: the cell's numbers
        state.press(x, y, info)
        state.release(x, y, info)                                      # click: its problem loaded
        painter.paint(state, scene.title, size)
        write_bytes_atomic(out / "live_map.png", encode_png(painter.target.read()))
    finally:
        painter.release()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "gallery"))
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = create_context()
    try:
        regress_diff(out, ctx)
        viewer_drag(out, ctx)
        live_map(out, ctx)
    finally:
        ctx.release()


if __name__ == "__main__":
    main()
