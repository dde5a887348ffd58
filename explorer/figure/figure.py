"""A figure: a title bar with the colour key, then one card per G1 problem (the family panel,
optionally its parameter map and curvature panel) and, with --map, the scene's design-space
and alpha maps; cards are laid out on the grid that gives them the most room."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from ..io.export import Item
from . import palette as P
from .canvas import BACK, TOP, Canvas
from .curvature_panel import draw_curvature_panel
from .curve_panel import CurvePanel, draw_curve_panel, feasible, wrap
from .curveplot import curves_canvas, draw_curves
from .design_map import design_cards, draw_design_card
from .layout import Rect, bounds, choose_grid, fmt, fmt_alpha
from .param_map import draw_param_map
from .plot import draw_card
from .raster import render_canvas
from .style import Style


@dataclass
class FigureOptions:
    map: bool = False                 # parameter maps (and the design-space map of sweeps)
    comb: bool = False                # curvature comb and curvature panel
    backend: str = "numpy"
    max_panels: int = 12              # problem cards at most (sweeps are sampled evenly)
    highlight: dict = field(default_factory=dict)   # problem index -> picked solution index
    zoom: dict = field(default_factory=dict)        # problem index -> zoom factor
    pan: dict = field(default_factory=dict)         # problem index -> (dx, dy) world
    help_line: str = ""               # the live viewer's key help, at the bottom
    status_line: str = ""             # the live viewer's state, above the help
    view: dict = field(default_factory=dict)        # problem index -> (cx, cy, scale): a held view
    handles: dict = field(default_factory=dict)     # problem index -> active handle ("" none): draw them
    simplify: float = 0.0             # pixels the thin family members may deviate by (live viewer)
    design_mark: tuple | None = None  # (theta0, theta1) degrees: the design-space cell to frame
    design: object = None             # a DesignGrid solved as one batch (render --resolution, the
                                      # live viewer): the design map, instead of the sweep's cells


@dataclass
class FigureInfo:
    curves: dict[int, CurvePanel] = field(default_factory=dict)
    cards: list[tuple[str, Rect]] = field(default_factory=list)
    shown: list[int] = field(default_factory=list)
    maps: list = field(default_factory=list)        # (Axes, DesignGrid) of the design-space maps
    size: tuple = (0, 0)                            # the canvas's (width, height)


def sample_indices(n: int, k: int) -> list[int]:
    if n <= k:
        return list(range(n))
    return sorted({int(round(v)) for v in np.linspace(0, n - 1, k)})


def problem_header(fam, index: int) -> tuple[str, str]:
    pb = fam.problem
    name = pb.name or f"problem {index + 1}"
    detail = (f"{fam.shape}-shaped \u00b7 \u03b1 = {fmt_alpha(pb.alpha)} \u00b7 N = {pb.N} \u00b7 "
              f"\u03b8\u2080 = {fmt(math.degrees(pb.theta0), 4)}\u00b0, \u03b8\u2081 = {fmt(math.degrees(pb.theta1), 4)}\u00b0")
    return name, detail


def curve_aspect(fam) -> float:
    pts = [fam.solutions[i].vertices for i in feasible(fam)]
    pb = fam.problem
    pts.append(np.array([[pb.x0, pb.y0], [pb.x1, pb.y1]]))
    allp = np.concatenate(pts)
    lo, hi = bounds(allp)
    span = hi - lo
    return float(np.clip((span[0] + 0.3 * fam.frame.ell) / max(span[1] + 0.3 * fam.frame.ell, 1e-9), 1.0, 2.6))


def sub_aspects(options: FigureOptions) -> list[float]:
    """Width/height of the sub-panels beside the family panel."""
    return ([1.25] if options.map else []) + ([1.05] if options.comb else [])


def sub_widths(body: Rect, st: Style, fam, options: FigureOptions) -> list[float]:
    """Widths of the family panel and its sub-panels: the maps and plots get the room their
    legends and ticks need, the curves the rest (and never less than 40 %)."""
    want = ([st.px(400)] if options.map else []) + ([st.px(320)] if options.comb else [])
    if not want:
        return [1.0]
    prop = [curve_aspect(fam)] + sub_aspects(options)
    share = [body.w * p / sum(prop) for p in prop[1:]]
    subs = [max(a, b) for a, b in zip(share, want)]
    room = body.w * 0.6
    if sum(subs) > room:
        subs = [v * room / sum(subs) for v in subs]
    return [body.w - sum(subs)] + subs


def min_card_size(st: Style, options: FigureOptions) -> tuple[float, float]:
    """The smallest card (width, height) whose panels stay legible."""
    w = st.px(240) + (st.px(330) if options.map else 0) + (st.px(270) if options.comb else 0)
    h = st.px(240) if (options.map or options.comb) else st.px(170)
    return w, h


def fit_cards(n: int, max_panels: int, aspects: dict, area: Rect, gap: float, min_size) -> tuple[list[int], tuple[int, int]]:
    """The evenly sampled problems to show (at most max_panels, and no more than fit at
    min_size) and their grid: the grid that gives the cards the most room."""
    for k in range(max(1, min(n, max_panels)), 0, -1):
        shown = sample_indices(n, k)
        best, best_area = None, -1.0
        for cols in range(1, k + 1):
            rows = math.ceil(k / cols)
            cw = (area.w - gap * (cols - 1)) / cols
            ch = (area.h - gap * (rows - 1)) / rows
            if (rows - 1) * cols >= k or cw < min_size[0] or ch < min_size[1]:
                continue
            used = sum(min(cw, ch * aspects[i]) * min(ch, cw / aspects[i]) for i in shown)
            if used > best_area:
                best, best_area = (cols, rows), used
        if best is not None:
            return shown, best
    shown = sample_indices(n, 1) if n else []
    return shown, choose_grid([aspects[i] for i in shown] or [1.0], area, gap)


@dataclass
class Cards:
    """The problem cards of a figure drawn ahead of the rest (prebuild_cards): their
    primitives, info and what they were laid out from.  build_figure takes them where its own
    layout and inputs are the same, so a figure built with them has the primitives, in the same
    order, that it would have drawn itself."""
    canvas: Canvas
    info: FigureInfo
    area: Rect
    families: list
    options: FigureOptions


def _card_inputs(options: FigureOptions) -> FigureOptions:
    """What the problem cards draw from: the options less the design map's and the status
    line's (the band's and the help bar's alone)."""
    return replace(options, design=None, design_mark=None, status_line="")


def prebuild_cards(families: list, options: FigureOptions, size, *, band: bool) -> Cards:
    """The problem cards of build_figure(title, families, options, size) drawn on their own,
    with (band = True) or without a design-space band above them: the live viewer draws them
    while its design map is solved (explorer.viewer.interactive.Painter), then build_figure
    takes them where its layout turned out the same (Cards)."""
    W, H = size
    st = Style.for_size(W, H)
    cv = Canvas(W, H, P.PAGE)
    info = FigureInfo(size=(int(W), int(H)))
    area = _card_area(cv, st, options, W, H, band, bool(families))
    _draw_cards(cv, area, st, families, options, info)
    return Cards(cv, info, area, list(families), _card_inputs(options))


def _page_area(st: Style, W, H, help_top) -> Rect:
    """The room between the title bar and the help bar (its top edge help_top; None: no help
    bar): the design-space band and the cards."""
    gap = st.gap
    top = _title_height(st)
    bottom = H - gap if help_top is None else help_top - gap * 0.5
    return Rect(gap, top + gap * 0.6, W - 2 * gap, bottom - top - gap * 0.6)


def _split_band(area: Rect, st: Style, families: bool) -> tuple[Rect, Rect]:
    """(the design-space band across the top of area, the room below it for the cards)."""
    band_h = area.h * (0.42 if families else 1.0)
    return (Rect(area.x, area.y, area.w, band_h),
            Rect(area.x, area.y + band_h + st.gap, area.w, area.h - band_h - st.gap))


def _card_area(cv: Canvas, st: Style, options: FigureOptions, W, H, band: bool, families: bool) -> Rect:
    """The room of the problem cards: build_figure's, with (band) or without a design band."""
    help_top = H - _help_height(st, *_help_lines_of(cv, st, options, W)) \
        if options.help_line or options.status_line else None
    area = _page_area(st, W, H, help_top)
    return _split_band(area, st, families)[1] if band else area


def build_figure(title: str, families: list, options: FigureOptions, size, *, sweep_axes=None,
                 subtitle: str = "", curves=None, scene_families=None, cards: Cards | None = None) -> tuple[Canvas, FigureInfo]:
    """The figure: title bar, design-space band (--map of a sweep), one card per problem and,
    where `curves` (explorer.io.export Items of a scene's [[curve]] entries) are given, a card
    of those curves beside the problem cards.  scene_families: the families of the scene-level
    maps where they are not `families` (the live viewer shows one problem beside the design
    space of the whole sweep).  cards: the problem cards drawn ahead (prebuild_cards), taken
    where this figure lays its cards out in the same room from the same inputs."""
    W, H = size
    st = Style.for_size(W, H)
    cv = Canvas(W, H, P.PAGE)
    info = FigureInfo(size=(int(W), int(H)))
    gap = st.gap
    _title_bar(cv, st, title, subtitle or _subtitle(families, options), W)
    help_top = _help_bar(cv, st, options, W, H) if options.help_line or options.status_line else None
    area = _page_area(st, W, H, help_top)

    scene_cards = []
    if options.map and (sweep_axes or options.design is not None):
        scene_cards = design_cards(families if scene_families is None else scene_families, sweep_axes or {},
                                   options.design)
    if scene_cards:                      # the designer's first read: a band across the top
        band, area = _split_band(area, st, bool(families))
        for (kind, payload, _), cell in zip(scene_cards, band.split_h([c[2] for c in scene_cards], gap)):
            info.cards.append((kind, cell))
            info.maps += draw_design_card(cv, cell, st, kind, payload, mark=options.design_mark)
    if curves:                           # the scene's [[curve]] entries: a card of their own
        k = min(len(families), options.max_panels, 3)
        area, cell = area.split_h([k, 1], gap) if families else (None, area)
        info.cards.append(("curves", cell))
        body = draw_card(cv, cell, st, "scene curves", f"{len(curves)} [[curve]] entr{'ies' if len(curves) != 1 else 'y'}")
        draw_curves(cv, body.inset(st.px(8), 0, st.px(8), st.px(8)), curves, st)
        if not families:
            return cv, info
    elif cards is not None and cards.area == area and len(cards.families) == len(families) and \
            all(a is b for a, b in zip(cards.families, families)) and cards.options == _card_inputs(options):
        cv.extend(cards.canvas)          # drawn ahead: the same primitives in the same order
        info.cards += cards.info.cards
        info.curves.update(cards.info.curves)
        info.shown = cards.info.shown
        return cv, info
    _draw_cards(cv, area, st, families, options, info)
    return cv, info


def _draw_cards(cv: Canvas, area: Rect, st: Style, families: list, options: FigureOptions, info: FigureInfo):
    """One card per shown problem, on the grid of fit_cards over area."""
    gap = st.gap
    subs = sub_aspects(options)
    aspects = {i: curve_aspect(families[i]) + sum(subs) for i in range(len(families))}
    shown, (cols, rows) = fit_cards(len(families), options.max_panels, aspects, area, gap,
                                    min_card_size(st, options))
    info.shown = shown
    cw = (area.w - gap * (cols - 1)) / cols
    ch = (area.h - gap * (rows - 1)) / rows
    last = len(shown) - (rows - 1) * cols               # cards on the last row, centred
    for k, i in enumerate(shown):
        r, c = divmod(k, cols)
        shift = (cols - last) * (cw + gap) / 2 if r == rows - 1 else 0.0
        cell = Rect(area.x + shift + c * (cw + gap), area.y + r * (ch + gap), cw, ch)
        info.cards.append(("problem", cell))
        _problem_card(cv, cell, st, families[i], i, options, info)


def _problem_card(cv, cell, st, fam, index, options: FigureOptions, info: FigureInfo):
    name, detail = problem_header(fam, index)
    body = draw_card(cv, cell, st, name, detail)
    parts = body.split_h(sub_widths(body, st, fam, options), gap=st.px(6))
    info.curves[index] = draw_curve_panel(
        cv, parts[0], fam, st, highlight=options.highlight.get(index), comb=options.comb,
        zoom=options.zoom.get(index, 1.0), pan=options.pan.get(index, (0.0, 0.0)),
        view_lock=options.view.get(index), handles=options.handles.get(index), simplify=options.simplify)
    k = 1
    if options.map:
        draw_param_map(cv, parts[k], fam, st, highlight=options.highlight.get(index))
        k += 1
    if options.comb:
        draw_curvature_panel(cv, parts[k], fam, st, highlight=options.highlight.get(index))


def _subtitle(families, options) -> str:
    shapes = sorted({f.shape for f in families})
    ok = sum(1 for f in families if f.choice is not None)
    crit = families[0].criterion if families else "energy"
    chosen = "minimum energy (89)" if crit == "energy" else (
        "limit-consistent (nearest the smooth LAC)" if crit == "limit" else crit)
    return (f"{len(families)} G\u00b9 problem{'s' if len(families) != 1 else ''} "
            f"({'/'.join(shapes)}-shaped) \u00b7 {ok} with a feasible dLAC \u00b7 chosen: {chosen} "
            f"\u00b7 backend {options.backend}")


def _title_height(st: Style) -> float:
    return st.title * 1.35 + st.small * 1.9 + st.gap * 0.6


def _title_bar(cv: Canvas, st: Style, title: str, subtitle: str, W: int):
    """The title bar, _title_height tall, with the colour key."""
    g = st.gap
    h = _title_height(st)
    cv.rect(0, 0, W, h, P.PANEL, BACK)
    cv.rect(0, h - 1, W, 1, P.BORDER, BACK)
    box = cv.text(g, g * 0.55, title, st.title, P.INK, "la", bold=True)
    sub = cv.text(g, g * 0.55 + st.title * 1.35, subtitle, st.small, P.INK_SOFT, "la")
    title_right = box[0] + box[2] + st.px(24)
    sub_right = sub[0] + sub[2] + st.px(24)
    if title_right <= W * 0.55:
        _key(cv, st, W - g, g * 0.55 + st.title * 0.55, title_right)
    else:
        _key(cv, st, W - g, sub[1] + sub[3] / 2, sub_right)


KEY_FULL = [("inflection edge", "seg", P.INFLECTION), ("turning < 0", "seg", P.NEGATIVE),
            ("turning > 0", "seg", P.POSITIVE), ("family, low \u2192 high energy", "ramp", None),
            ("chord", "dash", P.CHORD), ("end tangents", "arrow", P.TANGENT)]


def _key(cv: Canvas, st: Style, right: float, cy: float, left_limit: float):
    """The colour key, right-aligned: chosen curve (Fig. 11), family, chord, tangent; the first
    three alone where the whole key does not fit (recorded once per place: Canvas.fragment)."""
    cv.fragment(("key", st, float(right), float(cy), float(left_limit)),
                lambda c: _draw_key(c, st, right, cy, left_limit))


def _draw_key(cv: Canvas, st: Style, right: float, cy: float, left_limit: float):
    fs = st.small
    sw = st.px(22)
    for items in (KEY_FULL, KEY_FULL[:4], KEY_FULL[:3]):
        widths = [sw + st.px(5) + cv.text_size(t, fs)[0] for t, _, _ in items]
        x = right - sum(widths) - st.px(16) * (len(items) - 1)
        if x >= left_limit:
            break
    else:
        return
    for (label, kind, col), w in zip(items, widths):
        if kind == "seg":
            cv.segments([(x, cy)], [(x + sw, cy)], st.bold, col, TOP)
        elif kind == "ramp":
            xs = np.linspace(x, x + sw, 7)
            for j, (a, b) in enumerate(zip(xs[:-1], xs[1:])):
                cv.segments([(a, cy)], [(b, cy)], st.thin * 2, P.rgba(P.energy_color(j / 5)), TOP)
        elif kind == "dash":
            cv.segments([(x, cy)], [(x + sw, cy)], max(1.0, st.px(1.2)), col, TOP, dash=(st.px(7), st.px(4)))
        else:
            cv.arrow((x, cy), (x + sw, cy), max(1.5, st.px(2.0)), col, st.px(7), TOP)
        cv.text(x + sw + st.px(5), cy, label, fs, P.INK_SOFT, "lm")
        x += w + st.px(16)


STATUS_SEP = " \u00b7 "


def _wrap_fields(cv: Canvas, text: str, size: int, width: float) -> list[str]:
    """The " \u00b7 "-separated fields of text on as few lines as fit width (greedily).  A text
    that fits whole is one line without measuring its prefixes (a prefix is never wider: the
    rest adds at least a separator's advance), so a live frame whose status line changed lays
    out one new string, not one per field."""
    if cv.text_size(text, size)[0] <= width:
        return [text] if text else []
    return wrap(cv, text, size, width, STATUS_SEP)


def _help_lines_of(cv: Canvas, st: Style, options: FigureOptions, W: int) -> tuple[list, list]:
    """The status line's and the key help's lines, each wrapped to the width."""
    width = W - 2 * st.gap
    status = _wrap_fields(cv, options.status_line, st.small, width) if options.status_line else []
    helps = list(_help_lines(options.help_line, st.small, width)) if options.help_line else []
    return status, helps


def _help_height(st: Style, status: list, helps: list) -> float:
    """The help bar's height for these wrapped lines."""
    return st.small * 1.5 * (len(status) + len(helps)) + st.gap * 0.6


def _help_bar(cv: Canvas, st: Style, options: FigureOptions, W: int, H: int) -> float:
    """The live viewer's status line (its " \u00b7 "-separated fields drawn one by one, so that a
    frame renders only the fields that changed) and key help, both wrapped to the width."""
    status, helps = _help_lines_of(cv, st, options, W)
    h = _help_height(st, status, helps)
    y0 = H - h
    cv.fragment(("help bar", W, y0, h, P.PANEL, P.BORDER), lambda c: (c.rect(0, y0, W, h, P.PANEL, BACK),
                                                                       c.rect(0, y0, W, 1, P.BORDER, BACK)))
    y = y0 + st.gap * 0.3
    for t in status:
        x = st.gap
        fields = t.split(STATUS_SEP)
        for i, part in enumerate(fields):
            piece = part + (STATUS_SEP if i < len(fields) - 1 else "")
            cv.text(x, y, piece, st.small, P.INK, "la")
            x += cv.text_size(piece, st.small)[0]
        y += st.small * 1.5
    if helps:       # the key help, recorded once per lines and place (Canvas.fragment)
        y = cv.fragment(("help lines", tuple(helps), y, st.gap, st.small, P.INK_SOFT),
                        lambda c: _draw_help_lines(c, helps, y, st))
    return y0


def _draw_help_lines(cv: Canvas, helps: list[str], y: float, st: Style) -> float:
    for t in helps:
        cv.text(st.gap, y, t, st.small, P.INK_SOFT, "la")
        y += st.small * 1.5
    return y


@lru_cache(maxsize=64)
def _help_lines(text: str, size: int, width: float) -> tuple[str, ...]:
    """_wrap_fields of the key help (the same every frame; widths are text.measure's alone)."""
    return tuple(_wrap_fields(Canvas(1, 1), text, size, width))


def figure_for_scene(scene, families, options: FigureOptions, size) -> tuple[Canvas, FigureInfo]:
    """The figure of a solved scene: its problems' families and its [[curve]] entries.  A
    scene of [[curve]] entries alone is one panel of them (explorer.figure.curveplot)."""
    curves = scene_curve_items(scene)
    if curves and not families:
        return curves_canvas(curves, scene.title, size), FigureInfo(cards=[("curves", Rect(0, 0, *size))])
    cv, info = build_figure(scene.title, families, options, size, sweep_axes=scene.sweep_axes, curves=curves)
    if len(info.shown) < len(families):             # say that a sample is shown
        cv, info = build_figure(scene.title, families, options, size, sweep_axes=scene.sweep_axes,
                                subtitle=_subtitle(families, options) +
                                f" \u00b7 showing {len(info.shown)} of {len(families)}", curves=curves)
    return cv, info


def scene_curve_items(scene) -> list:
    """The scene's [[curve]] entries as drawable items (qac: samples, dqac: vertices)."""
    return [Item(c.kind, c.name, None, None, "ok", c.points()) for c in getattr(scene, "curves", [])]


def render_scene(scene, families, options=None, size=(1600, 1000), ctx=None) -> np.ndarray:
    """Pixels of the figure for a scene and its solved families."""
    canvas, _ = figure_for_scene(scene, families, options or FigureOptions(), size)
    return render_canvas(canvas, ctx)
