"""Scene-level maps, with --map: the design-space map of a sweep over (theta0, theta1) at
fixed alpha and N (which shape exists, how many feasible dLAC, the minimum energy), and the
(alpha, delta) map of an alpha sweep."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import palette as P
from .canvas import GRID, HATCH, MAP, OVER, Canvas
from .curve_panel import EXCESS_FLOOR, feasible
from .layout import Axes, Rect, fmt, fmt_alpha, nice_ticks
from .plot import colorbar, draw_axes, draw_card
from .style import Style


@dataclass
class DesignGrid:
    theta0: np.ndarray            # degrees, sorted (x)
    theta1: np.ndarray            # degrees, sorted (y)
    shape: np.ndarray             # (X, Y) "C", "S" or "" (no problem at that cell)
    count: np.ndarray             # (X, Y) feasible members, -1 where no problem
    energy: np.ndarray            # (X, Y) minimum energy, NaN where none
    alpha: float
    N: int


def problem_key(pb, *skip):
    """What a map groups problems by: every datum of the problem but `skip`."""
    d = {"alpha": pb.alpha, "N": pb.N, "theta0": pb.theta0, "theta1": pb.theta1,
         "start": (pb.x0, pb.y0), "end": (pb.x1, pb.y1)}
    return tuple(v for k, v in d.items() if k not in skip)


def design_grid(families) -> DesignGrid | None:
    """The (theta0, theta1) grid of the problems that share the first one's alpha, N and ends."""
    base = problem_key(families[0].problem, "theta0", "theta1")
    group = [f for f in families if problem_key(f.problem, "theta0", "theta1") == base]
    t0 = np.unique(np.round([math.degrees(f.problem.theta0) for f in group], 9))
    t1 = np.unique(np.round([math.degrees(f.problem.theta1) for f in group], 9))
    if len(t0) < 2 or len(t1) < 2:
        return None
    shape = np.full((len(t0), len(t1)), "", dtype=object)
    count = np.full((len(t0), len(t1)), -1)
    energy = np.full((len(t0), len(t1)), np.nan)
    for f in group:
        i = int(np.argmin(np.abs(t0 - math.degrees(f.problem.theta0))))
        j = int(np.argmin(np.abs(t1 - math.degrees(f.problem.theta1))))
        shape[i, j] = f.shape
        count[i, j] = len(feasible(f))
        if f.chosen is not None:
            energy[i, j] = f.chosen.energy
    pb = group[0].problem
    return DesignGrid(t0, t1, shape, count, energy, pb.alpha, pb.N)


def alpha_group(families) -> list:
    base = problem_key(families[0].problem, "alpha")
    return [f for f in families if problem_key(f.problem, "alpha") == base]


def design_cards(families, sweep_axes) -> list:
    cards = []
    if {"theta0", "theta1"} <= set(sweep_axes):
        g = design_grid(families)
        if g is not None:
            cards.append(("design", g, 2.3))
    if "alpha" in sweep_axes:
        from .param_map import alpha_map
        md = alpha_map(alpha_group(families))
        if md is not None:
            cards.append(("alpha", md, 1.35))
    return cards


def cell_at(ax: Axes, g: DesignGrid, x: float, y: float) -> tuple[float, float] | None:
    """The (theta0, theta1) of the design-space cell under the pixel (x, y), None outside."""
    if not ax.rect.contains(x, y):
        return None
    (a, b), (c, d) = ax.xlim, ax.ylim
    t0 = a + (x - ax.rect.x) / ax.rect.w * (b - a)
    t1 = c + (ax.rect.bottom - y) / ax.rect.h * (d - c)
    i = int(np.argmin(np.abs(g.theta0 - t0)))
    j = int(np.argmin(np.abs(g.theta1 - t1)))
    return float(g.theta0[i]), float(g.theta1[j])


def draw_design_card(cv: Canvas, cell: Rect, st: Style, kind: str, payload, mark=None) -> list:
    """Draw a scene-level card; returns the [(Axes, DesignGrid)] of its design-space maps.
    mark (theta0, theta1): the cell to frame (the live viewer's current problem)."""
    if kind == "alpha":
        body = draw_card(cv, cell, st, "\u03b1 sweep", "parameter map across the swept \u03b1")
        from .param_map import draw_map
        draw_map(cv, body, payload, st)
        return []
    g: DesignGrid = payload
    body = draw_card(cv, cell, st, "design space",
                 f"\u03b8\u2080 \u00d7 \u03b8\u2081 at \u03b1 = {fmt_alpha(g.alpha)}, N = {g.N}: which shape exists, "
                 f"how many, at what energy")
    left, right = body.split_h([1, 1], gap=st.px(4))
    axes = [_shape_map(cv, left, g, st), _energy_map(cv, right, g, st)]
    if mark is not None:
        for ax in axes:
            _frame_cell(cv, ax, g, mark, st)
    return [(ax, g) for ax in axes]


def _frame_cell(cv: Canvas, ax: Axes, g: DesignGrid, mark, st: Style):
    ex, ey = _edges(g.theta0), _edges(g.theta1)
    i = int(np.argmin(np.abs(g.theta0 - mark[0])))
    j = int(np.argmin(np.abs(g.theta1 - mark[1])))
    if abs(g.theta0[i] - mark[0]) > 1e-6 or abs(g.theta1[j] - mark[1]) > 1e-6:
        return
    x0, x1 = float(ax.x(ex[i])), float(ax.x(ex[i + 1]))
    y0, y1 = float(ax.y(ey[j + 1])), float(ax.y(ey[j]))
    cv.frame(x0, y0, x1 - x0, y1 - y0, P.INK, max(2.0, st.px(2.5)), OVER)


def _edges(v: np.ndarray) -> np.ndarray:
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _grid_axes(cv, rect, g, st, title, legend_w):
    cv.text(rect.x + st.px(8), rect.y + st.px(4), title, st.small, P.INK, "la", bold=True)
    plot = rect.inset(st.axis_left, st.small * 1.6 + st.px(10), st.px(10) + legend_w, st.axis_bottom)
    ex, ey = _edges(g.theta0), _edges(g.theta1)
    ax = Axes(plot, (ex[0], ex[-1]), (ey[0], ey[-1]))
    return ax, ex, ey


def _cells(cv, ax, ex, ey, colors, hatch_mask):
    for i in range(len(ex) - 1):
        for j in range(len(ey) - 1):
            x0, x1 = float(ax.x(ex[i])), float(ax.x(ex[i + 1]))
            y0, y1 = float(ax.y(ey[j + 1])), float(ax.y(ey[j]))
            cv.rect(x0, y0, x1 - x0, y1 - y0, colors[i][j], MAP)
            if hatch_mask[i, j]:
                cv.rect(x0, y0, x1 - x0, y1 - y0, P.HATCH, GRID, pattern=HATCH)


def _ticks(cv, ax, g, st):
    xt = nice_ticks(ax.xlim[0], ax.xlim[1], 6)
    yt = nice_ticks(ax.ylim[0], ax.ylim[1], 6)
    draw_axes(cv, ax, st, xt, yt, [fmt(v, 3) + "\u00b0" for v in xt], [fmt(v, 3) + "\u00b0" for v in yt],
              "\u03b8\u2080 (start tangent)", "\u03b8\u2081 (end tangent)", grid=False)


def _shape_map(cv, rect, g: DesignGrid, st: Style):
    lw = st.px(92)
    ax, ex, ey = _grid_axes(cv, rect, g, st, "shape and number of feasible dLAC", lw)
    none = (g.count <= 0)
    colors = [[None] * len(g.theta1) for _ in g.theta0]
    for i in range(len(g.theta0)):
        for j in range(len(g.theta1)):
            if g.count[i, j] <= 0:
                colors[i][j] = P.NONE
            else:
                base = np.asarray(P.SHAPE_S if g.shape[i, j] == "S" else P.SHAPE_C)[:3]
                fade = 0.55 / g.count[i, j]                      # more members: deeper tint
                colors[i][j] = P.rgba(base * (1 - fade) + fade)
    _cells(cv, ax, ex, ey, colors, none)
    cw = abs(float(ax.x(ex[1]) - ax.x(ex[0]))) if len(ex) > 1 else 0
    chh = abs(float(ax.y(ey[0]) - ax.y(ey[1]))) if len(ey) > 1 else 0
    if min(cw, chh) >= st.small * 1.3:
        for i, t0 in enumerate(g.theta0):
            for j, t1 in enumerate(g.theta1):
                if g.count[i, j] > 0:
                    cv.text(float(ax.x(t0)), float(ax.y(t1)), f"{g.shape[i, j]}{g.count[i, j]}",
                            st.small, P.INK, "mm")
    _ticks(cv, ax, g, st)
    x, y = ax.rect.right + st.px(12), ax.rect.y
    sz = st.small
    for label, col, hatch in (("C-shaped", P.SHAPE_C, False), ("S-shaped", P.SHAPE_S, False),
                              ("none", P.NONE, True)):
        cv.rect(x, y, sz, sz, col, OVER)
        if hatch:
            cv.rect(x, y, sz, sz, P.HATCH, OVER, pattern=HATCH)
        cv.frame(x, y, sz, sz, P.BORDER, 1.0, OVER)
        cv.text(x + sz + st.px(5), y + sz / 2, label, st.small, P.INK_SOFT, "lm")
        y += sz * 1.5
    cv.text(x, y + st.px(4), "label: shape +", st.small, P.INK_SOFT, "la")
    cv.text(x, y + st.px(4) + sz * 1.3, "feasible count", st.small, P.INK_SOFT, "la")
    return ax


def _energy_map(cv, rect, g: DesignGrid, st: Style):
    lw = st.px(70)
    ax, ex, ey = _grid_axes(cv, rect, g, st, "minimum energy (89) of the chosen dLAC", lw)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.log10(np.maximum(g.energy - 2.0 * g.N, EXCESS_FLOOR))
    fin = v[np.isfinite(g.energy)]
    lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (0.0, 1.0)
    if hi <= lo:
        lo, hi = lo - 0.5, lo + 0.5
    colors = [[P.NONE if not np.isfinite(g.energy[i, j]) else P.rgba(P.energy_color((v[i, j] - lo) / (hi - lo)))
               for j in range(len(g.theta1))] for i in range(len(g.theta0))]
    _cells(cv, ax, ex, ey, colors, ~np.isfinite(g.energy))
    _ticks(cv, ax, g, st)
    bar = Rect(ax.rect.right + st.px(12), ax.rect.y + st.small, st.px(16), ax.rect.h * 0.6)
    colorbar(cv, bar, st, [P.energy_color(np.linspace(0, 1, 64))], lo, hi, [""], "",
             tick_fmt=lambda t: fmt(t, 2))
    cv.text(bar.x, bar.bottom + st.px(6), "log\u2081\u2080(E \u2212 2N)", st.small, P.INK_SOFT, "la")
    return ax
