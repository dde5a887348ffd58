"""The live viewer's frame costs: quads no larger than the pixels they colour, the text atlas
kept between frames (explorer.figure.renderer)."""
from __future__ import annotations


import numpy as np

from explorer.figure import renderer as R
from explorer.figure.canvas import Canvas
from explorer.figure.raster import Target


def _canvas(seed: int) -> Canvas:
    rng = np.random.default_rng(seed)
    cv = Canvas(320, 200, (1, 1, 1, 1))
    a = rng.uniform(5, 315, (300, 2)) * [1, 0.62]
    b = a + rng.normal(0, 12, a.shape)
    for k, w in enumerate((0.3, 0.5, 0.8, 1.4, 3.0)):
        cv.segments(a[k::5], b[k::5], w, (0.1, 0.2 + 0.1 * k, 0.7, 0.9))
    cv.segments(a[:20], b[:20], 1.2, (0.8, 0.1, 0.1, 1), dash=(6, 3))
    cv.dots(a[:40], 0.7 + 0.2 * np.arange(40) % 5, (1, 1, 1, 1), (0, 0, 0, 1), 0.8)
    cv.text(10, 10, f"frame {seed}", 12, (0, 0, 0, 1))
    cv.text(10, 40, "\u03b8\u2080 = 40\u00b0", 12, (0, 0, 0, 1))
    return cv


def test_tight_quads_colour_every_pixel_a_wider_quad_does(gl, monkeypatch):
    """Lines and dots are quads around their distance fields plus half a pixel (MARGIN): a
    margin of a whole pixel more colours no pixel more (a few differ by one level of 255, as
    any two tilings of the same quad interpolate the pixel positions apart by rounding)."""
    plain = R.Renderer(gl)
    t1, t2 = Target(gl, 320, 200, samples=0), Target(gl, 320, 200, samples=0)
    try:
        assert R.MARGIN == 0.5
        for seed in range(3):
            cv = _canvas(seed)
            plain.draw(cv, t1.msaa)
            with monkeypatch.context() as m:
                m.setattr(R, "MARGIN", 1.5)
                plain.draw(cv, t2.msaa)
            a, b = t1.read().astype(int), t2.read().astype(int)
            diff = np.abs(a - b).max(axis=2)
            assert diff.max() <= 1 and (diff > 0).sum() < 50
            assert (a < 250).any(axis=2).sum() > 2000            # the lines and dots are there
    finally:
        t1.release()
        t2.release()
        plain.release()


def test_the_text_atlas_uploads_a_string_once(gl):
    cached, plain = R.Renderer(gl, cache=True), R.Renderer(gl)
    t1, t2 = Target(gl, 320, 200, samples=0), Target(gl, 320, 200, samples=0)
    try:
        written = []
        for seed in (0, 1, 1, 2, 0):
            cv = _canvas(seed)
            cached.draw(cv, t1.msaa)
            plain.draw(cv, t2.msaa)
            assert np.array_equal(t1.read(), t2.read())          # the same pixels as a fresh atlas
            written.append(cached.atlas.written)
        # the first frame writes its two strings, each new frame string one more, a repeated one none
        assert np.diff([0] + written).tolist() == [2, 1, 0, 1, 0]
    finally:
        t1.release()
        t2.release()
        cached.release()
        plain.release()


def test_a_full_atlas_starts_again(gl):
    atlas = R.Atlas(gl)
    try:
        big = [np.full((600, 700), k, np.uint8) for k in range(12)]     # 12 x 0.42 Mpx > 2048^2
        first = atlas.place(big[:6])
        assert first is not None and atlas.written == 6
        again = atlas.place(big[6:])                                     # does not fit: cleared first
        assert again is not None and atlas.written == 6 and len(atlas.places) == 6
        assert atlas.place([np.zeros((10, 3000), np.uint8)]) is None    # wider than the atlas
    finally:
        atlas.release()


def test_an_s_familys_members_built_at_once_are_those_built_one_at_a_time():
    """explorer.pipeline.sshape.solutions (the viewer's re-solve builds tens of members a frame)
    gives the objects of sshape.solution member by member, bit for bit: mirrored and far-off
    frames, alpha < 0, 0 < alpha < 1, near 1 and > 1."""
    import dataclasses
    import math

    from explorer.model.family import Rejected
    from explorer.model.problem import G1Problem
    from explorer.pipeline import sshape
    from explorer.pipeline.solve import solve_batch
    from kernels.status import STATUS_NAMES

    compared = 0
    for N, alpha, t1, sign, x0 in [(300, -2 / 3, 15, 1, 0.0), (39, -3.0, 27, -1, 0.3), (39, 0.4, 35, 1, 1e6),
                                   (12, 0.99, 20, -1, 0.0), (39, 1.5, 15, 1, -2.0), (5, 3.0, 35, 1, 0.0)]:
        pb = G1Problem(x0, -0.2, sign * math.radians(60), x0 + 1.4, -0.1, sign * math.radians(t1), alpha, N)
        b = solve_batch([pb], "numpy", every_n=True, straight="skip")
        fr = b.frames.frame(0)
        keep = (b.rows["shape"] == 0) & np.isfinite(b.rows["delta"])        # the S roots (alpha = 1: ratios)
        rows = {k: v[keep] for k, v in b.rows.items()}
        kappa = rows["kappa"]
        status = [STATUS_NAMES[int(s)] for s in rows["status"]]
        finite: list = []
        many = sshape.solutions(fr, pb, rows["n"], rows["delta"], rows["z"], kappa, status, finite_out=finite)
        assert len(many) == len(rows["n"])
        assert finite == [s.is_finite() for s in many if not isinstance(s, Rejected)]    # computed at once
        for m, got in enumerate(many):
            one = sshape.solution(fr, pb, int(rows["n"][m]), float(rows["delta"][m]), float(rows["z"][m]),
                                  float(kappa[m]), status[m])
            assert type(one) is type(got)
            if isinstance(one, Rejected):
                assert one == got
                continue
            for f in dataclasses.fields(one):
                a, c = getattr(one, f.name), getattr(got, f.name)
                if isinstance(a, np.ndarray):
                    assert a.dtype == c.dtype and np.array_equal(a, c, equal_nan=True), f.name
                else:
                    assert a == c or (a != a and c != c), f.name
            compared += 1
    assert compared > 30
    assert sshape.solutions(fr, pb, [], [], [], [], []) == []


def test_kept_vertex_buffers_draw_what_fresh_ones_do(gl):
    """The renderer keeps its vertex buffers between frames (written again, replaced when too
    small): frames with more, fewer and other primitives than the last have the pixels of a new
    renderer's, and a changed canvas changes the pixels."""
    kept = R.Renderer(gl)
    t1, t2 = Target(gl, 320, 200, samples=0), Target(gl, 320, 200, samples=0)
    try:
        seen, buffers, uploads = [], [], []
        for seed, n in ((0, 300), (1, 40), (2, 900), (2, 900), (3, 5)):
            cv = _canvas(seed)
            rng = np.random.default_rng(seed + 10)
            a = rng.uniform(5, 300, (n, 2))
            cv.segments(a, a + 7, 1.1, (0.2, 0.6, 0.2, 1))          # another size each frame
            fresh = R.Renderer(gl)
            kept.draw(cv, t1.msaa)
            fresh.draw(cv, t2.msaa)
            fresh.release()
            got = t1.read()
            assert np.array_equal(got, t2.read())
            seen.append(got.tobytes())
            buffers.append({id(b) for slots in kept._pool.values() for b, _, _ in slots})
            uploads.append(kept.uploads)
        assert len(set(seen)) == 4 and seen[2] == seen[3]
        assert buffers[1] <= buffers[0] and buffers[3] == buffers[2]  # kept, not made again
        assert uploads[3] == uploads[2] and uploads[4] > uploads[3]   # the same frame again: no upload
    finally:
        t1.release()
        t2.release()
        kept.release()


def test_the_first_frame_settles_the_heap_once(gl, monkeypatch):
    """Painter's first paint settles the heap (interactive.settle_heap); its later paints do not."""
    import math

    from explorer.model.problem import G1Problem
    from explorer.viewer import interactive as I
    from explorer.viewer.state import ViewerState
    calls = []
    monkeypatch.setattr(I, "settle_heap", lambda: calls.append(1))
    st = ViewerState([G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15), -2 / 3, 24, "t")], "numpy")
    p = I.Painter(gl)
    try:
        for _ in range(3):
            p.paint(st, "t", (640, 400))
    finally:
        p.release()
    assert calls == [1]


def test_a_settled_heap_still_collects_what_is_left_later():
    """settle_heap freezes what is alive once a process (a full collection no longer traverses
    it); a cycle made afterwards is collected as before."""
    import gc
    import weakref

    from explorer.viewer.interactive import settle_heap
    settle_heap()
    frozen = gc.get_freeze_count()
    assert frozen > 0
    settle_heap()
    assert gc.get_freeze_count() == frozen

    class Node:
        pass
    a = Node()
    a.me = a
    ref = weakref.ref(a)
    del a
    gc.collect()
    assert ref() is None
