"""Parameter-space maps: the sign of the residual and the energy on a grid, roots marked,
infeasible regions shaded by status.

S-shaped (Sec. 7.2): over (n, delta), the sign of (80) and the energy (89); columns that break
(82)-(84) are shaded by status, cells where (79) gives z <= 0 too.  C-shaped (Sec. 7.1): over
(N, s = a log beta), the sign of (72) and the C energy; q_0 <= 0 from (71) shaded.  For alpha
sweeps, the same over (alpha, delta) at a fixed n (or (alpha, s) at fixed N).  Computed with the
numpy reference (kernels.reference), which is the ground truth every backend is tested against.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kernels import reference as ref      # the residuals (80)/(72) and s_solve: the kernels' oracle
from kernels.reference import STATUS

from ..model import forms
from . import palette as P
from .curve_panel import EXCESS_FLOOR
from .canvas import GRID, HATCH, MAP, MARKS, OVER, TOP, Canvas
from .layout import Axes, Rect, decade_label, fmt, nice_ticks
from .plot import colorbar, draw_axes
from .style import Style

ROWS = 220
STATUS_LABEL = {"violates_83": "violates (83)", "violates_84": "violates (84)",
                "kappa_nonpositive": "\u03ba \u2264 0 (82)", "n_equals_N_over_2": "n = N/2",
                "z_nonpositive": "z \u2264 0 (79)", "q0_nonpositive": "q\u2080 \u2264 0 (71)"}


@dataclass
class MapData:
    x: np.ndarray                 # column centres
    y: np.ndarray                 # row values (bottom to top): log10(delta) or s
    f_pos: np.ndarray             # (X, Y) bool: residual > 0
    value: np.ndarray             # (X, Y) log10(E - 2N), NaN where not computable
    status: np.ndarray            # (X, Y) status names ("ok" where feasible so far)
    roots: list = field(default_factory=list)   # (x, y, status, chosen)
    xlabel: str = ""
    ylabel: str = ""
    title: str = ""
    residual: str = "(80)"
    x_integer: bool = True
    ylog: bool = True
    mark_x: float | None = None   # the problem's own column (C maps)
    band: tuple | None = None     # Lemma 7.1 (85) range in x
    trace: np.ndarray | None = None   # (K, 2) roots on a fine x grid (alpha maps)


def _delta_range(deltas) -> tuple[float, float]:
    d = [math.log10(v) for v in deltas if v and v > 0 and math.isfinite(v)]
    lo, hi = (min(d), max(d)) if d else (-3.0, 2.0)
    lo, hi = math.floor(lo) - 1, math.ceil(hi) + 1
    lo, hi = min(lo, -3), max(hi, 2)
    return float(max(lo, -12)), float(min(hi, 12))


def _excess(E, N):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log10(np.maximum(E - 2.0 * N, EXCESS_FLOOR))


def _crop(mask: np.ndarray, margin: int, least: int) -> slice:
    """Columns around those where mask holds (the whole range where it never does)."""
    idx = np.nonzero(mask)[0]
    if len(idx) == 0:
        return slice(0, len(mask))
    lo, hi = max(0, idx[0] - margin), min(len(mask), idx[-1] + 1 + margin)
    while hi - lo < min(least, len(mask)):
        lo, hi = max(0, lo - 1), min(len(mask), hi + 1)
    return slice(lo, hi)


def s_map(family, highlight: int | None = None, rows: int = ROWS) -> MapData:
    """(n, delta) map of an S-shaped family."""
    fr, pb = family.frame, family.problem
    N, p = pb.N, pb.p
    n = np.arange(1, N)
    kappa, theta_i, st = forms.s_candidates(np.full(len(n), fr.theta0), np.full(len(n), fr.theta1),
                                          np.full(len(n), N), n)
    deltas = [s.delta for s in family.solutions] + [r.delta for r in family.rejected if r.delta]
    lo, hi = _delta_range(deltas)
    t = np.linspace(lo, hi, rows)
    computable = (kappa > 0) & (st != STATUS["n_equals_N_over_2"])
    keep = _crop(computable, 2, 10)                      # the rows drawn: (80) summed on them alone
    n, kappa, theta_i, st, computable = n[keep], kappa[keep], theta_i[keep], st[keep], computable[keep]
    delta = np.broadcast_to(10.0 ** t, (len(n), rows)).copy()
    with np.errstate(all="ignore"):
        f, g, _ = ref.s_residual(delta, n, np.full(len(n), N), theta_i, kappa, np.full(len(n), p))
        E = forms.s_energy(delta, n[:, None], N)
    names = np.array(ref.STATUS_NAMES, dtype=object)[st]
    status = np.broadcast_to(names[:, None], (len(n), rows)).astype(object)
    status = np.where((status == "ok") & ~(g > 0), "z_nonpositive", status)
    value = np.where(computable[:, None] & np.isfinite(f), _excess(E, N), np.nan)
    chosen = family.solutions[highlight] if highlight is not None else family.chosen
    roots = [(s.n, math.log10(s.delta), s.status, s is chosen) for s in family.solutions]
    roots += [(r.n, math.log10(r.delta), r.status, False) for r in family.rejected if r.delta]
    return MapData(n.astype(float), t, f > 0, value, status, roots, "inflection edge n",
                   "\u03b4", "(n, \u03b4): sign of (80), energy (89)", "(80)",
                   band=family.n_range)


def c_map(family, highlight: int | None = None, rows: int = ROWS) -> MapData:
    """(N, s = a log beta) map of a C-shaped problem: its N and the neighbouring ones."""
    fr, pb = family.frame, family.problem
    a = pb.a
    Ns = np.arange(2, max(2 * pb.N, pb.N + 6, 12) + 1)[:64]
    if pb.N not in Ns:
        Ns = np.unique(np.append(Ns, pb.N))
    s_roots = [a * math.log(s.beta) for s in family.solutions if s.beta and s.beta > 0]
    S = max(6.0, 1.4 * max([abs(v) for v in s_roots], default=0.0))
    s = np.linspace(-S, S, rows)
    kappa = (fr.theta0 - fr.theta1) / Ns
    with np.errstate(all="ignore"):
        F, G, _ = ref.c_residual(np.broadcast_to(s, (len(Ns), rows)).copy(), Ns,
                                 np.full(len(Ns), fr.theta0), kappa, np.full(len(Ns), a))
        E = forms.c_energy(s[None, :], Ns[:, None])
    status = np.where(G > 0, "ok", "q0_nonpositive").astype(object)
    value = np.where(np.isfinite(F), _excess(E, Ns[:, None]), np.nan)
    chosen = family.solutions[highlight] if highlight is not None else family.chosen
    roots = [(pb.N, a * math.log(sol.beta), sol.status, sol is chosen)
             for sol in family.solutions if sol.beta and sol.beta > 0]
    return MapData(Ns.astype(float), s, F > 0, value, status, roots, "N",
                   "s = a log \u03b2", "(N, s): sign of (72), energy", "(72)",
                   ylog=False, mark_x=float(pb.N))


def param_map(family, highlight=None) -> MapData:
    """The map of the family (not at alpha = 1: draw_param_map writes a note there)."""
    return s_map(family, highlight) if family.shape == "S" else c_map(family, highlight)


def alpha_map(families: list, rows: int = ROWS, cols: int = 64) -> MapData | None:
    """(alpha, delta) at the most often chosen n (S) or (alpha, s) at fixed N (C), for problems
    that differ only in alpha.  None where it does not apply."""
    fams = sorted(families, key=lambda f: f.problem.alpha)
    f0 = fams[0]
    fr, pb = f0.frame, f0.problem
    alphas = [f.problem.alpha for f in fams]
    lo, hi = min(alphas), max(alphas)
    if hi <= lo:
        return None
    x = np.linspace(lo, hi, cols)
    x = x[np.abs(x - 1.0) > 1e-9]
    a = x - 1.0
    if f0.shape == "S":
        picked = [f.chosen.n for f in fams if f.chosen is not None]
        n = max(set(picked), key=picked.count) if picked else int(round(np.mean(f0.n_range)))
        N = pb.N
        kappa, theta_i, st = forms.s_candidates(fr.theta0, fr.theta1, N, n)
        kappa, theta_i = float(kappa), float(theta_i)
        deltas = [s.delta for f in fams for s in f.solutions if s.n == n]
        lo_t, hi_t = _delta_range(deltas)
        t = np.linspace(lo_t, hi_t, rows)
        C = len(x)
        nn, NN = np.full(C, n), np.full(C, N)
        ti, ka, p = np.full(C, theta_i), np.full(C, kappa), forms.p_of(a)
        with np.errstate(all="ignore"):
            f, g, _ = ref.s_residual(np.broadcast_to(10.0 ** t, (C, rows)).copy(), nn, NN, ti, ka, p)
            E = forms.s_energy(10.0 ** t[None, :], n, N)
            d = ref.s_solve(nn, NN, ti, ka, p, np.ones(C), np.full(C, st, np.int32))[1]   # the roots of (80)
        name = ref.STATUS_NAMES[int(st)]
        status = np.where(g > 0, name, "z_nonpositive").astype(object) if name == "ok" else \
            np.full(f.shape, name, dtype=object)
        value = np.where(np.isfinite(f), np.broadcast_to(_excess(E, N), f.shape), np.nan)
        ci, ri = np.nonzero(np.isfinite(d))
        trace = np.stack([x[ci], np.log10(d[ci, ri])], axis=1) if len(ci) else None
        roots = [(f.problem.alpha, math.log10(s.delta), s.status, s is f.chosen)
                 for f in fams for s in f.solutions if s.n == n]
        return MapData(x, t, f > 0, value, status, roots, "\u03b1", "\u03b4",
                       f"(\u03b1, \u03b4) at n = {n}: sign of (80), energy (89)", "(80)",
                       x_integer=False, trace=trace)
    N = pb.N
    s_all = [f.problem.a * math.log(s.beta) for f in fams for s in f.solutions if s.beta and s.beta > 0]
    S = max(6.0, 1.4 * max([abs(v) for v in s_all], default=0.0))
    s = np.linspace(-S, S, rows)
    C = len(x)
    kappa = (fr.theta0 - fr.theta1) / N
    with np.errstate(all="ignore"):
        F, G, _ = ref.c_residual(np.broadcast_to(s, (C, rows)).copy(), np.full(C, N),
                                 np.full(C, fr.theta0), np.full(C, kappa), a)
        E = forms.c_energy(s[None, :], N)
    status = np.where(G > 0, "ok", "q0_nonpositive").astype(object)
    value = np.where(np.isfinite(F), np.broadcast_to(_excess(E, N), F.shape), np.nan)
    roots = [(f.problem.alpha, f.problem.a * math.log(sol.beta), sol.status, sol is f.chosen)
             for f in fams for sol in f.solutions if sol.beta and sol.beta > 0]
    return MapData(x, s, F > 0, value, status, roots, "\u03b1", "s = a log \u03b2",
                   f"(\u03b1, s) at N = {N}: sign of (72), energy", "(72)", x_integer=False, ylog=False)


# ------------------------------------------------------------------------------------------
# drawing
# ------------------------------------------------------------------------------------------

def _limits(v: np.ndarray) -> tuple[float, float]:
    fin = v[np.isfinite(v)]
    if fin.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(fin, 1), np.percentile(fin, 99)
    return (float(lo), float(hi)) if hi > lo else (float(lo) - 0.5, float(lo) + 0.5)


def map_image(md: MapData) -> tuple[np.ndarray, tuple[float, float]]:
    """RGBA (rows top-down) of the map and its energy limits."""
    vlo, vhi = _limits(md.value)
    t = np.clip((md.value - vlo) / (vhi - vlo), 0, 1)
    rgb = P.residual_energy_rgb(md.f_pos, np.nan_to_num(t, nan=0.5))
    shade = np.zeros(rgb.shape[:2], bool)
    for name, col in P.STATUS_SHADE.items():
        m = md.status == name
        if name in ("violates_83", "violates_84"):           # solvable, excluded: faded
            rgb[m] = 0.35 * rgb[m] + 0.65 * np.asarray(col[:3])
        else:
            rgb[m] = col[:3]
        shade |= m
    rgb[~np.isfinite(md.value) & ~shade] = P.STATUS_SHADE["kappa_nonpositive"][:3]
    img = P.to_u8(np.transpose(rgb, (1, 0, 2))[::-1])       # (Y, X) rows top-down
    alpha = np.full(img.shape[:2] + (1,), 255, np.uint8)
    return np.concatenate([img, alpha], axis=2), (vlo, vhi)


def draw_map(cv: Canvas, rect: Rect, md: MapData, st: Style):
    left, top, right, bottom = st.axis_left, st.small * 1.6 + st.px(14), st.px(8), st.axis_bottom
    body = rect.inset(left, top, right, bottom)
    side_w = st.px(128)
    plot, side = body.split_h([max(1.0, body.w - side_w), side_w], gap=0)
    with cv.clipped(rect):
        cv.text(rect.x + st.px(8), rect.y + st.px(4), md.title, st.small, P.INK, "la", bold=True)
    dx = (md.x[1] - md.x[0]) if len(md.x) > 1 else 1.0
    xlim = (md.x[0] - dx / 2, md.x[-1] + dx / 2)
    ylim = (md.y[0], md.y[-1])
    ax = Axes(plot, xlim, ylim)
    img, (vlo, vhi) = map_image(md)
    cv.image(plot.x, plot.y, plot.w, plot.h, img, MAP)
    # hatch over the columns excluded by (83)/(84): solvable, but not admissible
    for j, x in enumerate(md.x):
        col = md.status[j]
        for name in ("violates_83", "violates_84"):
            if np.all(col == name):
                x0, x1 = float(ax.x(x - dx / 2)), float(ax.x(x + dx / 2))
                cv.rect(x0, plot.y, x1 - x0, plot.h, P.HATCH, GRID, pattern=HATCH, snap=False)
    if md.band is not None:
        b0, b1 = md.band
        y = plot.y - st.px(5)
        xa, xb = float(ax.x(max(b0, xlim[0]))), float(ax.x(min(b1, xlim[1])))
        cv.segments([(xa, y)], [(xb, y)], max(1.5, st.px(2)), P.INK_SOFT, OVER)
        cv.segments([(xa, y - st.px(3)), (xb, y - st.px(3))], [(xa, y + st.px(3)), (xb, y + st.px(3))], 1.0, P.INK_SOFT, OVER)
        cv.text(xb + st.px(4), y, "(85)", st.small, P.INK_SOFT, "lm")
    if md.mark_x is not None:
        x0, x1 = float(ax.x(md.mark_x - dx / 2)), float(ax.x(md.mark_x + dx / 2))
        cv.frame(x0, plot.y, max(2, x1 - x0), plot.h, P.INK_SOFT, 1.0, GRID)
    with cv.clipped(plot):
        if md.trace is not None and len(md.trace):
            cv.dots(ax.to_px(md.trace), max(1.0, st.px(1.3)), P.INK, layer=MARKS)
        for x, y, status, chosen in md.roots:
            c = ax.to_px(np.array([x, y]))
            if chosen:
                cv.dots([c], st.px(6.0), (1, 1, 1, 1), P.INFLECTION, st.px(2.2), MARKS)
            elif status == "ok":
                cv.dots([c], st.px(3.8), (1, 1, 1, 1), P.INK, st.px(1.4), MARKS)
            else:
                r = st.px(3.5)
                cv.segments([c - r, c + np.array([-r, r])], [c + r, c + np.array([r, -r])],
                            max(1.2, st.px(1.5)), P.INK, MARKS)
    xt = nice_ticks(xlim[0], xlim[1], max(2, int(plot.w / st.px(55))), integer=md.x_integer)
    if md.ylog:
        yt = np.arange(math.ceil(ylim[0]), math.floor(ylim[1]) + 1)
        if len(yt) > 8:
            yt = yt[::int(math.ceil(len(yt) / 8))]
        ylabels = [decade_label(v) for v in yt]
    else:
        yt, ylabels = nice_ticks(ylim[0], ylim[1], 6), None
    draw_axes(cv, ax, st, xt, yt, [fmt(v, 3) for v in xt], ylabels, md.xlabel, md.ylabel, grid=False)
    _map_legend(cv, side, md, st, vlo, vhi)


def _map_legend(cv: Canvas, side: Rect, md: MapData, st: Style, vlo: float, vhi: float):
    bw = st.px(34)
    cv.text(side.x + st.px(14), side.y, f"sign of {md.residual}", st.small, P.INK_SOFT, "la")
    bar = Rect(side.x + st.px(14), side.y + st.small * 2.7, bw, max(20.0, side.h * 0.36))
    t = np.linspace(0, 1, 64)
    colorbar(cv, bar, st, [P.residual_energy_rgb(np.ones(64, bool), t), P.residual_energy_rgb(np.zeros(64, bool), t)],
             vlo, vhi, ["+", "\u2212"], "", tick_fmt=lambda v: fmt(v, 2))
    cv.text(bar.x, bar.bottom + st.px(5), "log\u2081\u2080(E \u2212 2N)", st.small, P.INK_SOFT, "la")
    y = bar.bottom + st.px(10) + st.small * 1.5
    present = [k for k in STATUS_LABEL if np.any(md.status == k)]
    sz = st.small
    rows_left = int((side.bottom + st.px(30) - y) // (sz * 1.45))
    entries = present + ["chosen", "ok", "x"]
    if rows_left < len(entries):                 # a small panel: the markers first
        entries = (["chosen", "ok", "x"] + present)[:max(0, rows_left)]
    present = [k for k in present if k in entries]
    for k in present:
        cv.rect(bar.x, y, sz, sz, P.STATUS_SHADE[k], OVER)
        if k in ("violates_83", "violates_84"):
            cv.rect(bar.x, y, sz, sz, P.HATCH, OVER, pattern=HATCH)
        cv.frame(bar.x, y, sz, sz, P.BORDER, 1.0, OVER)
        cv.text(bar.x + sz + st.px(5), y + sz / 2, STATUS_LABEL[k], st.small, P.INK_SOFT, "lm")
        y += sz * 1.45
    for label, kind in (("chosen", "chosen"), ("feasible root", "ok"), ("rejected root", "x")):
        if kind not in entries:
            continue
        c = np.array([bar.x + sz / 2, y + sz / 2])
        if kind == "chosen":
            cv.dots([c], st.px(5.0), (1, 1, 1, 1), P.INFLECTION, st.px(2.0), TOP)
        elif kind == "ok":
            cv.dots([c], st.px(3.5), (1, 1, 1, 1), P.INK, st.px(1.3), TOP)
        else:
            r = st.px(3.2)
            cv.segments([c - r, c + np.array([-r, r])], [c + r, c + np.array([r, -r])], max(1.2, st.px(1.4)), P.INK, TOP)
        cv.text(bar.x + sz + st.px(5), y + sz / 2, label, st.small, P.INK_SOFT, "lm")
        y += sz * 1.45


SPIRAL_NOTE = ("no parameter map at \u03b1 = 1:", "the discrete log spiral (q_k geometric)",
               "has no residual (80)/(72) to map")


def draw_param_map(cv: Canvas, rect: Rect, family, st: Style, highlight: int | None = None):
    """The family's parameter map; at alpha = 1 (a = 0, where (80)/(72) degenerate) a note."""
    if family.problem.a == 0.0:
        with cv.clipped(rect):
            for i, line in enumerate(SPIRAL_NOTE):
                cv.text(rect.x + st.px(8), rect.y + st.px(4) + i * st.small * 1.5, line, st.small,
                        P.INK if i == 0 else P.INK_SOFT, "la", bold=i == 0)
        return
    draw_map(cv, rect, param_map(family, highlight), st)
