"""The curvature panel of the chosen curve: the discrete curvature (2/q_k) tan(kappa/2) of
Remark 5.1 against the segment index, and the logarithmic curvature graph, log rho against
log |ds / d log rho| with rho_k = (q_k/2) cot(kappa/2); an LAC is a straight line of slope alpha
there, so the reference slope is drawn through the points and the fitted slope printed."""
from __future__ import annotations

import math

import numpy as np

from . import palette as P
from .canvas import CHOSEN, CURVES, MARKS, TOP, Canvas
from .curve_panel import feasible
from .layout import Axes, Rect, fmt, fmt_alpha, nice_ticks
from .plot import draw_axes
from .style import Style


def side_of_segments(sol) -> np.ndarray:
    """-1 left of the inflection edge, 0 on it, +1 right of it (C: all +1)."""
    k = np.arange(len(sol.q))
    return np.sign(k - sol.n) if sol.shape == "S" else np.ones(len(k), int)


def lcg_points(sol) -> list[np.ndarray]:
    """Logarithmic curvature graph, one (K, 2) array per side of the inflection edge:
    x = log10 rho at the middle of segments k, k+1, y = log10 |ds / d log rho| with
    ds = (q_k + q_{k+1})/2 between the segment midpoints and rho_k proportional to q_k."""
    q = np.asarray(sol.q, float)
    rho = 0.5 * q / math.tan(sol.kappa / 2)
    side = side_of_segments(sol)
    out = []
    for sgn in ((-1, 1) if sol.shape == "S" else (1,)):
        k = np.nonzero(side == sgn)[0]
        if len(k) < 2:
            continue
        a, b = k[:-1], k[1:]
        dlog = np.log(rho[b]) - np.log(rho[a])
        ok = np.abs(dlog) > 0
        ds = 0.5 * (q[a] + q[b])
        x = 0.5 * (np.log10(rho[a]) + np.log10(rho[b]))
        y = np.log10(np.abs(ds[ok] / dlog[ok]))
        out.append(np.stack([x[ok], y], axis=1))
    return out


def fitted_slope(parts: list[np.ndarray]) -> float | None:
    """Least-squares slope shared by the sides (each side its own intercept)."""
    pts = [p for p in parts if len(p) >= 2]
    if not pts:
        return None
    num = sum(np.sum((p[:, 0] - p[:, 0].mean()) * (p[:, 1] - p[:, 1].mean())) for p in pts)
    den = sum(np.sum((p[:, 0] - p[:, 0].mean()) ** 2) for p in pts)
    return float(num / den) if den > 0 else None


def draw_curvature_panel(cv: Canvas, rect: Rect, family, st: Style, highlight: int | None = None):
    order = feasible(family)
    if highlight not in order:
        highlight = family.choice
    cv.text(rect.x + st.px(8), rect.y + st.px(4), "curvature of the chosen dLAC", st.small, P.INK, "la", bold=True)
    if highlight is None:
        cv.text(rect.x + rect.w / 2, rect.y + rect.h / 2, "no feasible dLAC", st.small, P.INK_SOFT, "mm")
        return
    sol = family.solutions[highlight]
    body = rect.inset(st.axis_left, st.small * 1.6 + st.px(12), st.px(10), st.axis_bottom)
    top, bottom = body.split_v([1, 1], gap=st.axis_bottom + st.small * 1.6)
    _curvature_plot(cv, top, sol, st)
    _lcg_plot(cv, bottom, sol, family.problem.alpha, st)


def _colors(sol) -> np.ndarray:
    side = side_of_segments(sol)
    cols = np.empty((len(side), 4))
    if sol.shape == "S":
        cols[side < 0] = P.NEGATIVE if sol.turning[0] < 0 else P.POSITIVE
        cols[side > 0] = P.NEGATIVE if sol.turning[-1] < 0 else P.POSITIVE
        cols[side == 0] = P.INFLECTION
    else:
        cols[:] = P.NEGATIVE if sol.turning[0] < 0 else P.POSITIVE
    return cols


def _curvature_plot(cv: Canvas, r: Rect, sol, st: Style):
    k = np.arange(len(sol.curvature))
    c = np.asarray(sol.curvature, float)
    lo, hi = min(0.0, c.min()), max(0.0, c.max())
    pad = 0.08 * (hi - lo or 1.0)
    ax = Axes(r, (-0.5, len(k) - 0.5), (lo - pad, hi + pad))
    yt = nice_ticks(lo - pad, hi + pad, 4)
    xt = nice_ticks(0, len(k) - 1, 6, integer=True)
    draw_axes(cv, ax, st, xt, yt, [fmt(v, 3) for v in xt], None, "segment k", "(2/q\u2096) tan(\u03ba/2)")
    with cv.clipped(r):
        zero = float(ax.y(0.0))
        cv.segments([(r.x, zero)], [(r.right, zero)], 1.0, P.INK_FAINT, CURVES)
        px = ax.to_px(np.stack([k, c], 1))
        base = np.stack([px[:, 0], np.full(len(k), zero)], 1)
        cv.segments(base, px, max(1.0, st.px(1.2)), _colors(sol), CURVES)
        cv.dots(px, max(1.8, st.px(2.4)), _colors(sol), layer=MARKS)


def _lcg_plot(cv: Canvas, r: Rect, sol, alpha: float, st: Style):
    parts = lcg_points(sol)
    cv.text(r.x, r.y - st.px(6), "log-curvature graph (LCG)", st.small, P.INK_SOFT, "ld")
    slope = fitted_slope(parts)
    note = f"slope \u03b1 = {fmt_alpha(alpha)} dashed" + (f" \u00b7 fit {fmt(slope, 4)}" if slope is not None else "")
    ny = r.y + st.px(5) if alpha < 0 else r.bottom - st.px(5) - st.small * 1.2
    cv.text(r.right - st.px(6), ny, note, st.small, P.INK, "ra", layer=TOP)
    if not parts:
        cv.text(r.x + r.w / 2, r.y + r.h / 2, "too few segments", st.small, P.INK_SOFT, "mm")
        return
    allp = np.concatenate(parts)
    lo, hi = allp.min(0), allp.max(0)
    span = np.maximum(hi - lo, 0.2)
    lo, hi = lo - 0.08 * span, hi + 0.08 * span
    ax = Axes(r, (lo[0], hi[0]), (lo[1], hi[1]))
    xt, yt = nice_ticks(lo[0], hi[0], 5), nice_ticks(lo[1], hi[1], 4)
    draw_axes(cv, ax, st, xt, yt, None, None, "log\u2081\u2080 \u03c1", "log\u2081\u2080 |ds / d log \u03c1|")
    side_cols = [P.NEGATIVE, P.POSITIVE] if sol.shape == "S" else [_colors(sol)[0]]
    if sol.shape == "S" and sol.turning[0] > 0:
        side_cols = side_cols[::-1]
    with cv.clipped(r):
        for p, col in zip(parts, side_cols):
            if len(p) >= 1:
                # reference line of slope alpha through the side's centroid
                cx, cy = p[:, 0].mean(), p[:, 1].mean()
                xs = np.array([lo[0], hi[0]])
                cv.polyline(ax.to_px(np.stack([xs, cy + alpha * (xs - cx)], 1)), max(1.0, st.px(1.3)),
                            P.INK_FAINT, CURVES, dash=(st.px(6), st.px(4)))
        for p, col in zip(parts, side_cols):
            cv.dots(ax.to_px(p), max(1.8, st.px(2.6)), col, (1, 1, 1, 1), max(0.6, st.px(0.7)), CHOSEN)
