"""PNG pictures of dLAC splines (explorer.spline results) through the viewer's Canvas and renderer.

One row per spline: left, the spline in the plane (one scale on both axes), each span's dLAC
polyline in the colour of its shape (C orange, S blue), the given points as rings, the
tangents as short strokes; right, the discrete curvature (Remark 5.1) of every segment along the
arc length across all spans, each span's end segments joined at the joints, the joints as
vertical lines and the curvature jump at each as a red bar.  Rendered offscreen (EGL).
"""
from __future__ import annotations

import numpy as np

from . import palette as P
from .canvas import CHOSEN, CURVES, MARKS, TOP, Canvas
from .gl import create_context
from .layout import Axes, Rect, View, fmt, fmt_alpha, nice_ticks
from .plot import draw_axes
from .raster import encode_png, render_canvas
from .style import Style


def spline_canvas(results, title: str, size=(1600, 1000)) -> Canvas:
    w, h = size
    st = Style.for_size(w, h)
    cv = Canvas(w, h, P.PAGE)
    top = st.title * 1.8
    cv.text(st.px(16), st.px(10), title, st.title, P.INK, bold=True)
    body = Rect(st.px(16), top, w - st.px(32), h - top - st.px(16))
    rows = body.split_v([1.0] * max(1, len(results)), gap=st.px(12))
    for r, row in zip(results, rows):
        left, right = row.split_h([1.0, 1.3], gap=st.px(12))
        _plane(cv, st, r, left)
        _curvature(cv, st, r, right)
    return cv


def _plane(cv: Canvas, st: Style, r, rect: Rect) -> None:
    cv.rect(rect.x, rect.y, rect.w, rect.h, P.PANEL)
    cv.frame(rect.x, rect.y, rect.w, rect.h, P.BORDER)
    sols = r.solutions()
    pts = np.vstack([s.vertices for s in sols])
    head = st.header * 1.6
    view = View.fit(pts.min(0), pts.max(0), rect.inset(st.px(12), head, st.px(12), st.px(12)))
    spec = r.spec
    label = (f"{spec.label()}: {spec.span_count} spans{' (closed)' if spec.closed else ''}, "
             f"\u03b1 = {fmt_alpha(spec.alpha)}, w = {fmt(spec.weight, 3)}, J = {fmt(r.energy, 4)}")
    cv.text(rect.x + st.px(10), rect.y + st.px(8), label, st.header, P.INK, bold=True)
    with cv.clipped(rect):
        for sp, sol in zip(r.spans, sols):
            colour = P.SHAPE_S if sp.shape == "S" else P.SHAPE_C
            px = view.to_px(sol.vertices)
            cv.polyline(px, st.px(3.0), colour, CHOSEN)
            if len(px) <= 24:                       # vertices only where they stay apart
                cv.dots(px, st.px(1.6), P.INK_SOFT, layer=MARKS)
        L = 0.06 * float(np.max(pts.max(0) - pts.min(0)))
        for i, (P0, t) in enumerate(zip(spec.points, r.tangents)):
            d = L * np.array([np.cos(t), np.sin(t)])
            a, b = view.to_px(np.array([P0 - d, P0 + d]))
            cv.segments([tuple(a)], [tuple(b)], st.px(1.6), P.TANGENT, TOP)
        cv.dots(view.to_px(spec.points), st.px(5.0), P.PANEL, stroke=P.INK, stroke_width=st.px(1.8), layer=TOP)


def _curvature(cv: Canvas, st: Style, r, rect: Rect) -> None:
    cv.rect(rect.x, rect.y, rect.w, rect.h, P.PANEL)
    cv.frame(rect.x, rect.y, rect.w, rect.h, P.BORDER)
    head = st.header * 1.6
    cv.text(rect.x + st.px(10), rect.y + st.px(8),
            f"curvature (Remark 5.1) along the arc; max |jump| / mean |k| = {fmt(r.max_relative_jump(), 3)}",
            st.header, P.INK, bold=True)
    sols = r.solutions()
    s0, xs, ks, joints = 0.0, [], [], []
    for sol in sols:
        mid = s0 + np.cumsum(sol.q) - 0.5 * sol.q           # each segment's curvature at its midpoint
        xs.append(mid)
        ks.append(sol.curvature)
        s0 += float(np.sum(sol.q))
        joints.append(s0)
    allk = np.concatenate(ks)
    lo, hi = float(min(allk.min(), 0.0)), float(max(allk.max(), 0.0))
    pad = 0.08 * (hi - lo if hi > lo else 1.0)
    plot = rect.inset(st.axis_left, head, st.px(14), st.px(40))
    ax = Axes(plot, (0.0, s0), (lo - pad, hi + pad))
    draw_axes(cv, ax, st, nice_ticks(0.0, s0), nice_ticks(lo - pad, hi + pad), xtitle="arc length",
              ytitle="curvature")
    cv.segments([(plot.x, float(ax.y(0.0)))], [(plot.right, float(ax.y(0.0)))], 1.0, P.CHORD, CURVES)
    jx = ([0.0] if r.spec.closed else []) + joints[:-1]
    for x in jx:
        X = float(ax.x(x))
        cv.segments([(X, plot.y)], [(X, plot.bottom)], 1.0, P.INK_FAINT, CURVES, dash=(st.px(4), st.px(3)))
    with cv.clipped(plot):
        for sp, x, k in zip(r.spans, xs, ks):
            colour = P.SHAPE_S if sp.shape == "S" else P.SHAPE_C
            cv.polyline(ax.to_px(np.stack([x, k], 1)), st.px(2.2), colour, CHOSEN)
            if len(x) <= 120:
                cv.dots(ax.to_px(np.stack([x, k], 1)), st.px(1.5), colour, layer=MARKS)
        starts = {sp.start: (x0, k[0]) for sp, x0, k in zip(r.spans, [0.0] + joints[:-1], ks)}
        ends = {sp.end: (x1, k[-1]) for sp, x1, k in zip(r.spans, joints, ks)}
        for j in r.joints:
            j = int(j)
            xa, ka = ends[j]
            xb, kb = starts[j]
            X = float(ax.x(xb if not (r.spec.closed and j == 0) else 0.0))
            cv.segments([(X, float(ax.y(ka)))], [(X, float(ax.y(kb)))], st.px(4.0), P.INFLECTION, TOP)


def render_png(results, title: str, size=(1600, 1000)) -> bytes:
    """PNG bytes of the splines' picture, through one offscreen GL context (the viewer's)."""
    ctx = create_context()
    try:
        return encode_png(render_canvas(spline_canvas(results, title, size), ctx))
    finally:
        ctx.release()
