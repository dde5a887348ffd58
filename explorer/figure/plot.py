"""Axes of plots and maps: frame, ticks, tick labels, axis titles, a colour bar; the card frame."""
from __future__ import annotations

import numpy as np

from . import palette as P
from .canvas import BACK, GRID as L_GRID, OVER, TOP, Canvas
from .layout import Axes, Rect, fmt, nice_ticks
from .style import Style


def draw_axes(cv: Canvas, ax: Axes, st: Style, xticks, yticks, xlabels=None, ylabels=None,
              xtitle: str = "", ytitle: str = "", grid: bool = True, frame: bool = True):
    """Ticks, tick labels, frame and titles of ax (recorded once per inputs: Canvas.fragment)."""
    xticks, yticks = tuple(float(v) for v in xticks), tuple(float(v) for v in yticks)
    xlabels = tuple(xlabels) if xlabels is not None else tuple(fmt(v, 3) for v in xticks)
    ylabels = tuple(ylabels) if ylabels is not None else tuple(fmt(v, 3) for v in yticks)
    key = ("axes", ax, st, xticks, yticks, xlabels, ylabels, xtitle, ytitle, grid, frame)
    cv.fragment(key, lambda c: _draw_axes(c, ax, st, xticks, yticks, xlabels, ylabels, xtitle, ytitle, grid, frame))


def _draw_axes(cv: Canvas, ax: Axes, st: Style, xticks, yticks, xlabels, ylabels, xtitle: str, ytitle: str,
               grid: bool, frame: bool):
    r = ax.rect
    fs = st.small
    tick = st.px(4)
    for v, lab in zip(xticks, xlabels):
        x = float(ax.x(v))
        if grid:
            cv.segments([(x, r.y)], [(x, r.bottom)], 1.0, P.GRID, L_GRID)
        cv.segments([(x, r.bottom)], [(x, r.bottom + tick)], 1.0, P.INK_SOFT, OVER)
        cv.text(x, r.bottom + tick + st.px(2), lab, fs, P.INK_SOFT, "ma")
    for v, lab in zip(yticks, ylabels):
        y = float(ax.y(v))
        if grid:
            cv.segments([(r.x, y)], [(r.right, y)], 1.0, P.GRID, L_GRID)
        cv.segments([(r.x - tick, y)], [(r.x, y)], 1.0, P.INK_SOFT, OVER)
        cv.text(r.x - tick - st.px(3), y, lab, fs, P.INK_SOFT, "rm")
    if frame:
        cv.frame(r.x, r.y, r.w, r.h, P.BORDER, 1.0, OVER)
    if xtitle:
        cv.text(r.x + r.w / 2, r.bottom + tick + st.px(4) + fs * 1.25, xtitle, st.font, P.INK, "ma")
    if ytitle and cv.text_size(ytitle, st.font)[0] <= r.h * 1.15:     # skip it where it cannot fit
        cv.text(r.x - st.axis_left + st.font * 0.1, r.y + r.h / 2, ytitle, st.font, P.INK, "ma", rotate=90)


def colorbar(cv: Canvas, rect: Rect, st: Style, columns: list[np.ndarray], lo: float, hi: float,
             labels: list[str], title: str, tick_fmt=None):
    """A vertical bar of one or more colour columns (each (M, 3) floats, bottom to top), recorded
    once per inputs (Canvas.fragment: the columns' bytes, the limits, every label's text)."""
    img = np.stack([np.asarray(c, float)[::-1] for c in columns], axis=1)      # rows top-down
    ticks = tuple((float(v), (tick_fmt or (lambda t: fmt(t, 3)))(v)) for v in nice_ticks(lo, hi, 4))
    key = ("colorbar", rect, st, img.shape, img.tobytes(), float(lo), float(hi), tuple(labels), title, ticks)
    cv.fragment(key, lambda c: _colorbar(c, rect, st, img, lo, hi, labels, title, ticks))


def _colorbar(cv: Canvas, rect: Rect, st: Style, img: np.ndarray, lo: float, hi: float, labels, title: str, ticks):
    ncol = img.shape[1]
    rgba = np.concatenate([P.to_u8(img), np.full(img.shape[:2] + (1,), 255, np.uint8)], axis=2)
    cv.image(rect.x, rect.y, rect.w, rect.h, rgba, OVER, smooth=False)
    cv.frame(rect.x, rect.y, rect.w, rect.h, P.BORDER, 1.0, OVER)
    for i, lab in enumerate(labels):
        cv.text(rect.x + (i + 0.5) * rect.w / ncol, rect.y - st.px(3), lab, st.small, P.INK_SOFT, "md")
    ax = Axes(rect, (0, 1), (lo, hi))
    for v, text in ticks:
        y = float(ax.y(v))
        cv.segments([(rect.right, y)], [(rect.right + st.px(3), y)], 1.0, P.INK_SOFT, OVER)
        cv.text(rect.right + st.px(5), y, text, st.small, P.INK_SOFT, "lm", layer=TOP)
    cv.text(rect.right + st.px(5), rect.bottom + st.px(6), title, st.small, P.INK_SOFT, "ra")


def draw_card(cv: Canvas, cell: Rect, st: Style, name: str, detail: str) -> Rect:
    """A card: panel, border, its name and detail line; returns the body below the header."""
    cv.rect(cell.x, cell.y, cell.w, cell.h, P.PANEL, BACK)
    cv.frame(cell.x, cell.y, cell.w, cell.h, P.BORDER, 1.0, BACK)
    hx, hy = cell.x + st.px(12), cell.y + st.px(9)
    box = cv.text(hx, hy, name, st.header, P.INK, "la", bold=True)
    dx = box[0] + box[2] + st.px(12)
    if dx + cv.text_size(detail, st.small)[0] < cell.right - st.px(10):
        cv.text(dx, hy + st.header * 0.18, detail, st.small, P.INK_SOFT, "la")
        head = st.header * 1.7
    else:
        cv.text(hx, hy + st.header * 1.35, detail, st.small, P.INK_SOFT, "la")
        head = st.header * 1.35 + st.small * 1.6
    return Rect(cell.x, cell.y + head, cell.w, cell.h - head)
