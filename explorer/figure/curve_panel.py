"""The family panel: every feasible member thin and coloured by energy, the chosen one bold in
Fig. 11's colours (inflection edge red, negative turning green, positive blue), its vertices,
the chord, the end tangents as arrows, an optional curvature comb, and a legend."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import palette as P
from .canvas import CHOSEN, CURVES, GRID, MARKS, OVER, TOP, Canvas
from .layout import Rect, View, bounds, fmt, nice_step
from .style import Style

MAX_LEGEND = 9
EXCESS_FLOOR = 1e-6       # E - 2N vanishes for the symmetric C-shaped dLAC (s = 0)
TANGENT_LENGTH = 0.11     # of the chord: the drawn end tangents (and the viewer's tangent handles)
HANDLES = ("start", "end", "theta0", "theta1")


@dataclass
class CurvePanel:
    """What the live viewer needs to map the mouse to the panel."""
    rect: Rect
    view: View
    members: list[tuple[int, np.ndarray]] = field(default_factory=list)   # (solution index, px)
    handles: dict[str, np.ndarray] = field(default_factory=dict)          # HANDLES -> px


def feasible(family) -> list[int]:
    """Indices of the ok members, by increasing energy."""
    ok = [i for i, s in enumerate(family.solutions) if s.status == "ok"]
    return sorted(ok, key=lambda i: (family.solutions[i].energy, i))


def flagged(family) -> list[int]:
    """Indices of the members kept although they violate (83)/(84) (--include-rejected, Fig. 10),
    or are C members of inflecting data (status inflecting, docs/two_sided_s.md (116))."""
    return [i for i, s in enumerate(family.solutions) if s.status != "ok"]


def energy_excess(sol, N: int) -> float:
    """E - 2N > 0: (89) and its C analogue are 2N plus a positive term."""
    return max(sol.energy - 2.0 * N, EXCESS_FLOOR)


def member_colors(family, order: list[int]) -> dict[int, np.ndarray]:
    """Plasma by log(E - 2N) across the family: low energy violet, high amber."""
    if not order:
        return {}
    N = family.problem.N
    v = np.array([math.log10(energy_excess(family.solutions[i], N)) for i in order])
    span = v.max() - v.min()
    t = (v - v.min()) / span if span > 0 else np.zeros_like(v)
    return dict(zip(order, P.energy_color(t)))


def segment_colors(sol) -> np.ndarray:
    """Fig. 11: per segment k = 0..N, red on the inflection edge, else by the sign of turning."""
    N = len(sol.q) - 1
    cols = np.empty((N + 1, 4))
    if sol.shape == "S":
        k = np.arange(N + 1)
        left_sign = np.sign(sol.turning[0])           # turning at vertices 1..n (left of the edge)
        right_sign = np.sign(sol.turning[-1])
        for mask, sg in ((k < sol.n, left_sign), (k > sol.n, right_sign)):
            cols[mask] = P.NEGATIVE if sg < 0 else P.POSITIVE
        cols[sol.n] = P.INFLECTION
    else:
        cols[:] = P.NEGATIVE if np.sign(sol.turning[0]) < 0 else P.POSITIVE
    return cols


def comb_tips(sol, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Comb of Remark 5.1: at the midpoint of segment k, where the circle of radius
    (q_k/2) cot(kappa/2) touches it, a normal spike of length proportional to the discrete
    curvature (2/q_k) tan(kappa/2), drawn away from the centre of curvature.  `length` is the
    longest spike (world units).  Returns (bases, tips), (N + 1, 2) each."""
    v = sol.vertices
    d = v[1:] - v[:-1]
    h = np.hypot(d[:, 0], d[:, 1])
    t = d / np.where(h > 0, h, 1.0)[:, None]          # unit tangents at any scale (chords of 1e-300 too)
    left = np.stack([-t[:, 1], t[:, 0]], axis=1)
    k = np.asarray(sol.curvature, float)
    kmax = np.max(np.abs(k)) if len(k) else 0.0
    rel = k / kmax if kmax > 0 and np.isfinite(kmax) else np.zeros_like(k)     # in [-1, 1]: no overflow
    base = 0.5 * v[1:] + 0.5 * v[:-1]
    return base, base - left * (rel * length)[:, None]


def tangent_arrows(family, length: float):
    """World (tail, head) of the end tangents in the direction of travel: the start tangent
    arrives at the start point, the end tangent leaves the end point (neither hides the curve)."""
    pb = family.problem
    s, e = np.array([pb.x0, pb.y0]), np.array([pb.x1, pb.y1])
    u0 = np.array([math.cos(pb.theta0), math.sin(pb.theta0)])
    u1 = np.array([math.cos(pb.theta1), math.sin(pb.theta1)])
    return (s - length * u0, s), (e, e + length * u1)


def _legend_rows(family, order, highlight, digits: int = 4):
    rows = []
    bad = flagged(family)
    sep = "   " if digits >= 4 else "  "
    for i in order[:MAX_LEGEND]:
        s = family.solutions[i]
        if s.two_sided:                              # docs/two_sided_s.md: delta is delta_L
            label = f"two-sided n = {s.n}{sep}E = {fmt(s.energy, digits + 1)}"
        elif s.shape == "S":
            label = f"n = {s.n}{sep}\u03b4 = {fmt(s.delta, digits)}{sep}E = {fmt(s.energy, digits + 1)}"
        else:
            label = f"\u03b2 = {fmt(s.beta, digits)}{sep}E = {fmt(s.energy, digits + 1)}"
        rows.append((i, label, i == highlight))
    if len(order) > MAX_LEGEND:
        rows.append((None, f"\u2026 {len(order) - MAX_LEGEND} more", False))
    inflecting = [i for i in bad if family.solutions[i].status == "inflecting"]
    if inflecting:                                   # C members of data whose smooth LAC inflects (116)
        rows.append((None, f"{len(inflecting)} C, smooth LAC inflects: dashed red", False))
    if len(bad) > len(inflecting):
        rows.append((None, f"{len(bad) - len(inflecting)} violating (83)/(84): dashed red", False))
    return rows


def _legend_size(cv, rows, st, header, fs, chosen_label):
    sw = st.px(22)
    widths = [cv.text_size(header, fs, True)[0]]
    widths += [sw + st.px(6) + cv.text_size(lab + ("   " + chosen_label if hl else ""), fs, hl)[0]
               for _, lab, hl in rows]
    line = round(fs * 1.45)
    return max(widths) + st.px(16), line * (len(rows) + 1) + st.px(10), line


def fit_legend(cv, family, order, highlight, st, plot_w, chosen_label):
    """Legend rows, font size and box that fit the panel: fewer digits, then a smaller font."""
    n = len(order)
    for digits, fs, header, label in (
            (4, st.small, f"{n} feasible \u00b7 coloured by energy" + (" (89)" if family.shape == "S" else ""),
             chosen_label),
            (3, st.small, f"{n} feasible, by energy", chosen_label),
            (3, st.small - 1, f"{n} feasible", ""),
            (3, max(7, st.small - 2), f"{n} feasible", ""),
            (2, max(7, st.small - 3), f"{n} feasible", "")):
        rows = _legend_rows(family, order, highlight, digits)
        lw, lh, line = _legend_size(cv, rows, st, header, fs, label)
        if lw <= plot_w * 0.92:
            break
    return rows, fs, header, label, lw, lh, line


def _swatch_colors(sol) -> list:
    """The chosen member's swatch: its own colours in order along the curve."""
    c = segment_colors(sol)
    return [c[0], c[sol.n], c[-1]] if sol.shape == "S" else [c[0]] * 3


def _draw_legend(cv, box: Rect, rows, colors, st, header, line, chosen_label, fs, chosen_sol=None):
    cv.rect(box.x, box.y, box.w, box.h, (1, 1, 1, 0.92), OVER)
    cv.frame(box.x, box.y, box.w, box.h, P.BORDER, 1.0, OVER)
    x0, y = box.x + st.px(8), box.y + st.px(5)
    cv.text(x0, y, header, fs, P.INK, "la", bold=True)
    sw = st.px(22)
    swatches = []              # (ax, ay, bx, by, half width, r, g, b, a): one segments call for all
    for i, label, hl in rows:
        y += line
        cy = y + line * 0.42
        if i is not None:
            if hl:   # the chosen member's swatch shows its Fig. 11 colours
                xs = np.linspace(x0, x0 + sw, 4)
                for (a, b), c in zip(zip(xs[:-1], xs[1:]), _swatch_colors(chosen_sol)):
                    swatches.append((a, cy, b, cy, 0.5 * (st.bold * 0.8), *_rgba4(c)))
            else:
                swatches.append((x0, cy, x0 + sw, cy, 0.5 * (st.thin * 1.6), *P.rgba(colors[i])))
        cv.text(x0 + sw + st.px(6), y, label, fs, P.INK if i is not None else P.INK_SOFT, "la", bold=hl)
        if hl and chosen_label:
            w = cv.text_size(label, fs, True)[0]
            cv.text(x0 + sw + st.px(6) + w, y, "   " + chosen_label, fs, P.INK_SOFT, "la")
    if swatches:         # the rows cv.segments would give each swatch, in the same order (TOP, no clip)
        cv.line_rows(np.array(swatches), TOP)


def _median(x: np.ndarray) -> float:
    """np.median of a 1-D array (the middle of a partition; of two, their mean (a + b) / 2 as
    numpy's mean rounds it) without its general-axis set-up."""
    n = len(x)
    if n == 0 or np.isnan(x).any():
        return float(np.median(x))
    part = np.partition(x, [(n - 1) // 2, n // 2])
    return float(part[n // 2]) if n % 2 else float((part[(n - 1) // 2] + part[n // 2]) / 2)


def _rgba4(c) -> tuple:
    c = [float(v) for v in np.asarray(c, float)]
    return tuple(c) if len(c) == 4 else (*c, 1.0)


def _points_in(pts: np.ndarray, r: Rect) -> int:
    if len(pts) == 0:
        return 0
    return int(np.sum((pts[:, 0] >= r.x) & (pts[:, 0] <= r.right) & (pts[:, 1] >= r.y) & (pts[:, 1] <= r.bottom)))


def _points_in_each(pts: np.ndarray, rects: list) -> list[int]:
    """[_points_in(pts, r) for r in rects], each column range and row range tested once (the
    legend's four corners share two of each)."""
    if len(pts) == 0:
        return [0] * len(rects)
    x, y = pts[:, 0], pts[:, 1]
    xs, ys = {}, {}
    out = []
    for r in rects:
        kx, ky = (r.x, r.right), (r.y, r.bottom)
        if kx not in xs:
            xs[kx] = (x >= r.x) & (x <= r.right)
        if ky not in ys:
            ys[ky] = (y >= r.y) & (y <= r.bottom)
        out.append(int(np.count_nonzero(xs[kx] & ys[ky])))
    return out


SIMPLIFY_WINDOW = 8       # segments per window of the polyline simplification
SIMPLIFY_MAX_PX = 24.0    # no simplified segment longer than this


def _run_sums(a: np.ndarray, k: int, count: int) -> np.ndarray:
    """a.reshape(M, -1, k)[:, :, :count].sum(axis=2) (count <= k) with the same bits, from k
    strided views instead of numpy's reduction over a short axis (its set-up per output is most
    of the time here): numpy sums fewer than 8 numbers one after another and 8 as the tree
    ((a0 + a1) + (a2 + a3)) + ((a4 + a5) + (a6 + a7)) (its pairwise sum's 8 accumulators);
    tests/test_figure_simplify.py checks both orders against numpy's own sum."""
    v = a.reshape(a.shape[0], -1, k)
    c = [v[:, :, i] for i in range(count)]
    if count == 8:
        return ((c[0] + c[1]) + (c[2] + c[3])) + ((c[4] + c[5]) + (c[6] + c[7]))
    out = c[0].copy()
    for x in c[1:]:
        out += x
    return out


def _wrap_pi(y: np.ndarray) -> np.ndarray:
    """y % (2 pi) for y in [-2 pi, 4 pi), the same bits as numpy's remainder (fmod, then + 2 pi
    where negative; y - 2 pi is exact on [2 pi, 4 pi), Sterbenz) without its division."""
    c = 2 * np.pi
    return np.where(y < 0, y + c, np.where(y >= c, y - c, y))


def _keep_masks(px: np.ndarray, tol: float) -> np.ndarray:
    """(M, P) bool: the vertices simplify_polyline keeps of each polyline of px (M, P, 2)."""
    M, P = px.shape[:2]
    S = P - 1
    d = np.diff(px, axis=1)
    L = np.hypot(d[..., 0], d[..., 1])                                   # (M, S)
    heading = np.arctan2(d[..., 1], d[..., 0])                           # in [-pi, pi]
    phi = np.abs(_wrap_pi(np.diff(heading, axis=1) + np.pi) - np.pi)     # at vertices 1..S-1
    W = SIMPLIFY_WINDOW
    nw = -(-S // W)
    Lp = np.zeros((M, nw * W))
    Lp[:, :S] = L
    turn = np.zeros((M, nw * W))                    # turn[j]: at the vertex after segment j
    turn[:, :S - 1] = phi
    stride = np.ones((M, nw), np.int64)
    for k in (2, 4, 8):
        Lk = _run_sums(Lp, k, k)
        Tk = _run_sums(turn, k, k - 1)                                   # turning inside a run of k
        ok = (Lk * Tk / 4.0 <= tol) & (Lk <= SIMPLIFY_MAX_PX)            # deviation from the chord
        runs = ok.reshape(M, nw, W // k)
        ok_w = runs[:, :, 0].copy()                                      # .all(axis=2), by views
        for r in range(1, W // k):
            ok_w &= runs[:, :, r]
        stride = np.where(ok_w, k, stride)
    j = np.arange(P)
    w = np.minimum(j // W, nw - 1)
    keep = (j % W) % stride[:, w] == 0
    keep[:, -1] = True
    return keep


def simplify_polyline(px: np.ndarray, tol: float) -> np.ndarray:
    """The vertices of a smooth polyline that keep it within about tol pixels: in each window of
    8 segments, every k-th vertex (k = 8, 4, 2 or 1, the largest for which a chord over k
    segments of total length Ls turning by Phi inside deviates by Ls Phi / 4 <= tol, and is at
    most 24 px long); the ends are kept."""
    if tol <= 0 or len(px) < 4:
        return px
    return px[_keep_masks(px[None], tol)[0]]


def _densify(px: np.ndarray, step: float = 4.0) -> np.ndarray:
    """Points every ~step pixels along a polyline (for legend-overlap tests): the first point,
    then n = max(1, floor(|b - a| / step)) points a + (b - a) k / n, k = 1..n, on each segment."""
    if len(px) < 2:
        return px
    a, d = px[:-1], px[1:] - px[:-1]
    n = np.maximum(1, (np.hypot(d[:, 0], d[:, 1]) / step).astype(np.int64))
    seg = np.repeat(np.arange(len(n)), n)
    k = (np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n) + 1).astype(float)
    pts = a[seg] + d[seg] * (k / n[seg])[:, None]
    return np.concatenate([px[:1], pts])


def _densify_many(px: np.ndarray, step: float = 4.0) -> np.ndarray:
    """The points of _densify of every polyline of px (M, P, 2), together (in another order)."""
    if px.shape[1] < 2:
        return px.reshape(-1, 2)
    a = px[:, :-1].reshape(-1, 2)
    d = (px[:, 1:] - px[:, :-1]).reshape(-1, 2)
    n = np.maximum(1, (np.hypot(d[:, 0], d[:, 1]) / step).astype(np.int64))
    seg = np.repeat(np.arange(len(n)), n)
    k = (np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n) + 1).astype(float)
    return np.concatenate([px[:, 0], a[seg] + d[seg] * (k / n[seg])[:, None]])


def draw_curve_panel(cv: Canvas, rect: Rect, family, st: Style, *, highlight: int | None = None,
                     comb: bool = False, zoom: float = 1.0, pan=(0.0, 0.0), view_lock=None,
                     handles: str | None = None, simplify: float = 0.0) -> CurvePanel:
    """view_lock (cx, cy, scale, px, py, width, height): the world point (cx, cy) at the pixel
    (px, py) of a canvas of that size, and pixels per unit, instead of the automatic framing
    (the live viewer holds the view while a handle is dragged, even as the panels beside it
    change width; on a canvas of another size the point goes to the plot's centre); handles:
    draw the grab points of the ends and tangents ("" none active, else the active one);
    simplify: pixels the thin members' polylines may deviate by (0: every segment); with it the
    members are drawn as strips (Canvas.strips: two vertices a kept point instead of a quad a
    segment, the live viewer's largest draw call at N = 300)."""
    pb = family.problem
    order = feasible(family)
    if highlight is None or highlight not in order:
        highlight = family.choice if family.choice in order else (order[0] if order else None)
    colors = member_colors(family, order)
    rejected = flagged(family)
    ell = family.frame.ell
    arrows = tangent_arrows(family, TANGENT_LENGTH * ell)
    chosen = family.solutions[highlight] if highlight is not None else None

    members = [family.solutions[i].vertices for i in order]
    stack = np.stack(members) if len({len(v) for v in members}) == 1 else None   # (M, N + 2, 2)
    same = stack is not None and bool(np.isfinite(stack).all())   # one array op each, not a loop
    stack = stack if same else None
    world = [np.array([[pb.x0, pb.y0], [pb.x1, pb.y1]]), np.array([arrows[0][0], arrows[1][1]])]
    world += [stack.reshape(-1, 2)] if same else members
    world += [family.solutions[i].vertices for i in rejected]
    comb_len = 0.12 * ell
    tips_comb = comb_tips(chosen, comb_len)[1] if comb and chosen is not None else None
    if tips_comb is not None:
        world.append(tips_comb)
    allw = np.concatenate(world)
    lo, hi = bounds(allw)

    plot = rect.inset(st.px(10), st.px(8))
    chosen_label = ("min E" if family.criterion == "energy" else family.criterion) if highlight == family.choice \
        else "picked"
    rows, lfs, header, chosen_label, lw, lh, line = fit_legend(cv, family, order, highlight, st, plot.w, chosen_label)

    if view_lock is not None:            # (cx, cy, scale[, px, py, width, height]): pinned to pixels
        lock = tuple(float(v) for v in view_lock)
        pinned = len(lock) == 7 and lock[5:] == (cv.width, cv.height)
        px_, py_ = lock[3:5] if pinned else (plot.x + plot.w / 2, plot.y + plot.h / 2)
        view = View(lock[0], lock[1], lock[2], px_, py_)
    else:
        view = View.fit(lo, hi, plot, pad=0.07, zoom=zoom, pan=pan)
    legend = None
    first = None                                # (view, pixels, kept vertices) of the members
    if order:
        if same and simplify > 0 and stack.shape[1] >= 4:       # the simplified polylines will do
            px0 = view.to_px(stack)
            first = (view, px0, _keep_masks(px0, simplify))
            dense = [px0[first[2]]]
        else:
            dense = [_densify_many(view.to_px(stack))] if same else [_densify(view.to_px(w)) for w in members]
        dense += [_densify(view.to_px(family.solutions[i].vertices)) for i in rejected]
        if tips_comb is not None:
            dense.append(_densify(view.to_px(tips_comb)))
        pts = np.concatenate(dense + [view.to_px(world[1])])
        m = st.px(4)
        corners = [Rect(plot.right - lw - m, plot.y + m, lw, lh), Rect(plot.x + m, plot.y + m, lw, lh),
                   Rect(plot.right - lw - m, plot.bottom - lh - m, lw, lh), Rect(plot.x + m, plot.bottom - lh - m, lw, lh)]
        hits = _points_in_each(pts, corners)
        legend = corners[int(np.argmin(hits))]
        if min(hits) > 0 and zoom == 1.0 and pan == (0.0, 0.0) and view_lock is None:
            # no free corner: a band above the curves or a column beside them, whichever
            # leaves the curves larger
            band = View.fit(lo, hi, Rect(plot.x, plot.y + lh + m, plot.w, plot.h - lh - m), pad=0.05)
            column = View.fit(lo, hi, Rect(plot.x, plot.y, plot.w - lw - 2 * m, plot.h), pad=0.05)
            if band.scale >= column.scale:
                view, legend = band, Rect(plot.right - lw - m, plot.y + m, lw, lh)
            else:
                view, legend = column, Rect(plot.right - lw - m, plot.y + (plot.h - lh) / 2, lw, lh)
    info = CurvePanel(plot, view)
    with cv.clipped(plot):
        cv.fragment(("curve grid", plot, view, st.s, tuple(P.GRID)), lambda c: _draw_grid(c, plot, view, st))
        a, b = view.to_px(np.array([[pb.x0, pb.y0], [pb.x1, pb.y1]]))
        cv.segments([a], [b], max(1.0, st.px(1.2)), P.CHORD, GRID, dash=(st.px(7), st.px(4)))
        for i in rejected:                                      # Fig. 10: kept, flagged, dashed
            px = view.to_px(family.solutions[i].vertices)
            cv.polyline(px, max(1.0, st.px(1.4)), P.INFLECTION, CURVES, dash=(st.px(6), st.px(3)))
        drawn = [i for i in reversed(order) if i != highlight]      # low energy drawn last, on top
        if same:
            if first is not None and first[0] == view:
                _, px_all, keep = first
            else:
                px_all = view.to_px(stack)
                keep = _keep_masks(px_all, simplify) if simplify > 0 and stack.shape[1] >= 4 else None
            pos = {i: k for k, i in enumerate(order)}
            if drawn:                      # one batch: the same rows as a polyline each, member after member
                idx = np.array([pos[i] for i in drawn])
                sel = keep[idx] if keep is not None else np.ones((len(idx), px_all.shape[1]), bool)
                pts = px_all[idx][sel]                             # the kept vertices, in drawing order
                count = sel.sum(axis=1)                             # >= 2: both ends are kept
                rgba = np.ones((len(drawn), 4))                    # P.rgba of each: its RGB, alpha 1
                rgba[:, :3] = np.array([colors[i] for i in drawn])[:, :3]
                if keep is not None:       # the live viewer: a strip a member (Canvas.strips)
                    cv.strips(pts, count, st.thin, rgba, CURVES)
                else:
                    last = np.cumsum(count) - 1
                    tail, head = np.ones(len(pts), bool), np.ones(len(pts), bool)
                    tail[last], head[last - count + 1] = False, False   # no segment across two members
                    cv.segments(pts[tail], pts[head], st.thin, np.repeat(rgba, count - 1, axis=0), CURVES)
            info.members = [(i, px_all[pos[i]]) for i in order]
        else:
            for i in drawn:
                px = view.to_px(family.solutions[i].vertices)
                cv.polyline(simplify_polyline(px, simplify), st.thin, P.rgba(colors[i]), CURVES)
            info.members = [(i, view.to_px(family.solutions[i].vertices)) for i in order]
        if chosen is not None:
            px = view.to_px(chosen.vertices)
            if comb:
                base, tips = comb_tips(chosen, comb_len)
                bpx, tpx = view.to_px(base), view.to_px(tips)
                cv.segments(bpx, tpx, max(1.0, st.px(1.0)), P.COMB, CURVES)
                cv.polyline(tpx, max(1.0, st.px(1.4)), P.COMB_TIPS, CURVES)
            cv.segments(px[:-1], px[1:], st.bold, segment_colors(chosen), CHOSEN)
            seg = np.hypot(*(px[1:] - px[:-1]).T)
            r = min(max(0.3 * _median(seg), 1.2), 0.9 * st.bold)     # np.clip's min(max(.))
            cv.dots(px[1:-1], r, P.VERTEX, (1, 1, 1, 1), min(r * 0.35, max(0.8, st.px(1.0))), MARKS)
        for tail, head in arrows:
            t, h = view.to_px(np.array([tail, head]))
            cv.arrow(t, h, max(1.5, st.px(2.0)), P.TANGENT, st.px(9), MARKS)
        ends = view.to_px(np.array([[pb.x0, pb.y0], [pb.x1, pb.y1]]))
        tips = view.to_px(np.array([arrows[0][0], arrows[1][1]]))
        info.handles = dict(zip(HANDLES, (ends[0], ends[1], tips[0], tips[1])))
        if handles is not None:
            cv.dots(tips, st.px(4.2), (1, 1, 1, 1), P.TANGENT, max(1.2, st.px(1.8)), MARKS)
        cv.dots(ends, st.px(4.2), (1, 1, 1, 1), P.TANGENT, max(1.2, st.px(1.8)), MARKS)
        if handles:
            cv.dots([info.handles[handles]], st.px(6.5), P.HANDLE, P.TANGENT, max(1.2, st.px(1.8)), MARKS)
    if order:
        _draw_legend(cv, legend, rows, colors, st, header, line, chosen_label, lfs, chosen)
    else:
        _draw_empty(cv, plot, family, st)
    return info


def _draw_grid(cv: Canvas, plot: Rect, view: View, st: Style):
    x0, y1 = view.to_world(plot.x, plot.y)
    x1, y0 = view.to_world(plot.right, plot.bottom)
    step = nice_step(max(x1 - x0, y1 - y0), 10)
    xs = np.arange(math.ceil(x0 / step), math.floor(x1 / step) + 1) * step
    ys = np.arange(math.ceil(y0 / step), math.floor(y1 / step) + 1) * step
    if len(xs) + len(ys) > 400:
        return
    a = view.to_px(np.stack([xs, np.full_like(xs, y0)], 1))
    b = view.to_px(np.stack([xs, np.full_like(xs, y1)], 1))
    cv.segments(a, b, 1.0, P.GRID, GRID)
    a = view.to_px(np.stack([np.full_like(ys, x0), ys], 1))
    b = view.to_px(np.stack([np.full_like(ys, x1), ys], 1))
    cv.segments(a, b, 1.0, P.GRID, GRID)


def wrap(cv: Canvas, text: str, size: int, width: float, sep: str | None = None) -> list[str]:
    """The parts of text (its words; with sep, its sep-separated fields) on as few lines as fit
    width, greedily: a part goes on the current line while the line fits."""
    joiner = " " if sep is None else sep
    out, cur = [], ""
    for part in text.split(sep):
        trial = cur + joiner + part if cur else part
        if cur and cv.text_size(trial, size)[0] > width:
            out.append(cur)
            cur = part
        else:
            cur = trial
    return out + ([cur] if cur else [])


def _draw_empty(cv: Canvas, plot: Rect, family, st: Style):
    """An empty family is not an error: say so, and why (Family.reason(): the status counts)."""
    lines = wrap(cv, family.reason() or "", st.small, plot.w * 0.8)
    notes = [n for note in family.notes for n in wrap(cv, note, st.small, plot.w * 0.8)]
    line = st.small * 1.4
    h = st.header * 1.6 + line * (len(lines) + len(notes))
    y = plot.y + plot.h * 0.62 - h / 2
    box = Rect(plot.x + plot.w * 0.08, y - st.px(8), plot.w * 0.84, h + st.px(14))
    cv.rect(box.x, box.y, box.w, box.h, (1, 1, 1, 0.9), OVER)
    cv.text(plot.x + plot.w / 2, y, "no feasible dLAC", st.header, P.INFLECTION, "ma", bold=True)
    y += st.header * 1.6
    for ln in lines + notes:
        cv.text(plot.x + plot.w / 2, y, ln, st.small, P.INK_SOFT, "ma")
        y += line
