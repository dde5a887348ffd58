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
    return int(math.ceil(f.getlength(printable(s)))), asc, desc


@lru_cache(maxsize=4096)
def bitmap(s: str, size: int, bold: bool = False, rotate: int = 0) -> np.ndarray:
    """Coverage bitmap (uint8, rows top-down) of the string, its top-left at the ascender line."""
    w, asc, desc = measure(s, size, bold)
    f = font(size, bold)
    if isinstance(f, ImageFont.FreeTypeFont):
        cov = _coverage(f, printable(s), w + 2 * PAD, asc + desc + 2 * PAD)
        if not rotate:
            return cov
        img = Image.fromarray(cov)
    else:
        img = Image.new("L", (w + 2 * PAD, asc + desc + 2 * PAD), 0)
        ImageDraw.Draw(img).text((PAD, PAD), printable(s), font=f, fill=255, anchor="la")
    if rotate:
        img = img.rotate(rotate, expand=True)
    return np.asarray(img, np.uint8)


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
