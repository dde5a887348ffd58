"""Canvas.fragment: recorded static parts replay the same primitives, and other inputs are
never given a recorded fragment."""
from __future__ import annotations

import numpy as np
import pytest

from explorer.figure import canvas as C
from explorer.figure.canvas import Canvas
from explorer.figure.layout import Axes, Rect
from explorer.figure.plot import colorbar, draw_axes
from explorer.figure.style import Style


def _content(cv: Canvas):
    """Every primitive of the canvas in order, arrays as bytes (what the renderer draws)."""
    out = []
    for k in sorted(cv.layers):
        for kind in C.KINDS:
            for clip, item in getattr(cv.layers[k], kind):
                if isinstance(item, np.ndarray):
                    item = (item.shape, item.tobytes())
                elif kind == "images":
                    item = item[:4] + (item[4].tobytes(), item[5])
                elif kind == "texts":
                    item = item[:2] + (item[2].tobytes(),) + item[3:]
                out.append((k, kind, clip, item))
    return out, list(cv.strings)


def _scene(cv: Canvas, st: Style, lo: float, hi: float, label: str):
    cv.rect(0, 0, 50, 50, (1, 0, 0, 1))                  # drawn before and after: order kept
    ax = Axes(Rect(100, 80, 400, 300), (-90.0, 90.0), (lo, hi))
    draw_axes(cv, ax, st, [-60.0, 0.0, 60.0], np.linspace(lo, hi, 4), None, None, label, "y title")
    with cv.clipped(Rect(0, 0, 700, 500)):
        colorbar(cv, Rect(560, 80, 20, 200), st, [np.linspace(0, 1, 64)[:, None] * np.ones(3)], lo, hi,
                 ["S"], "", tick_fmt=lambda t: f"{t:.2f}")
    cv.text(10, 460, "after", 12, (0, 0, 0, 1))


@pytest.fixture
def fresh(monkeypatch):
    monkeypatch.setattr(C, "_fragments", C.OrderedDict())


def test_replayed_fragments_are_the_drawn_primitives(fresh, monkeypatch):
    st = Style.for_size(800, 500)
    first, again = Canvas(800, 500), Canvas(800, 500)
    _scene(first, st, 0.0, 3.0, "x")
    n = len(C._fragments)
    _scene(again, st, 0.0, 3.0, "x")                    # replayed: nothing new recorded
    assert n == 2 and len(C._fragments) == 2
    monkeypatch.setattr(Canvas, "fragment", lambda self, key, draw: draw(self))
    direct = Canvas(800, 500)
    _scene(direct, st, 0.0, 3.0, "x")
    assert _content(first) == _content(direct) == _content(again)


@pytest.mark.parametrize("change", ["limits", "label", "style", "size"])
def test_other_inputs_are_drawn_anew(fresh, change):
    st = Style.for_size(800, 500)
    base = Canvas(800, 500)
    _scene(base, st, 0.0, 3.0, "x")
    lo, hi, label, size = 0.0, 3.0, "x", (800, 500)
    if change == "limits":
        hi = 3.5
    elif change == "label":
        label = "x2"
    elif change == "style":
        st = Style.for_size(1600, 1000)
    else:
        size = (900, 500)
    other = Canvas(*size)
    _scene(other, st, lo, hi, label)
    assert len(C._fragments) == (3 if change == "label" else 4)   # recorded anew (the label: the axes only)
    if change != "size":                                 # (the same primitives on a larger canvas)
        assert _content(other) != _content(base)


def test_fragments_are_bounded(fresh, monkeypatch):
    monkeypatch.setattr(C, "FRAGMENTS", 3)
    cv = Canvas(100, 100)
    for k in range(10):
        assert cv.fragment(("n", k), lambda c, k=k: (c.text(0, 0, str(k), 10, (0, 0, 0, 1)), k)[1]) == k
    assert len(C._fragments) == 3 and cv.strings == [str(k) for k in range(10)]
    assert len(cv.layers[C.TOP].texts) == 10
