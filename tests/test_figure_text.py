"""explorer.figure.text: strings composed from cached glyphs are Pillow's own, byte for byte."""
from __future__ import annotations

import random

import numpy as np
import pytest

from explorer.figure import text as T

pytestmark = pytest.mark.skipif(not T.has_dejavu(), reason="the composed path needs DejaVu Sans")

CHARS = sorted(T.COMPOSABLE) + ["-"]


def _pillow(s: str, size: int, bold: bool) -> tuple[int, np.ndarray]:
    """Pillow's width and coverage of s (the path every string took before the glyph cache)."""
    import math
    f = T.font(size, bold)
    w = int(math.ceil(f.getlength(s)))
    asc, desc = f.getmetrics()
    return w, T._coverage(f, s, w + 2 * T.PAD, asc + desc + 2 * T.PAD)


def test_the_composed_path_is_on_here():
    """Where it is off, every string goes through Pillow and the tests below compare Pillow
    with itself: they would say nothing."""
    assert all(T._fast_ok(T.font(size, bold)) for size in (8, 11, 15) for bold in (False, True))


@pytest.mark.parametrize("size", [8, 9, 10, 11, 13, 15, 21])
@pytest.mark.parametrize("bold", [False, True])
def test_random_strings_are_pillows_own(size, bold):
    rng = random.Random(size * 2 + bold)
    f = T.font(size, bold)
    composed = 0
    for _ in range(150):
        s = "".join(rng.choice(CHARS) for _ in range(rng.randint(1, 36)))
        w, want = _pillow(s, size, bold)
        T.measure.cache_clear()
        T.bitmap.cache_clear()
        assert T.measure(s, size, bold)[0] == w
        assert np.array_equal(T.bitmap(s, size, bold), want), s
        composed += T._composable(f, s)
    assert composed > 50                     # most of them took the composed path


def test_ligatures_and_hyphens_take_pillows_path():
    """ff, fi, fl (ligatures) and "-" (positioned by context) are not composed; the results are
    still Pillow's."""
    f = T.font(11)
    for s in ("office", "file", "fluff", "X-Y", "1-4: a", "right-drag"):
        assert not T._composable(f, s)
        w, want = _pillow(s, 11, False)
        assert T.measure(s, 11)[0] == w and np.array_equal(T.bitmap(s, 11), want)
    assert T._composable(f, "n = 183   \u03b4 = 574.9   E = 600")


def test_another_string_gives_other_pixels():
    """The caches are keyed by the whole string, size and weight: a changed digit, size or
    weight is drawn anew."""
    a = T.bitmap("E = 600.01", 11)
    assert not np.array_equal(a, T.bitmap("E = 600.02", 11))
    assert not np.array_equal(a, T.bitmap("E = 600.01", 11, True))
    assert a.shape != T.bitmap("E = 600.01", 12).shape
    assert np.array_equal(a, _pillow("E = 600.01", 11, False)[1])


@pytest.mark.parametrize("size,bold", [(9, False), (11, False), (12, True), (17, False)])
def test_overlapping_and_cut_glyphs_blend_as_pillow(size, bold):
    """_compose copies a glyph's box where it meets no glyph before it and blends it where it
    does (kerned pairs, "(89)", "Ty", "AV", "//"), and cuts boxes to the bitmap: each case equal
    to Pillow's coverage of the same bitmap, the narrower bitmaps too."""
    f = T.font(size, bold)
    asc, desc = f.getmetrics()
    h = asc + desc + 2 * T.PAD
    copied = blended = 0
    for s in ("20 feasible \u00b7 coloured by energy (89)", "AVATAR Ty, P. Yo 'q' \"j\"", "a//b\u2192(1, 0) [x]",
              "n = 171   \u03b4 = 137.5   E = 600.02", "j_y_Wq", "1 2 3 4", "W.Y,\u00b0 \u03b2\u03b4\u03b8 \u2502x\u2502"):
        assert T._composable(f, s), s
        w = -(-T._advance64(f, s) // 64)
        for width in (w + 2 * T.PAD, w, max(1, w - 5), max(1, w // 2)):
            assert np.array_equal(T._compose(f, s, width, h), T._coverage(f, s, width, h)), (s, width)
        pens, right, overlap = 0, -1, False              # does a glyph meet the columns before it?
        glyphs, _ = T._tables(f)
        for i, ch in enumerate(s):
            if i:
                pens += T._kern(f, s[i - 1], ch)
            adv, g = glyphs[ch]
            if g is not None:
                x = ((pens + 32) & -64) >> 6
                overlap |= g[3] + x <= right
                right = max(right, g[4] + x)
            pens += adv
        blended += overlap
        copied += not overlap
    assert copied and blended                # both ways were taken
