"""Text as real glyphs: Pillow renders each string once into a shared atlas texture.

The font is DejaVu Sans (Debian: fonts-dejavu-core), found in the usual folders or in
$DLAC_FONT_DIR; without it Pillow's built-in font is used and Greek letters are spelled out.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

FONT_DIRS = ("/usr/share/fonts/truetype/dejavu", "/usr/share/fonts/TTF", "/usr/share/fonts/dejavu",
             "/usr/local/share/fonts", "/Library/Fonts")
FACES = {False: "DejaVuSans.ttf", True: "DejaVuSans-Bold.ttf"}
PAD = 1

ASCII = {"α": "alpha", "β": "beta", "δ": "delta", "θ": "theta", "κ": "kappa", "γ": "gamma",
         "λ": "lambda", "−": "-", "≤": "<=", "≥": ">=", "·": "-", "×": "x", "…": "...",
         "⁻": "^-", "→": "->", "↔": "<->", "●": "*", "○": "o", "▸": ">", "│": "|"}
ASCII.update({chr(0x2070 + d) if d not in (1, 2, 3) else "¹²³"[d - 1]: f"^{d}" for d in range(10)})
ASCII.update({chr(0x2080 + d): str(d) for d in range(10)})


def font_dir() -> Path | None:
    return _font_dir(os.environ.get("DLAC_FONT_DIR") or "")


@lru_cache(maxsize=8)
def _font_dir(env: str) -> Path | None:
    for d in ([env] if env else []) + list(FONT_DIRS):
        if all((Path(d) / f).is_file() for f in FACES.values()):
            return Path(d)
    return None


def has_dejavu() -> bool:
    return font_dir() is not None


@lru_cache(maxsize=64)
def font(size: int, bold: bool = False):
    d = font_dir()
    if d is not None:
        return ImageFont.truetype(str(d / FACES[bold]), size)
    return ImageFont.load_default(size=size)


def printable(s: str) -> str:
    """The string as the current font can show it."""
    if has_dejavu():
        return s
    return "".join(ASCII.get(c, c) for c in s)


@lru_cache(maxsize=4096)
def measure(s: str, size: int, bold: bool = False) -> tuple[int, int, int]:
    """(advance width, ascent, descent) in pixels."""
    f = font(size, bold)
    asc, desc = f.getmetrics()
    p = printable(s)
    if _composable(f, p):
        return -(-_advance64(f, p) // 64), asc, desc
    return int(math.ceil(f.getlength(p))), asc, desc


@lru_cache(maxsize=4096)
def bitmap(s: str, size: int, bold: bool = False, rotate: int = 0) -> np.ndarray:
    """Coverage bitmap (uint8, rows top-down) of the string, its top-left at the ascender line."""
    w, asc, desc = measure(s, size, bold)
    f = font(size, bold)
    if isinstance(f, ImageFont.FreeTypeFont):
        p = printable(s)
        if _composable(f, p):
            cov = _compose(f, p, w + 2 * PAD, asc + desc + 2 * PAD)
        else:
            cov = _coverage(f, p, w + 2 * PAD, asc + desc + 2 * PAD)
        if not rotate:
            return cov
        img = Image.fromarray(cov)
    else:
        img = Image.new("L", (w + 2 * PAD, asc + desc + 2 * PAD), 0)
        ImageDraw.Draw(img).text((PAD, PAD), printable(s), font=f, fill=255, anchor="la")
    if rotate:
        img = img.rotate(rotate, expand=True)
    return np.asarray(img, np.uint8)


def clear_string_caches() -> None:
    """Forget the measured and drawn strings (measure, bitmap), keeping the fonts and their glyph
    and kerning tables: what a session's first drag finds, so that a timed drag after another
    along the same path (`dlac bench`'s rows, one backend after another) draws its labels anew
    instead of taking the earlier drag's bitmaps."""
    measure.cache_clear()
    bitmap.cache_clear()
    _pens.cache_clear()


def _coverage(f, s: str, width: int, height: int) -> np.ndarray:
    """What ImageDraw.text((PAD, PAD), s, fill=255, anchor="la") draws into a black L image of
    width x height, without its per-call set-up (it is most of a short string's time in the
    live viewer): the glyphs' coverage mask of FreeTypeFont.getmask2 (the same call it makes, at
    a whole-pixel origin), pasted at its offset and cut to the image; ink 255 over 0 blends to
    the coverage itself."""
    out = np.zeros((height, width), np.uint8)
    if not s:
        return out
    mask, (ox, oy) = f.getmask2(s, "L", None, None, None, 0, "la", 255, (0.0, 0.0), stroke_filled=True)
    mw, mh = mask.size
    if mw == 0 or mh == 0:
        return out
    m = np.asarray(Image.Image()._new(mask))
    x, y = PAD + ox, PAD + oy
    x0, y0, x1, y1 = max(0, x), max(0, y), min(width, x + mw), min(height, y + mh)
    if x1 > x0 and y1 > y0:
        out[y0:y1, x0:x1] = m[y0 - y:y1 - y, x0 - x:x1 - x]
    return out


# --- strings composed from cached glyphs -----------------------------------------------------
# Pillow's FreeTypeFont.render (Pillow 13, _imagingft.c font_render) lays a string out with Raqm
# (harfbuzz: each glyph's advance, GPOS kerning added to the advance of the glyph before), then
# for each glyph in order loads its bitmap rendered at the origin (no sub-pixel shift), puts it
# at PIXEL(pen) + its bitmap offset, PIXEL(x) = ((x + 32) & -64) >> 6 of the 26.6 pen, and blends
# it over what is there: t <- CLIP8(s + MULDIV255(t, 255 - s)) where s > 0.  _compose does the
# same from each glyph's coverage (rendered once) and each pair's kerning (measured once): the
# pen of glyph i is the sum of the advances and pair kernings before it.  That holds for the
# characters of COMPOSABLE in DejaVu Sans, except where harfbuzz substitutes or positions by
# context: the ligatures ff, fi, fl and a hyphen-minus "-" beside letters; such strings, and
# every other character, go through Pillow.  Checked byte for byte against Pillow's own
# rendering on 45,489 random strings of these characters at 8-25 px, regular and bold
# (tests/test_figure_text.py keeps a sample), and once a process on a probe set before use
# (_fast_ok): a Pillow, FreeType or Raqm whose output differs turns the path off.
COMPOSABLE = frozenset("0123456789 .,:;+=()[]/\u00b7\u2212\u2013\u2192\u2194\u2264\u2265\u00d7\u2026\u00b0"
                       "\u03b1\u03b2\u03b4\u03b8\u03ba\u03b3\u03bb\u2080\u2081\u00b2\u00b3\u207b"
                       "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_%'\"!?\u25b8\u25cf\u25cb\u2502")
LIGATURES = ("ff", "fi", "fl")
PROBES = ("n = 184   \u03b4 = 235.8   E = 600.01", "\u03b8\u2081 = 23\u00b0   N = 300 \u00b7 ",
          "AVATAR Ty, P. kappa \u03ba\u03b3\u03bb yvk", "opencl:pocl:0: solve 44.7 ms, frame 0.0 ms",
          "34 feasible \u00b7 coloured by energy (89)", "W.Y,\u00b0\u2192(1, 0) [x] 'q' \"j\" %_!?")


def _composable(f, s: str) -> bool:
    return (isinstance(f, ImageFont.FreeTypeFont) and f.layout_engine == ImageFont.Layout.RAQM
            and bool(s) and COMPOSABLE.issuperset(s) and not any(p in s for p in LIGATURES)
            and _fast_ok(f))


@lru_cache(maxsize=64)
def _fast_ok(f) -> bool:
    """The composed strings equal Pillow's own (PROBES at this font): else Pillow draws them all."""
    asc, desc = f.getmetrics()
    for s in PROBES:
        w = int(math.ceil(f.getlength(s)))
        if -(-_advance64(f, s) // 64) != w:
            return False
        h = asc + desc + 2 * PAD
        if not np.array_equal(_compose(f, s, w + 2 * PAD, h), _coverage(f, s, w + 2 * PAD, h)):
            return False
    return True


@lru_cache(maxsize=16384)
def _glyph(f, ch: str):
    """(advance in 1/64 px, coverage or None): the rows, columns (from the string's ascender
    line and pen) and values of the glyph's inked pixels."""
    adv = round(f.getlength(ch) * 64)
    mask, (ox, oy) = f.getmask2(ch, "L", None, None, None, 0, "la", 255, (0.0, 0.0), stroke_filled=True)
    mw, mh = mask.size
    if mw == 0 or mh == 0:
        return adv, None
    m = np.asarray(Image.Image()._new(mask))
    ys, xs = np.nonzero(m)
    return adv, (ys.astype(np.int64) + (oy + PAD), xs.astype(np.int64) + (ox + PAD), m[ys, xs])


@lru_cache(maxsize=65536)
def _kern(f, a: str, b: str) -> int:
    """The kerning of the pair in 1/64 px: its advance less its glyphs' own."""
    return round(f.getlength(a + b) * 64) - _glyph(f, a)[0] - _glyph(f, b)[0]


@lru_cache(maxsize=1024)
def _pens(f, s: str) -> tuple:
    """Each glyph of the string with the pen before it in 1/64 px (the advances and pair kernings
    of the glyphs before it, as Pillow places them): (pen, (advance, patch or None)), then the
    pen after the string as (pen, None).  Kept for the strings of the last frames: measure and
    bitmap of a new string both walk it."""
    glyphs, kerns = _tables(f)
    pen, prev, out = 0, None, []
    for ch in s:
        if prev is not None:
            pair = prev + ch
            k = kerns.get(pair)
            if k is None:
                k = kerns[pair] = _kern(f, prev, ch)
            pen += k
        e = glyphs.get(ch)
        if e is None:
            e = glyphs[ch] = _patch(f, ch)
        out.append((pen, e))
        pen += e[0]
        prev = ch
    out.append((pen, None))
    return tuple(out)


def _advance64(f, s: str) -> int:
    """The pen after the string in 1/64 px: its glyphs' advances and its pairs' kernings."""
    return _pens(f, s)[-1][0]


@lru_cache(maxsize=64)
def _tables(f) -> tuple[dict, dict]:
    """This font's glyph patches and pair kernings, filled as strings need them: {character:
    (advance in 1/64 px, None or (its inked pixels' bounding box as a dense uint8 patch, first
    row, last row, first column, last column))}, {pair: kerning in 1/64 px}."""
    return {}, {}


def _patch(f, ch: str):
    adv, g = _glyph(f, ch)
    if g is None:
        return adv, None
    ys, xs, vs = g
    r0, r1, c0, c1 = int(ys.min()), int(ys.max()), int(xs.min()), int(xs.max())
    patch = np.zeros((r1 - r0 + 1, c1 - c0 + 1), np.uint8)
    patch[ys - r0, xs - c0] = vs
    return adv, (patch, r0, r1, c0, c1)


def _blend_table() -> np.ndarray:
    """[t, s]: Pillow's blend of glyph value s over t, CLIP8(s + MULDIV255(t, 255 - s)) for
    s > 0 and t where s = 0, for every pair of bytes (one lookup a glyph instead of eight
    array operations; the same formula, so the same bytes)."""
    t, v = np.meshgrid(np.arange(256, dtype=np.int64), np.arange(256, dtype=np.int64), indexing="ij")
    tmp = t * (255 - v) + 128
    return np.where(v > 0, np.minimum(255, v + (((tmp >> 8) + tmp) >> 8)), t).astype(np.uint8)


_BLEND = _blend_table()


def _compose(f, s: str, width: int, height: int) -> np.ndarray:
    """What _coverage(f, s, width, height) gives, from the cached glyphs (see COMPOSABLE): each
    glyph's box (its inked pixels' bounding box, the rest 0) in the string's order, cut to the
    bitmap.  A box whose columns lie right of every inked column before it (most glyphs) meets
    no other glyph's pixels, and a glyph onto 0 gives its own value: it is copied in.  Else it
    is blended over what is there as Pillow does where the glyph is inked (t <- CLIP8(s +
    MULDIV255(t, 255 - s)) for s > 0; t is left where s = 0)."""
    out = np.zeros((height, width), np.uint8)
    right = -1                                 # the rightmost column written so far
    for pen, e in _pens(f, s):
        g = None if e is None else e[1]
        if g is not None:
            x = ((pen + 32) & -64) >> 6
            patch, r0, r1, c0, c1 = g
            c0 += x
            c1 += x
            if c0 > right and c0 >= 0 and c1 < width and r0 >= 0 and r1 < height:
                out[r0:r1 + 1, c0:c1 + 1] = patch
                right = c1
            else:
                a0, a1, b0, b1 = max(r0, 0), min(r1, height - 1), max(c0, 0), min(c1, width - 1)
                if a0 <= a1 and b0 <= b1:
                    sv = patch[a0 - r0:a1 - r0 + 1, b0 - c0:b1 - c0 + 1]
                    reg = out[a0:a1 + 1, b0:b1 + 1]
                    reg[...] = _BLEND[reg, sv]
                    right = max(right, b1)
    return out


@dataclass
class Placed:
    """One string in the atlas: its texel rectangle."""
    x: int
    y: int
    w: int
    h: int


def pack(bitmaps: list[np.ndarray], width: int = 2048) -> tuple[np.ndarray, list[Placed]]:
    """Shelf-pack bitmaps into one atlas (rows top-down); identical bitmaps are stored once."""
    width = max([width] + [b.shape[1] + 2 for b in bitmaps])
    places, seen = [], {}
    x = y = shelf = 0
    for b in bitmaps:
        key = (b.shape, b.tobytes())
        if key in seen:
            places.append(seen[key])
            continue
        h, w = b.shape
        if x + w + 1 > width:
            x, y, shelf = 0, y + shelf + 1, 0
        p = Placed(x, y, w, h)
        seen[key] = p
        places.append(p)
        x += w + 1
        shelf = max(shelf, h)
    atlas = np.zeros((max(1, y + shelf + 1), width), np.uint8)
    for b, p in zip(bitmaps, places):
        atlas[p.y:p.y + p.h, p.x:p.x + p.w] = b
    return atlas, places
