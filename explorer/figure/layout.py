"""Layout: rectangles, data-to-pixel views (true aspect ratio, automatic framing), grids,
nice ticks and number formatting."""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..model.problem import alpha_digits


@dataclass(frozen=True)
class Rect:
    x: float
    y: float
    w: float
    h: float

    @property
    def right(self) -> float:
        return self.x + self.w

    @property
    def bottom(self) -> float:
        return self.y + self.h

    def inset(self, left: float, top: float | None = None, right: float | None = None,
              bottom: float | None = None) -> "Rect":
        top = left if top is None else top
        right = left if right is None else right
        bottom = top if bottom is None else bottom
        return Rect(self.x + left, self.y + top, max(1.0, self.w - left - right), max(1.0, self.h - top - bottom))

    def split_h(self, fractions, gap: float = 0.0) -> list["Rect"]:
        """Side by side, widths in proportion to `fractions`."""
        f = np.asarray(fractions, float)
        avail = self.w - gap * (len(f) - 1)
        out, x = [], self.x
        for w in avail * f / f.sum():
            out.append(Rect(x, self.y, w, self.h))
            x += w + gap
        return out

    def split_v(self, fractions, gap: float = 0.0) -> list["Rect"]:
        f = np.asarray(fractions, float)
        avail = self.h - gap * (len(f) - 1)
        out, y = [], self.y
        for h in avail * f / f.sum():
            out.append(Rect(self.x, y, self.w, h))
            y += h + gap
        return out

    def contains(self, x: float, y: float) -> bool:
        return self.x <= x <= self.right and self.y <= y <= self.bottom


@dataclass(frozen=True)
class View:
    """World (x right, y up) -> pixels (y down), one scale on both axes."""
    cx: float          # world point at the pixel centre (px, py)
    cy: float
    scale: float       # pixels per world unit
    px: float
    py: float

    @classmethod
    def fit(cls, lo, hi, rect: Rect, pad: float = 0.06, zoom: float = 1.0, pan=(0.0, 0.0)) -> "View":
        """Frame the world box [lo, hi] in rect with `pad` (fraction of the box) on each side;
        zoom multiplies the scale, pan shifts the centre (world units)."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        span = np.maximum(0.5 * hi - 0.5 * lo, 1e-300)     # half-spans: no overflow for |x| ~ 1e308
        span = np.maximum(span, 1e-3 * span.max())
        s = min(rect.w / (2 * span[0] * (1 + 2 * pad)), rect.h / (2 * span[1] * (1 + 2 * pad))) * zoom
        c = 0.5 * lo + 0.5 * hi + np.asarray(pan, float)
        return cls(float(c[0]), float(c[1]), float(s), rect.x + rect.w / 2, rect.y + rect.h / 2)

    def to_px(self, pts) -> np.ndarray:
        p = np.asarray(pts, float)
        out = np.empty(p.shape[:-1] + (2,))            # np.stack's result, without its set-up
        out[..., 0] = self.px + (p[..., 0] - self.cx) * self.scale
        out[..., 1] = self.py - (p[..., 1] - self.cy) * self.scale
        return out

    def to_world(self, x: float, y: float) -> tuple[float, float]:
        return (self.cx + (x - self.px) / self.scale, self.cy - (y - self.py) / self.scale)


@dataclass(frozen=True)
class Axes:
    """Independent linear scales on x and y (for plots and maps); y up."""
    rect: Rect
    xlim: tuple[float, float]
    ylim: tuple[float, float]

    def x(self, v) -> np.ndarray:
        a, b = self.xlim
        return self.rect.x + (np.asarray(v, float) - a) / (b - a) * self.rect.w

    def y(self, v) -> np.ndarray:
        a, b = self.ylim
        return self.rect.bottom - (np.asarray(v, float) - a) / (b - a) * self.rect.h

    def to_px(self, pts) -> np.ndarray:
        p = np.asarray(pts, float)
        return np.stack([self.x(p[..., 0]), self.y(p[..., 1])], axis=-1)


def bounds(pts) -> tuple[np.ndarray, np.ndarray]:
    """Per-column minimum and maximum of (P, D) points (column by column: numpy's reduction
    along axis 0 of a narrow array is many times slower)."""
    p = np.asarray(pts, float)
    return (np.array([p[:, j].min() for j in range(p.shape[1])]),
            np.array([p[:, j].max() for j in range(p.shape[1])]))


def nice_step(span: float, target: int = 5) -> float:
    raw = span / max(1, target)
    mag = 10.0 ** math.floor(math.log10(raw)) if raw > 0 else 1.0
    for m in (1, 2, 2.5, 5, 10):
        if m * mag >= raw:
            return m * mag
    return 10 * mag


def nice_ticks(lo: float, hi: float, target: int = 5, integer: bool = False) -> np.ndarray:
    if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(hi - lo)) or hi <= lo:
        return np.array([lo])
    step = nice_step(hi - lo, target)
    if integer:
        step = max(1.0, round(step))
    first = math.ceil(lo / step - 1e-9)
    count = max(1, min(1000, math.floor(hi / step + 1e-9) - first + 1))
    ticks = (first + np.arange(count)) * step          # multiples of step: exact zero, no rounding noise
    return ticks[ticks <= hi + step * 1e-9]


def choose_grid(aspects: list[float], rect: Rect, gap: float) -> tuple[int, int]:
    """(cols, rows) that give the cards (width/height aspects) the largest total area."""
    k = len(aspects)
    best, best_area = (1, k), -1.0
    for cols in range(1, k + 1):
        rows = math.ceil(k / cols)
        if (rows - 1) * cols >= k:
            continue
        cw = (rect.w - gap * (cols - 1)) / cols
        ch = (rect.h - gap * (rows - 1)) / rows
        area = sum(min(cw, ch * a) * min(ch, cw / a) for a in aspects)
        if area > best_area + 1e-6:
            best, best_area = (cols, rows), area
    return best


MINUS = "\u2212"
SUP = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def fmt(x: float, sig: int = 4) -> str:
    """A number for labels: `sig` significant digits, a real minus sign, x10^k for extremes."""
    if x is None:
        return "\u2013"
    if not math.isfinite(x):
        return "\u221e" if x > 0 else MINUS + "\u221e"
    if x != 0 and (abs(x) >= 10 ** (sig + 2) or abs(x) < 1e-3):
        e = int(math.floor(math.log10(abs(x))))
        m = x / 10 ** e
        return f"{m:.{max(1, sig - 1)}f}".rstrip("0").rstrip(".").replace("-", MINUS) + \
            "\u00d710" + str(e).translate(SUP)
    s = f"{x:.{sig}g}"
    if "e" in s:
        s = f"{x:.{max(0, sig - 1 - int(math.floor(math.log10(abs(x)))))}f}"
    return s.replace("-", MINUS)


def fmt_alpha(a: float) -> str:
    """alpha as a short fraction where it is one (-2/3), else a number (with more digits near 1:
    explorer.model.problem.alpha_digits)."""
    fr = Fraction(a).limit_denominator(12)
    if abs(float(fr) - a) < 1e-9 and fr.denominator != 1:
        return f"{fr.numerator}/{fr.denominator}".replace("-", MINUS)
    return fmt(a, alpha_digits(a, 4))


def decade_label(e: float) -> str:
    """10^e as text, e an integer."""
    e = int(round(e))
    return "1" if e == 0 else ("10" if e == 1 else "10" + str(e).translate(SUP))
