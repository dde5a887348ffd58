"""Scene-level maps, with --map: the design map over (theta0, theta1) at fixed alpha, N and
ends (which shape exists, how many feasible dLAC, the chosen member's energy (89), and for a
problem without one the status that says why, in distinct colours), and the (alpha, delta)
map of an alpha sweep.  A design map comes from the cells of a scene's theta0 x theta1 sweep
(design_grid) or from a grid solved as one batch (explorer.pipeline.design, DesignGrid.of):
`dlac render --map --resolution R` and the live map of `dlac view`.  The cells are drawn as
one image (a 256 x 256 map is 65 536 cells)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kernels.status import STATUS_NAMES

from ..pipeline.batch import SHAPE_S
from . import palette as P
from .canvas import GRID, HATCH, MAP, OVER, Canvas
from .curve_panel import EXCESS_FLOOR, feasible
from .layout import Axes, Rect, fmt, fmt_alpha, nice_ticks
from .param_map import alpha_map, draw_map
from .plot import colorbar, draw_axes, draw_card
from .style import Style

# why a problem has no feasible member (its sweep row's status), in the legend's words
WHY_LABEL = {"no_candidate": "no n inside (85)", "no_root": "no root of (80)/(72)",
             "z_nonpositive": "z \u2264 0 (79)", "q0_nonpositive": "q\u2080 \u2264 0 (71)",
             "non_finite": "overflow (float64)", "straight_segment": "straight segment",
             "violates_83": "only violating (83)", "violates_84": "only violating (84)"}
HATCH_CELLS = 2000           # hatch the cells without a member where the grid has at most this many


@dataclass
class DesignGrid:
    theta0: np.ndarray            # degrees, sorted (x)
    theta1: np.ndarray            # degrees, sorted (y)
    shape: np.ndarray             # (X, Y) "C", "S" or "" (no problem at that cell)
    count: np.ndarray             # (X, Y) feasible members, -1 where no problem
    energy: np.ndarray            # (X, Y) the chosen member's energy, NaN where none
    alpha: float
    N: int
    status: np.ndarray | None = None   # (X, Y) status names: "ok", or why none ("" no problem)
    excess: np.ndarray | None = None   # (X, Y) energy - 2N without cancellation, NaN where none
    n: np.ndarray | None = None        # (X, Y) the chosen member's inflection edge n (S), -1 otherwise
    ends: tuple = ((0.0, 0.0), (1.0, 0.0))
    _images: dict = field(default_factory=dict, repr=False)   # the drawn images (and legend), made once

    @classmethod
    def of(cls, cells) -> "DesignGrid":
        """From explorer.pipeline.design.Cells (a grid solved as one batch)."""
        names = np.array(STATUS_NAMES, dtype=object)
        is_s = np.asarray(cells.shape == SHAPE_S, bool)
        g = cls(cells.theta0, cells.theta1, np.where(is_s, "S", "C").astype(object),
                cells.count, cells.energy, cells.alpha, cells.N, names[cells.status], cells.excess,
                cells.n, (cells.start, cells.end))
        # what _is_s and _why_codes would find in the names, from the status and shape codes
        index = {k: i for i, k in enumerate(P.WHY_NONE)}
        why = np.asarray([index.get(k, -1) for k in STATUS_NAMES], np.int64)
        codes = np.where(np.asarray(cells.count) <= 0, why[np.asarray(cells.status)], -1)
        g._images.update(is_s=is_s, why_codes=codes)
        return g

    def cell(self, i: int, j: int) -> dict:
        """The numbers of cell (i, j): what the live viewer's hover shows."""
        e = float(self.energy[i, j])
        return {"theta0": float(self.theta0[i]), "theta1": float(self.theta1[j]), "alpha": self.alpha,
                "N": self.N, "shape": str(self.shape[i, j]), "count": int(self.count[i, j]),
                "status": str(self.status[i, j]) if self.status is not None else "",
                "energy": e if math.isfinite(e) else None,
                "n": int(self.n[i, j]) if self.n is not None and self.n[i, j] >= 0 else None}

    def cell_text(self, i: int, j: int) -> str:
        c = self.cell(i, j)
        head = f"\u03b8\u2080 = {fmt(c['theta0'], 4)}\u00b0, \u03b8\u2081 = {fmt(c['theta1'], 4)}\u00b0: {c['shape']}-shaped"
        if c["count"] > 0:
            what = f"n = {c['n']}, " if c["n"] is not None else ""
            return f"{head}, {c['count']} feasible, chosen {what}E = {fmt(c['energy'], 6)}"
        return f"{head}, none: {WHY_LABEL.get(c['status'], c['status'])}"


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
    status = np.full((len(t0), len(t1)), "", dtype=object)
    count = np.full((len(t0), len(t1)), -1)
    energy = np.full((len(t0), len(t1)), np.nan)
    for f in group:
        i = int(np.argmin(np.abs(t0 - math.degrees(f.problem.theta0))))
        j = int(np.argmin(np.abs(t1 - math.degrees(f.problem.theta1))))
        shape[i, j] = f.shape
        count[i, j] = len(feasible(f))
        status[i, j] = "ok" if count[i, j] else _why(f)
        if f.chosen is not None:
            energy[i, j] = f.chosen.energy
    pb = group[0].problem
    return DesignGrid(t0, t1, shape, count, energy, pb.alpha, pb.N, status,
                      ends=((pb.x0, pb.y0), (pb.x1, pb.y1)))


def _why(f) -> str:
    """A family without a feasible member: the status of its rejected candidates (the most
    frequent), no_candidate where it has none."""
    counts = {k: v for k, v in f.status_counts().items() if k != "ok"}
    return max(counts, key=counts.get) if counts else ("no_candidate" if f.shape == "S" else "no_root")


def alpha_group(families) -> list:
    base = problem_key(families[0].problem, "alpha")
    return [f for f in families if problem_key(f.problem, "alpha") == base]


def design_cards(families, sweep_axes, grid: DesignGrid | None = None) -> list:
    """The scene-level cards: the design map (grid, where given, else the sweep's own cells)
    and the alpha sweep's map."""
    cards = []
    if grid is not None:
        cards.append(("design", grid, 2.3))
    elif {"theta0", "theta1"} <= set(sweep_axes) and families:
        g = design_grid(families)
        if g is not None:
            cards.append(("design", g, 2.3))
    if "alpha" in sweep_axes and families:
        md = alpha_map(alpha_group(families))
        if md is not None:
            cards.append(("alpha", md, 1.35))
    return cards


def cell_index(ax: Axes, g: DesignGrid, x: float, y: float) -> tuple[int, int] | None:
    """The (i, j) of the design-map cell under the pixel (x, y), None outside."""
    if not ax.rect.contains(x, y):
        return None
    (a, b), (c, d) = ax.xlim, ax.ylim
    t0 = a + (x - ax.rect.x) / ax.rect.w * (b - a)
    t1 = c + (ax.rect.bottom - y) / ax.rect.h * (d - c)
    return int(np.argmin(np.abs(g.theta0 - t0))), int(np.argmin(np.abs(g.theta1 - t1)))


def cell_at(ax: Axes, g: DesignGrid, x: float, y: float) -> tuple[float, float] | None:
    """The (theta0, theta1) of the design-space cell under the pixel (x, y), None outside."""
    ij = cell_index(ax, g, x, y)
    return None if ij is None else (float(g.theta0[ij[0]]), float(g.theta1[ij[1]]))


def draw_design_card(cv: Canvas, cell: Rect, st: Style, kind: str, payload, mark=None) -> list:
    """Draw a scene-level card; returns the [(Axes, DesignGrid)] of its design-space maps.
    mark (theta0, theta1): the cell to frame (the live viewer's current problem)."""
    if kind == "alpha":
        body = draw_card(cv, cell, st, "\u03b1 sweep", "parameter map across the swept \u03b1")
        draw_map(cv, body, payload, st)
        return []
    g: DesignGrid = payload
    (x0, y0), (x1, y1) = g.ends
    body = draw_card(cv, cell, st, "design space",
                     f"\u03b8\u2080 \u00d7 \u03b8\u2081 ({len(g.theta0)} \u00d7 {len(g.theta1)}) at "
                     f"\u03b1 = {fmt_alpha(g.alpha)}, N = {g.N}, ({fmt(x0, 3)}, {fmt(y0, 3)}) \u2192 "
                     f"({fmt(x1, 3)}, {fmt(y1, 3)}): which shape, how many, at what energy, or why none")
    left, right = body.split_h([1, 1], gap=st.px(4))
    axes = [_shape_map(cv, left, g, st), _energy_map(cv, right, g, st)]
    if mark is not None:
        for ax in axes:
            _frame_cell(cv, ax, g, mark, st)
    return [(ax, g) for ax in axes]


def _frame_cell(cv: Canvas, ax: Axes, g: DesignGrid, mark, st: Style):
    ex, ey = _edges(g.theta0), _edges(g.theta1)
    i, j = int(np.searchsorted(ex, mark[0])) - 1, int(np.searchsorted(ey, mark[1])) - 1
    if not (0 <= i < len(g.theta0) and 0 <= j < len(g.theta1)):      # off the map: no frame
        return
    x0, x1 = float(ax.x(ex[i])), float(ax.x(ex[i + 1]))
    y0, y1 = float(ax.y(ey[j + 1])), float(ax.y(ey[j]))
    w = max(2.0, st.px(2.5))
    grow = max(0.0, 3 * w - (x1 - x0)) / 2                 # a tiny cell: a frame still visible
    cv.frame(x0 - grow, y0 - grow, x1 - x0 + 2 * grow, y1 - y0 + 2 * grow, P.INK, w, OVER)


def _edges(v: np.ndarray) -> np.ndarray:
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _grid_axes(cv, rect, g, st, title, legend_w):
    cv.text(rect.x + st.px(8), rect.y + st.px(4), title, st.small, P.INK, "la", bold=True)
    plot = rect.inset(st.axis_left, st.small * 1.6 + st.px(10), st.px(10) + legend_w, st.axis_bottom)
    ex, ey = _edges(g.theta0), _edges(g.theta1)
    ax = Axes(plot, (ex[0], ex[-1]), (ey[0], ey[-1]))
    return ax, ex, ey


def _why_codes(g: DesignGrid) -> np.ndarray:
    """Per cell the index of its status in P.WHY_NONE (-1: ok, or a status without a colour), once
    a grid (its images' cache): the status names compared once per distinct name, not per colour."""
    codes = g._images.get("why_codes")
    if codes is None:
        codes = np.full(g.count.shape, -1, np.int64)
        if g.status is not None:
            none = np.flatnonzero(g.count.ravel() <= 0)
            u, inv = np.unique(np.asarray(g.status, object).ravel()[none].astype(str), return_inverse=True)
            index = {k: i for i, k in enumerate(P.WHY_NONE)}
            codes.ravel()[none] = np.asarray([index.get(k, -1) for k in u], np.int64)[inv] if len(u) else -1
        g._images["why_codes"] = codes
    return codes


_WHY_RGB = np.asarray([c[:3] for c in P.WHY_NONE.values()])


def _status_rgb(g: DesignGrid, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """rgb with the cells without a feasible member in their status colour; (rgb, mask)."""
    none = g.count <= 0
    if g.status is None:
        rgb[none] = P.NONE[:3]
        return rgb, none
    codes = _why_codes(g)
    coloured = codes >= 0
    rgb[coloured] = _WHY_RGB[codes[coloured]]
    rgb[g.count < 0] = P.NONE[:3]
    return rgb, none


def _is_s(g: DesignGrid) -> np.ndarray:
    """(X, Y) bool: the S-shaped cells (compared once a grid; the shapes are Python strings)."""
    m = g._images.get("is_s")
    if m is None:
        m = g._images["is_s"] = np.asarray(g.shape == "S", bool)
    return m


COUNT_PALETTE = 4096      # counts spanning at most this many values: the count image as a palette


def _count_cells(g: DesignGrid):
    """The shape-and-count map's cell colours: count_rgb with the status colours (_status_rgb),
    as a palette ((K, 3) colours, (X, Y) indices) where the counts span at most COUNT_PALETTE
    values, else as (X, Y, 3) colours.  The palette holds count_rgb and _status_rgb of each
    (shape, count, status) once: the same arithmetic on the same numbers, so the same colours."""
    count = np.asarray(g.count)
    lo, hi = (int(count.min()), int(count.max())) if count.size else (0, 0)
    if hi - lo + 1 > COUNT_PALETTE:
        return _status_rgb(g, count_rgb(g.shape, count))[0]
    span = hi - lo + 1
    codes = _why_codes(g) if g.status is not None else np.full(count.shape, -1, np.int64)
    cell = ((codes + 1) * 2 + _is_s(g)) * span + (count - lo)       # (status, shape, count) of each cell
    used = np.flatnonzero(np.bincount(cell.ravel()))
    remap = np.zeros(int(used[-1]) + 1 if used.size else 1, np.int64)
    remap[used] = np.arange(len(used))
    index = remap[cell]
    u_count = used % span + lo
    u_s = (used // span) % 2 == 1
    u_code = used // (2 * span) - 1
    lut = count_rgb(np.where(u_s, "S", "C"), u_count)
    pal = DesignGrid(np.zeros(1), np.zeros(1), None, u_count, None, g.alpha, g.N,
                     g.status if g.status is None else np.zeros(len(used)))
    pal._images["why_codes"] = u_code
    return _status_rgb(pal, lut)[0], index


def _cells(cv, ax, ex, ey, g: DesignGrid, make_rgb, key: str):
    """The cell colours (make_rgb(), once a grid) as one image over the cells' edges (resampled
    where the grid is not even, so that each cell keeps its own width), hatched where no member
    on a small grid.  make_rgb returns the (X, Y, 3) colours, or a palette: (K, 3) colours and
    the (X, Y) index of each cell's (the live map's count image: a few dozen colours, each
    rounded to bytes once instead of once a cell)."""
    img = g._images.get(key)
    if img is None:
        made = make_rgb()
        lut, rgb = made if isinstance(made, tuple) else (None, made)
        even = (np.allclose(np.diff(ex), ex[1] - ex[0], rtol=1e-6) and
                np.allclose(np.diff(ey), ey[1] - ey[0], rtol=1e-6))
        if not even:
            xs = np.linspace(ex[0], ex[-1], 512, endpoint=False) + (ex[-1] - ex[0]) / 1024
            ys = np.linspace(ey[0], ey[-1], 512, endpoint=False) + (ey[-1] - ey[0]) / 1024
            ii = np.clip(np.searchsorted(ex, xs) - 1, 0, len(ex) - 2)
            jj = np.clip(np.searchsorted(ey, ys) - 1, 0, len(ey) - 2)
            rgb = rgb[ii][:, jj]
        if lut is None:                  # (Y, X), rows top-down: the bytes made in the cells' own
            u8 = P.to_u8(rgb)            # order (one pass over contiguous colours), then moved
            img = np.empty((u8.shape[1], u8.shape[0], 4), np.uint8)
            img[..., :3] = np.transpose(u8, (1, 0, 2))[::-1]
            img[..., 3] = 255
        else:
            img = _rgba_u8(P.to_u8(lut))[np.transpose(rgb)[::-1]]
        g._images[key] = img
    r = ax.rect
    cv.image(r.x, r.y, r.w, r.h, img, MAP)
    if g.count.size <= HATCH_CELLS:
        for i, j in zip(*np.nonzero(g.count <= 0)):
            x0, x1 = float(ax.x(ex[i])), float(ax.x(ex[i + 1]))
            y0, y1 = float(ax.y(ey[j + 1])), float(ax.y(ey[j]))
            cv.rect(x0, y0, x1 - x0, y1 - y0, P.HATCH, GRID, pattern=HATCH)


def _rgba_u8(u8: np.ndarray) -> np.ndarray:
    """(..., 3) bytes with an opaque alpha channel."""
    return np.concatenate([u8, np.full(u8.shape[:-1] + (1,), 255, np.uint8)], axis=-1)


def _ticks(cv, ax, g, st):
    xt = nice_ticks(ax.xlim[0], ax.xlim[1], 6)
    yt = nice_ticks(ax.ylim[0], ax.ylim[1], 6)
    draw_axes(cv, ax, st, xt, yt, [fmt(v, 3) + "\u00b0" for v in xt], [fmt(v, 3) + "\u00b0" for v in yt],
              "\u03b8\u2080 (start tangent)", "\u03b8\u2081 (end tangent)", grid=False)


def count_rgb(shape: np.ndarray, count: np.ndarray) -> np.ndarray:
    """A cell's colour by its shape (hue) and feasible members (depth: more members, deeper)."""
    base = np.where((shape == "S")[..., None], np.asarray(P.SHAPE_S[:3]), np.asarray(P.SHAPE_C[:3]))
    with np.errstate(divide="ignore", invalid="ignore"):
        fade = np.where(count > 0, 0.55 / np.maximum(count, 1), 0.0)[..., None]
    return base * (1 - fade) + fade


def _why_legend(cv, x, y, g: DesignGrid, st: Style) -> float:
    """The status colours of the cells without a member (those present), from y down."""
    sz = st.small
    present = g._images.get("why")
    if present is None:                                  # (made once a grid, as its images)
        none = g.count == 0
        here = set(np.unique(_why_codes(g)[none]).tolist()) if g.status is not None else set()
        present = [k for i, k in enumerate(P.WHY_NONE) if i in here]
        if g.status is None and np.any(none):
            present = ["none"]
        g._images["why"] = present
    if present:
        cv.text(x, y, "no feasible dLAC:", st.small, P.INK_SOFT, "la")
        y += sz * 1.4
    for k in present:
        cv.rect(x, y, sz, sz, P.WHY_NONE.get(k, P.NONE), OVER)
        cv.frame(x, y, sz, sz, P.BORDER, 1.0, OVER)
        cv.text(x + sz + st.px(5), y + sz / 2, WHY_LABEL.get(k, k), st.small, P.INK_SOFT, "lm")
        y += sz * 1.45
    return y


def _shape_map(cv, rect, g: DesignGrid, st: Style):
    lw = st.px(118)
    ax, ex, ey = _grid_axes(cv, rect, g, st, "shape and number of feasible dLAC", lw)
    _cells(cv, ax, ex, ey, g, lambda: _count_cells(g), "count")
    cw = abs(float(ax.x(ex[1]) - ax.x(ex[0]))) if len(ex) > 1 else 0
    chh = abs(float(ax.y(ey[0]) - ax.y(ey[1]))) if len(ey) > 1 else 0
    if min(cw, chh) >= st.small * 1.3:
        for i, t0 in enumerate(g.theta0):
            for j, t1 in enumerate(g.theta1):
                if g.count[i, j] > 0:
                    cv.text(float(ax.x(t0)), float(ax.y(t1)), f"{g.shape[i, j]}{g.count[i, j]}",
                            st.small, P.INK, "mm")
    _ticks(cv, ax, g, st)
    top = int(max(2, np.max(g.count, initial=1)))
    k = np.linspace(1, top, 64)
    bar = Rect(ax.rect.right + st.px(12), ax.rect.y + st.small * 1.2, st.px(24), ax.rect.h * 0.42)
    colorbar(cv, bar, st, [count_rgb(np.full(64, "C"), k), count_rgb(np.full(64, "S"), k)], 1, top,
             ["C", "S"], "", tick_fmt=lambda t: fmt(t, 3))
    cv.text(bar.x, bar.bottom + st.px(6), "feasible members", st.small, P.INK_SOFT, "la")
    cv.text(bar.x, bar.bottom + st.px(6) + st.small * 1.3, "(count)", st.small, P.INK_SOFT, "la")
    _why_legend(cv, bar.x, bar.bottom + st.px(12) + st.small * 2.8, g, st)
    return ax


def _energy_map(cv, rect, g: DesignGrid, st: Style):
    lw = st.px(118)
    ax, ex, ey = _grid_axes(cv, rect, g, st, "energy (89) of the chosen dLAC", lw)
    lims = g._images.get("limits")
    if lims is None:
        exc = g.excess if g.excess is not None else g.energy - 2.0 * g.N
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.log10(np.maximum(exc, EXCESS_FLOOR))                 # log10 of the energy excess
        fin = v[np.isfinite(g.energy)]
        lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (0.0, 1.0)
        if hi <= lo:
            lo, hi = lo - 0.5, lo + 0.5
        lims = g._images["limits"] = (v, lo, hi)
    v, lo, hi = lims

    def rgb():                       # (the cells without an energy set in place: np.where's
        c = P.energy_color(np.nan_to_num((v - lo) / (hi - lo), nan=0.0))   # broadcast is slow)
        c[~np.isfinite(g.energy)] = P.NONE[:3]
        return _status_rgb(g, c)[0]
    _cells(cv, ax, ex, ey, g, rgb, "energy")
    _ticks(cv, ax, g, st)
    bar = Rect(ax.rect.right + st.px(12), ax.rect.y + st.small * 1.2, st.px(16), ax.rect.h * 0.42)
    colorbar(cv, bar, st, [P.energy_color(np.linspace(0, 1, 64))], lo, hi, [""], "",
             tick_fmt=lambda t: fmt(t, 2))
    cv.text(bar.x, bar.bottom + st.px(6), "log\u2081\u2080(E \u2212 2N)", st.small, P.INK_SOFT, "la")
    cv.text(bar.x, bar.bottom + st.px(6) + st.small * 1.3, "energy excess", st.small, P.INK_SOFT, "la")
    _why_legend(cv, bar.x, bar.bottom + st.px(12) + st.small * 2.8, g, st)
    return ax
