"""PNG pictures of exported curves (explorer.io.export Items) through the viewer's GL renderer.

One panel, one scale on both axes: chosen dLACs bold with their vertices, other members thin
grey, members violating (83)/(84) dashed red, smooth LAC dashed dark, scene curves coloured;
a legend of names.  Built on explorer.viewer's Canvas (pixels) and rendered offscreen (EGL).
"""
from __future__ import annotations

import numpy as np

from . import palette as P
from .canvas import CHOSEN, CURVES, MARKS, TOP, Canvas
from .gl import create_context
from .layout import Rect, View
from .raster import encode_png, render_canvas
from .style import Style

COLOURS = [P.hex_rgba(h) for h in ("#1f4e9c", "#c0392b", "#2e8540", "#8e44ad", "#d35400", "#16a085",
                                   "#7f6000", "#34495e")]


def bounds(point_sets) -> tuple[np.ndarray, np.ndarray]:
    pts = np.vstack([np.asarray(p, float) for p in point_sets])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    return pts.min(0), pts.max(0)


def curves_canvas(items, title: str, size=(1600, 1000), box=None, legend: bool = True) -> Canvas:
    """A Canvas of the items (box: the world bounds to frame, default the items' own)."""
    w, h = size
    st = Style.for_size(w, h)
    cv = Canvas(w, h, P.PAGE)
    top = st.title * 1.8
    panel = Rect(st.px(16), top, w - st.px(32), h - top - st.px(16))
    cv.rect(panel.x, panel.y, panel.w, panel.h, P.PANEL)
    cv.frame(panel.x, panel.y, panel.w, panel.h, P.BORDER)
    cv.text(st.px(16), st.px(10), title, st.title, P.INK, bold=True)
    draw_curves(cv, panel, items, st, box, legend)
    return cv


def draw_curves(cv: Canvas, panel: Rect, items, st: Style, box=None, legend: bool = True) -> None:
    """The items in `panel` (one scale on both axes), with a legend of their names."""
    lo, hi = box if box is not None else bounds([it.points for it in items])
    view = View.fit(lo, hi, panel.inset(st.px(10)))
    names = []
    with cv.clipped(panel):
        for n, it in enumerate(items):
            index = it.colour if it.colour is not None else (it.problem if it.problem is not None else n)
            colour = COLOURS[index % len(COLOURS)]
            px = view.to_px(it.points)
            if it.status != "ok":
                cv.polyline(px, st.px(1.4), P.INFLECTION, CURVES, dash=(st.px(6), st.px(3)))
            elif it.kind == "member":
                cv.polyline(px, st.px(1.0), P.INK_FAINT, CURVES)
            elif it.kind == "lac":
                cv.polyline(px, st.px(1.6), P.TANGENT, CHOSEN, dash=(st.px(9), st.px(5)))
            else:
                cv.polyline(px, st.px(2.4 if it.kind == "dlac" else 2.0), colour, CHOSEN)
                if it.kind in ("dlac", "dqac") and len(px) <= 400:
                    cv.dots(px, st.px(2.4), colour, layer=MARKS)
                names.append((f"{it.name} (chosen)" if it.kind == "dlac" and it.colour is None else it.name, colour))
    if legend and names:
        y = panel.y + st.px(10)
        for name, colour in names[:16]:
            cv.segments([(panel.x + st.px(12), y + st.small * 0.6)], [(panel.x + st.px(34), y + st.small * 0.6)],
                        st.px(3), colour, TOP)
            cv.text(panel.x + st.px(40), y, name, st.small, P.INK, layer=TOP)
            y += st.small * 1.5


def render_png(canvases) -> list[bytes]:
    """PNG bytes of each Canvas, through one offscreen GL context."""
    ctx = create_context()
    try:
        return [encode_png(render_canvas(cv, ctx)) for cv in canvases]
    finally:
        ctx.release()
