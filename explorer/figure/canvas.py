"""A Canvas collects 2-D primitives in pixel coordinates (origin top-left, y down), by layer.

Within a layer the renderer draws fills, images, strips, lines, dots, then text; layers in order.
Nothing here touches GL, so figures can be built and inspected without a context.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import contextlib
import math

import numpy as np

from . import text as T

# layers
BACK, MAP, GRID, CURVES, CHOSEN, MARKS, OVER, TOP = range(8)
SOLID, HATCH = 0.0, 1.0
KINDS = ("fills", "lines", "dots", "images", "texts", "strips")
FRAGMENTS = 512          # recorded fragments kept (least recently used dropped)
_fragments: OrderedDict = OrderedDict()


@dataclass
class Layer:
    """Lists of (clip, item): clip is None or the (x, y, w, h) pixel rectangle to cut to."""
    fills: list = field(default_factory=list)     # (V, 7): x, y, rgba, pattern
    lines: list = field(default_factory=list)     # (S, 12): ax, ay, bx, by, hw, rgba, period, on, s0
    dots: list = field(default_factory=list)      # (D, 12): cx, cy, r, fill rgba, stroke rgba, sw
    images: list = field(default_factory=list)    # (x, y, w, h, rgba uint8 rows top-down, smooth)
    texts: list = field(default_factory=list)     # (x, y, bitmap, rgba, string)
    strips: list = field(default_factory=list)    # (K, 8): x, y, hw, rgba, first (1 at a polyline's start)


def _color_rows(color, n: int) -> np.ndarray:
    """RGBA rows to assign into an (n, .) slice: one colour stays one row (the assignment
    broadcasts it), RGB gets alpha 1."""
    c = np.asarray(color, float)
    if c.ndim == 1:
        return c if c.shape[0] == 4 else np.append(c, 1.0)
    if c.shape[1] == 3:
        c = np.concatenate([c, np.ones((n, 1))], axis=1)
    return c


class Canvas:
    def __init__(self, width: int, height: int, background=(1, 1, 1, 1)):
        self.width, self.height = int(width), int(height)
        self.background = tuple(background)
        self.layers: dict[int, Layer] = {}
        self.strings: list[str] = []
        self._clip: tuple[int, int, int, int] | None = None

    def layer(self, k: int) -> Layer:
        return self.layers.setdefault(k, Layer())

    def fragment(self, key: tuple, draw):
        """Add what draw(canvas) adds, and return what it returns: recorded the first time
        under key, then replayed (the same primitives, in the same places of each layer's
        lists, so the same pixels).  key must name every input of draw (compared whole, hashed;
        the canvas size and the current clip are added here), so that other inputs can never
        get a recorded fragment: a figure's static parts (axes, colour bars, legends) are
        built once while the live viewer redraws the rest every frame."""
        full = (key, self.width, self.height, self._clip)
        hit = _fragments.get(full)
        if hit is None:
            rec = Canvas(self.width, self.height, self.background)
            rec._clip = self._clip
            result = draw(rec)
            hit = ({k: tuple(tuple(getattr(layer, kind)) for kind in KINDS) for k, layer in rec.layers.items()},
                   tuple(rec.strings), result)
            _fragments[full] = hit
            while len(_fragments) > FRAGMENTS:
                _fragments.popitem(last=False)
        else:
            _fragments.move_to_end(full)
        layers, strings, result = hit
        self._append(layers, strings)
        return result

    def extend(self, other: "Canvas"):
        """Add every primitive of other (a canvas of this size, drawn at the top level), after
        this canvas's own in each layer's lists: as if drawn here."""
        if (other.width, other.height) != (self.width, self.height):
            raise ValueError(f"a {other.width} x {other.height} canvas added to one of {self.width} x {self.height}")
        self._append({k: tuple(getattr(layer, kind) for kind in KINDS) for k, layer in other.layers.items()},
                     other.strings)

    def _append(self, layers: dict, strings):
        for k, lists in layers.items():
            dst = self.layer(k)
            for kind, items in zip(KINDS, lists):
                getattr(dst, kind).extend(items)
        self.strings.extend(strings)

    @contextlib.contextmanager
    def clipped(self, rect):
        """Primitives added inside are cut to rect (x, y, w, h in pixels)."""
        old = self._clip
        x0, y0 = max(0, int(math.floor(rect.x))), max(0, int(math.floor(rect.y)))
        x1, y1 = min(self.width, int(math.ceil(rect.x + rect.w))), min(self.height, int(math.ceil(rect.y + rect.h)))
        self._clip = (x0, y0, max(0, x1 - x0), max(0, y1 - y0))
        try:
            yield
        finally:
            self._clip = old

    def _add(self, layer: int, kind: str, item):
        getattr(self.layer(layer), kind).append((self._clip, item))

    # --- fills ------------------------------------------------------------------------------
    def triangles(self, pts, color, layer: int = BACK, pattern: float = SOLID):
        pts = np.asarray(pts, float).reshape(-1, 2)
        rows = np.empty((len(pts), 7))
        rows[:, :2] = pts
        rows[:, 2:6] = _color_rows(color, len(pts))
        rows[:, 6] = pattern
        self._add(layer, "fills", rows)

    def rect(self, x, y, w, h, color, layer: int = BACK, pattern: float = SOLID, snap: bool = True):
        if snap:
            x0, y0, x1, y1 = round(x), round(y), round(x + w), round(y + h)
        else:
            x0, y0, x1, y1 = x, y, x + w, y + h
        self.triangles([(x0, y0), (x1, y0), (x1, y1), (x0, y0), (x1, y1), (x0, y1)], color, layer, pattern)

    def polygon(self, pts, color, layer: int = BACK, pattern: float = SOLID):
        """A convex polygon as a triangle fan."""
        pts = np.asarray(pts, float)
        tri = np.stack([np.repeat(pts[:1], len(pts) - 2, 0), pts[1:-1], pts[2:]], axis=1)
        self.triangles(tri.reshape(-1, 2), color, layer, pattern)

    def frame(self, x, y, w, h, color, width: float = 1.0, layer: int = BACK):
        """A crisp rectangle outline (pixel-snapped fills)."""
        x0, y0, x1, y1 = round(x), round(y), round(x + w), round(y + h)
        t = max(1, round(width))
        for rx, ry, rw, rh in ((x0, y0, x1 - x0, t), (x0, y1 - t, x1 - x0, t),
                               (x0, y0, t, y1 - y0), (x1 - t, y0, t, y1 - y0)):
            self.rect(rx, ry, rw, rh, color, layer)

    # --- lines ------------------------------------------------------------------------------
    def segments(self, a, b, width: float, color, layer: int = CURVES, dash=None):
        a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
        n = len(a)
        if n == 0:
            return
        rows = np.zeros((n, 12))
        rows[:, 0:2], rows[:, 2:4] = a, b
        rows[:, 4] = 0.5 * width
        rows[:, 5:9] = _color_rows(color, n)
        if dash is not None:
            period, on = dash
            rows[:, 9], rows[:, 10] = period, on
            seg = np.hypot(*(b - a).T)
            rows[:, 11] = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
        self._add(layer, "lines", rows)

    def line_rows(self, rows9: np.ndarray, layer: int = CURVES):
        """Solid segments given as rows (ax, ay, bx, by, half width, r, g, b, a): the rows that
        segments() makes of them, one call for segments of several widths and colours."""
        rows9 = np.asarray(rows9, float).reshape(-1, 9)
        if len(rows9) == 0:
            return
        rows = np.zeros((len(rows9), 12))
        rows[:, :9] = rows9
        self._add(layer, "lines", rows)

    def polyline(self, pts, width: float, color, layer: int = CURVES, dash=None, closed: bool = False):
        pts = np.asarray(pts, float).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if closed and len(pts) > 2:
            pts = np.concatenate([pts, pts[:1]])
        if len(pts) >= 2:
            self.segments(pts[:-1], pts[1:], width, color, layer, dash)

    def strips(self, pts, counts, width: float, colors, layer: int = CURVES):
        """Solid polylines (pts (K, 2): counts[m] >= 2 points of polyline m after those before it,
        colors (M, 3 or 4)), each drawn as one strip along it (mitred joins, ends cut square at
        the end points; renderer.expand_strips): two vertices a point where segments() gives a
        quad a segment, and no pixel covered twice by one polyline (the live viewer's thin
        family members, hundreds of segments each)."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        counts = np.asarray(counts, np.int64)
        if len(counts) == 0:
            return
        if np.any(counts < 2) or counts.sum() != len(pts):
            raise ValueError("strips: every polyline needs two points or more, and the counts must add up to the points")
        rows = np.zeros((len(pts), 8))
        rows[:, 0:2] = pts
        rows[:, 2] = 0.5 * width
        rows[:, 3:7] = np.repeat(_color_rows(colors, len(counts)).reshape(-1, 4), counts, axis=0) \
            if np.ndim(colors) == 2 else _color_rows(colors, 1)
        rows[np.cumsum(counts) - counts, 7] = 1.0
        self._add(layer, "strips", rows)

    def arrow(self, tail, head, width: float, color, head_len: float, layer: int = MARKS):
        """A shaft and an open chevron head (round-capped strokes)."""
        tail, head = np.asarray(tail, float), np.asarray(head, float)
        d = head - tail
        L = float(np.hypot(*d))
        if L == 0:
            return
        u = d / L
        nrm = np.array([-u[1], u[0]])
        back = head - u * head_len
        w1, w2 = back + nrm * head_len * 0.55, back - nrm * head_len * 0.55
        self.segments([tail, w1, w2], [head, head, head], width, color, layer)

    # --- dots, images, text -------------------------------------------------------------------
    def dots(self, centers, radius: float, fill, stroke=None, stroke_width: float = 0.0,
             layer: int = MARKS):
        c = np.asarray(centers, float).reshape(-1, 2)
        n = len(c)
        if n == 0:
            return
        rows = np.zeros((n, 12))
        rows[:, 0:2] = c
        rows[:, 2] = radius
        rows[:, 3:7] = _color_rows(fill, n)
        rows[:, 7:11] = _color_rows(stroke if stroke is not None else fill, n)
        rows[:, 11] = stroke_width
        self._add(layer, "dots", rows)

    def image(self, x, y, w, h, rgba_u8: np.ndarray, layer: int = MAP, smooth: bool = False):
        self._add(layer, "images", (float(x), float(y), float(w), float(h),
                                    np.ascontiguousarray(rgba_u8, np.uint8), smooth))

    def text(self, x, y, s: str, size: int, color, anchor: str = "la", bold: bool = False,
             rotate: int = 0, layer: int = TOP) -> tuple[float, float, float, float]:
        """Place a string; anchor = horizontal (l, m, r) + vertical (a = ascender top, m, s = baseline,
        d = descender bottom).  rotate = 90 turns it counter-clockwise.  Returns its box."""
        s = str(s)
        size = max(6, int(round(size)))
        bmp = T.bitmap(s, size, bold, rotate)
        w, asc, desc = T.measure(s, size, bold)
        self.strings.append(s)
        if rotate == 90:
            bw, bh = asc + desc, w               # box: width across the baseline, height along it
            ox = {"a": 0, "m": (asc + desc) / 2, "s": asc, "d": asc + desc}[anchor[1]]
            oy = {"l": bh, "m": bh / 2, "r": 0}[anchor[0]]
            left, top = x - ox, y - oy
        else:
            bw, bh = w, asc + desc
            left = x - {"l": 0, "m": w / 2, "r": w}[anchor[0]]
            top = y - {"a": 0, "m": (asc + desc) / 2, "s": asc, "d": asc + desc}[anchor[1]]
        left, top = round(left) - T.PAD, round(top) - T.PAD
        self._add(layer, "texts", (left, top, bmp, tuple(color), s))
        return (left + T.PAD, top + T.PAD, bw, bh)

    def text_size(self, s: str, size: int, bold: bool = False) -> tuple[int, int]:
        w, asc, desc = T.measure(str(s), max(6, int(round(size))), bold)
        return w, asc + desc
