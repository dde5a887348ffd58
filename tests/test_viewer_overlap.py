"""The live design map solved on a worker thread while the frame goes on (explorer.viewer.mapjobs,
ViewerState.map_overlap, figure.prebuild_cards): the same maps, the same canvas, the same pixels
as the frame that solves the map first and draws after."""
import math
import os
import subprocess
import sys
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import explorer.figure.figure as F
from explorer.figure.canvas import KINDS
from explorer.model.errors import InputError
from explorer.model.problem import G1Problem
from explorer.viewer.mapjobs import MapJobs
from explorer.viewer.state import STEP, ViewerState

SIZE = (1280, 800)


def _state(overlap: bool) -> ViewerState:
    pb = G1Problem(0.0, 0.0, math.radians(40), 1.0, 0.0, math.radians(50), -2 / 3, 24, "design map")
    st = ViewerState([pb], "numpy", map_resolution=12, map_backend="numpy", map_overlap=overlap)
    st.key("m")
    st.key("1")                                   # alpha: the active parameter
    return st


def _items(cv) -> list:
    """Every primitive of a canvas, in the renderer's order, as comparable Python values."""
    out = []
    for k in sorted(cv.layers):
        for kind in KINDS:
            for clip, item in getattr(cv.layers[k], kind):
                parts = item if isinstance(item, tuple) else (item,)
                out.append((k, kind, clip, tuple(p.tobytes() if isinstance(p, np.ndarray) else p for p in parts)))
    return out


def test_prebuilt_cards_are_the_cards_build_figure_draws(monkeypatch):
    st = _state(True)
    try:
        drawn = []
        real = F._draw_cards
        monkeypatch.setattr(F, "_draw_cards", lambda *a, **k: (drawn.append(1), real(*a, **k))[1])
        for key in ("right", "right", "N", "up", "up"):
            if key == "N":
                st.key("4")                                        # N the active parameter
                continue
            st.key(key)
            assert st.start_map() and st.map_pending()          # the map under way on the worker
            cards = F.prebuild_cards([st.family], st.options(), SIZE, band=True)
            assert st.update_map() and not st.map_pending()
            before = len(drawn)
            got, info = F.build_figure("t", [st.family], st.options(), SIZE, sweep_axes=st.sweep_axes, cards=cards)
            assert len(drawn) == before                           # taken, not drawn again
            want, info2 = F.build_figure("t", [st.family], st.options(), SIZE, sweep_axes=st.sweep_axes)
            assert _items(got) == _items(want) and got.strings == want.strings
            assert info.cards == info2.cards and info.shown == info2.shown
            assert list(info.curves) == list(info2.curves) and len(info.maps) == len(info2.maps) == 2
        st.key("down")                                             # a map seen lately: kept, not solved
        assert not st.start_map() and not st.map_pending() and st.update_map()
    finally:
        st.close()


def test_cards_laid_out_for_another_room_are_drawn_again(monkeypatch):
    st = _state(False)
    st.key("right")
    st.update_map()
    drawn = []
    real = F._draw_cards
    monkeypatch.setattr(F, "_draw_cards", lambda *a, **k: (drawn.append(1), real(*a, **k))[1])
    no_band = F.prebuild_cards([st.family], st.options(), SIZE, band=False)          # the room without a band
    got, _ = F.build_figure("t", [st.family], st.options(), SIZE, cards=no_band)
    want, _ = F.build_figure("t", [st.family], st.options(), SIZE)
    assert len(drawn) == 3 and _items(got) == _items(want)
    other = F.prebuild_cards([st.family], replace(st.options(), comb=True), SIZE, band=True)    # other inputs
    got, _ = F.build_figure("t", [st.family], st.options(), SIZE, cards=other)
    assert len(drawn) == 5 and _items(got) == _items(want)


def test_the_worker_solves_the_maps_the_frame_would():
    a, b = _state(True), _state(False)
    try:
        for key in ("right", "right", "left", "left", "4", "up"):
            for st in (a, b):
                st.key(key)
                st.update_map()
            assert a.map_key() == b.map_key() and a.message == b.message == ""
            assert np.array_equal(a.design.energy, b.design.energy, equal_nan=True)
            for name in ("count", "status", "shape"):
                assert np.array_equal(getattr(a.design, name), getattr(b.design, name)), name
            assert a.map_ms > 0 and b.map_ms > 0
    finally:
        a.close()


def test_a_map_the_worker_cannot_solve_says_why():
    st = _state(True)

    def fail(key):
        raise InputError("no such map")
    st._jobs = MapJobs(fail)
    try:
        st.key("right")
        assert st.map_pending()
        assert st.update_map() is False
        assert st.message == "design map: no such map" and st.design is None
    finally:
        st.close()


def test_map_jobs_drop_the_queued_and_keep_the_finished():
    gate, begun = threading.Event(), []

    def solve(key):
        begun.append(key)
        if key == "a":
            assert gate.wait(10)
        return f"map {key}"
    jobs = MapJobs(solve)
    try:
        jobs.start("a")
        while not begun:                                  # "a" under way on the worker
            threading.Event().wait(0.001)
        jobs.start("b")                                   # queued behind it
        jobs.start("c")                                   # "b" has not begun: dropped
        assert not jobs.pending("b") and jobs.pending("a") and jobs.pending("c")
        gate.set()
        grid, seconds = jobs.take("c")
        assert grid == "map c" and seconds >= 0 and begun == ["a", "c"]
        (k, grid_a, seconds_a), = jobs.done(other_than="c")
        assert (k, grid_a) == ("a", "map a") and seconds_a > 0 and not jobs.pending("a")
        assert jobs.take("nothing") is None
    finally:
        jobs.close()


def test_overlap_is_for_maps_on_a_gpu(monkeypatch):
    monkeypatch.delenv("DLAC_MAP_OVERLAP", raising=False)
    st = _state(None)                                    # numpy: the default keeps the map in the frame
    assert st.map_overlap is False and st.start_map() is False
    st.key("right")
    assert st.update_map() and st.design is not None


def test_painter_with_the_worker_draws_the_same_pixels(gl):
    from explorer.viewer.interactive import Painter
    a, b = _state(True), _state(False)
    for st in (a, b):                                  # the same status line (it shows the solves' times)
        st.status_line = lambda st=st: f"\u03b1 = {st.edit.alpha}"
    pa, pb = Painter(gl), Painter(gl)
    try:
        for key in ("right", "right", "left"):
            a.key(key)
            b.key(key)
            ia, ib = pa.paint(a, "t", (900, 560)), pb.paint(b, "t", (900, 560))
            assert np.array_equal(pa.target.read(), pb.target.read())
            assert ia.cards == ib.cards and len(ia.maps) == len(ib.maps) == 2
    finally:
        a.close()
        pb.release()                                     # the last target made first (Target.release)
        pa.release()


@pytest.mark.parametrize("overlap", [False, True])
def test_map_frame_time_says_whether_it_overlapped(gl, overlap):
    from explorer.viewer.interactive import map_frame_time
    stats = {}
    t = map_frame_time("numpy", 12, repeats=2, size=(640, 400), ctx=gl, stats=stats, overlap=overlap)
    assert t.shape == (2,) and stats["overlap"] is overlap and np.all(stats["solve"] > 0)


def test_the_overlap_switch(monkeypatch):
    from explorer.viewer import mapjobs
    from explorer.viewer.mapjobs import apart, backend_kind, overlap_default
    kinds = {"g": "gpu", "c": "cpu"}.get
    asked = []
    kind = lambda name: (asked.append(name), kinds(name))[1]  # noqa: E731
    assert overlap_default("g", {}, kind=kind) is False and asked == []      # off until measured on a GPU: not asked
    monkeypatch.setattr(mapjobs, "OVERLAP_ON_GPU", True)
    assert overlap_default("g", {}, kind=kind) is True
    assert overlap_default("c", {}, kind=kind) is False and asked == ["g", "c"]
    assert overlap_default("g", {"DLAC_MAP_OVERLAP": " 0 "}, kind=kind) is False
    monkeypatch.setattr(mapjobs, "OVERLAP_ON_GPU", False)
    assert overlap_default("g", {"DLAC_MAP_OVERLAP": "1"}, kind=kind) is True
    assert overlap_default("c", {"DLAC_MAP_OVERLAP": "1"}, kind=kind) is True
    with pytest.raises(InputError, match="DLAC_MAP_OVERLAP='yes': expected 0 or 1"):
        overlap_default("g", {"DLAC_MAP_OVERLAP": "yes"}, kind=kind)
    assert backend_kind("numpy") == "cpu" and backend_kind("no such backend") == "cpu"
    assert apart("opencl:pocl:0", "warp:cuda:0") and apart("numpy", "numpy") and apart("warp:cpu", "opencl:nvidia:0")
    assert apart("opencl:pocl:0", "opencl:nvidia:0")
    assert not apart("warp:cpu", "warp:cuda:0") and not apart("opencl:nvidia:0", "opencl:nvidia:0")
    from explorer.viewer.mapjobs import live_default
    assert live_default({}) and live_default({"DLAC_MAP_OVERLAP": "1"}) and not live_default({"DLAC_MAP_OVERLAP": " 0"})
    with pytest.raises(InputError, match="DLAC_MAP_OVERLAP='on': expected 0 or 1"):
        live_default({"DLAC_MAP_OVERLAP": "on"})


def test_the_curve_solve_waits_where_both_use_one_library(monkeypatch):
    """warp:cpu for the curve panel beside a map on Warp: the map's job starts only once the
    curve panel's problem is solved (Warp's runtime is not shared between two threads)."""
    order = []
    st = _state(True)
    try:
        st.backend, st.map_backend = "warp:cpu", "warp:cuda:0"
        st._solve = lambda pb: (order.append(("curve", st._jobs.pending(st.map_key()))), st.family)[1]
        st.key("right")
        assert order == [("curve", False)] and not st.map_pending()
        st.backend = "opencl:pocl:0"
        st.key("right")
        assert order[-1] == ("curve", True)                     # apart: the map under way first
    finally:
        st.close()


def test_the_worker_thread_solves_a_map_on_every_backend(backend):
    """design_cells on the worker thread (as the live map solves on a GPU) gives the cells the
    calling thread gives, while the calling thread solves the curve panel's problem on numpy."""
    from explorer.pipeline.design import design_cells
    from explorer.pipeline.solve import solve_problems
    th = np.linspace(-80.0, 80.0, 10)
    want = design_cells(th, th, -0.6, 24, backend=backend)
    jobs = MapJobs(lambda key: design_cells(th, th, key, 24, backend=backend))
    try:
        jobs.start(-0.6)
        fam = solve_problems([G1Problem(0, 0, math.radians(60), 1, 0, math.radians(20), -2 / 3, 39)])[0]
        got, _ = jobs.take(-0.6)
    finally:
        jobs.close()
    assert fam.chosen is not None
    for name in ("count", "status", "shape", "n"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name
    assert np.array_equal(got.energy, want.energy, equal_nan=True)


def test_view_with_a_bad_overlap_switch_says_so(xdisplay, tmp_path):
    """`dlac view` with DLAC_MAP_OVERLAP=yes: one line and exit 2, no screenshot (it was an
    internal error: the window's close met no state)."""
    shot = tmp_path / "v.png"
    env = {**os.environ, "DISPLAY": xdisplay, "DLAC_MAP_OVERLAP": "yes"}
    env.pop("WAYLAND_DISPLAY", None)
    r = subprocess.run([sys.executable, "-m", "explorer", "view", "figure11", "--backend", "numpy", "--script", "m",
                        "--screenshot", str(shot)], cwd=Path(__file__).resolve().parents[1], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip() == "dlac: error: DLAC_MAP_OVERLAP='yes': expected 0 or 1"
    assert not shot.exists()


def _gated_state():
    """A live-map state (ViewerState.live_map) whose map solve waits for the test's gate."""
    st = _state(True)
    gate, woken = threading.Event(), []
    solve = st._solve_map
    st._solve_map = lambda key: (gate.wait(10), solve(key))[1]
    st._jobs._solve = st._solve_map
    assert st.live_map(on_ready=lambda: woken.append(1))
    return st, gate, woken


def _first_map(st, gate):
    """The first map of a gated live state, through the gate: started, solved, drawn."""
    gate.set()
    assert st.update_map() is False                      # not waited for: under way
    assert _wait(lambda: st._jobs.ready(st.map_key())) and st.update_map()
    assert st.design.alpha == st.edit.alpha
    gate.clear()


def _wait(cond, seconds=10.0):
    import time
    t = time.monotonic()
    while not cond() and time.monotonic() - t < seconds:
        time.sleep(0.005)
    return cond()


def test_live_map_frames_do_not_wait_for_the_map():
    """live_map (the window's loop): a frame after a changed alpha keeps the map it has, says
    that the new one is under way, and draws the new one once the worker has it (woken)."""
    st, gate, woken = _gated_state()
    try:
        _first_map(st, gate)
        before = st.design
        st.key("right")
        assert st.update_map() is False and st.design is before and st.map_behind()
        assert "under way" in st.status_line() and not st.map_arrived()
        gate.set()
        assert _wait(st.map_arrived) and woken
        assert st.update_map() and st.design.alpha == st.edit.alpha and not st.map_behind()
        assert "under way" not in st.status_line()
    finally:
        gate.set()
        st.close()


def test_live_map_shows_the_latest_map_passed_on_the_way():
    """Two alpha steps while the first step's map is solved: once that map is done the frame
    shows it (not the one before it) while the second step's is still solved."""
    st, gate, _ = _gated_state()
    try:
        _first_map(st, gate)
        a0 = st.design.alpha
        second = threading.Event()
        solve = st._jobs._solve
        a1 = round(a0 + STEP["alpha"], 10)
        st._jobs._solve = lambda key: (second.wait(10) if key[0] != a1 else None, solve(key))[1]
        st.key("right")
        assert st.edit.alpha == a1
        assert st.update_map() is False                  # the first step's job under way
        st.key("right")
        assert st.update_map() is False and st.design.alpha == a0
        gate.set()                                       # the first step's map goes through
        assert _wait(st.map_arrived)
        assert st.update_map() is True and st.design.alpha == a1 and st.map_behind()
        second.set()
        assert _wait(st.map_arrived) and st.update_map() and st.design.alpha == st.edit.alpha
    finally:
        gate.set()
        st.close()


def test_a_click_on_an_older_map_opens_that_maps_problem():
    """While the new map is solved the frame shows the older one; a click on one of its cells
    loads the problem the hover showed: that map's alpha with the cell's tangents."""
    st, gate, _ = _gated_state()
    try:
        _first_map(st, gate)
        shown = st.design
        st.key("right")
        assert st.update_map() is False and st.design is shown
        i, j = 3, 7
        assert st.open_cell(float(shown.theta0[i]), float(shown.theta1[j]), shown)
        e = st.edit
        assert (e.alpha, e.theta0, e.theta1) == (shown.alpha, float(shown.theta0[i]), float(shown.theta1[j]))
        assert st.family.problem.alpha == shown.alpha
        st.undo()
        assert st.edit.alpha != shown.alpha                # one undo step back to the alpha edited
    finally:
        gate.set()
        st.close()


def test_live_map_takes_a_backend_of_its_own_where_the_curve_panel_shares_it(monkeypatch):
    """The curve panel and the map on one OpenCL device: the map gets an object of its own
    (own context and queue, kernels.own_backend); on Warp (one runtime) live_map stays off."""
    import kernels
    st = _state(True)
    try:
        made = []
        monkeypatch.setattr("explorer.viewer.state.own_backend", lambda name: (made.append(name), object())[1])
        st.backend = st.map_backend = "opencl:pocl:0"
        assert st.live_map() and made == ["opencl:pocl:0"] and st._apart() and st.map_wait is False
        st2 = _state(True)
        try:
            st2.backend = st2.map_backend = "warp:cpu"
            monkeypatch.setattr("explorer.viewer.state.own_backend", kernels.own_backend)
            assert st2.live_map() is False and st2.map_wait is True
        finally:
            st2.close()
    finally:
        st.close()


def test_own_backend_solves_the_map_of_the_shared_one(backend):
    """kernels.own_backend: for numpy and OpenCL another object (OpenCL: its own context and
    queue), whose design cells are the shared object's; Warp and auto are refused."""
    from kernels import BackendError, own_backend
    from explorer.pipeline.design import design_cells
    if backend.name.startswith("warp"):
        with pytest.raises(BackendError, match="numpy and OpenCL devices only"):
            own_backend(backend.name)
        return
    mine = own_backend(backend.name)
    assert mine is not backend and mine.name == backend.name
    if backend.name.startswith("opencl"):
        assert mine.ctx is not backend.ctx and mine.queue is not backend.queue
    th = np.linspace(-80.0, 80.0, 9)
    want, got = design_cells(th, th, -0.6, 24, backend=backend), design_cells(th, th, -0.6, 24, backend=mine)
    for name in ("count", "status", "shape", "n"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name
    assert np.array_equal(got.energy, want.energy, equal_nan=True)
    if backend.name.startswith("opencl"):                # its programs go with it, not into the shared cache
        import kernels.opencl.backend as ob
        assert mine._kernels.programs and all(p.context == mine.ctx for p in mine._kernels.programs.values())
        assert all(p.context != mine.ctx for built in ob._programs.values() for p in built.values())
    with pytest.raises(BackendError):
        own_backend("auto")


def test_live_map_waits_a_while_for_a_map_that_is_quick():
    """live_map: where the last map took at most MAP_WAIT_S the frame waits (that long at most)
    and shows its own map; where it took longer the frame goes on at once."""
    import time

    from explorer.viewer import state as S
    st = _state(True)
    try:
        st._solve_map = lambda key: (time.sleep(0.01), st._made.append(key), st.design)[1]
        st._jobs._solve = st._solve_map
        st._made = []
        st.update_map()
        assert st.live_map()
        st._full_ms = 0.5 * 1e3 * S.MAP_WAIT_S               # the last map was quick
        st.key("right")
        assert st.update_map() is True and st._design_key == st.map_key() and not st.map_behind()
        st._full_ms = 3 * 1e3 * S.MAP_WAIT_S                 # a slow one: not waited for
        st.key("right")
        t = time.perf_counter()
        assert st.update_map() is False and time.perf_counter() - t < S.MAP_WAIT_S and st.map_behind()
        assert _wait(st.map_arrived) and st.update_map() and st._design_key == st.map_key()
    finally:
        st.close()


class _Grid:
    """What the state keeps of a map: its data and its cells' shape (a stand-in for DesignGrid)."""

    def __init__(self, key, cells):
        self.alpha, self.N, self.ends, self.key = key[0], key[1], (key[2], key[3]), key
        self.count = np.zeros(cells)


def test_live_map_shows_previews_while_the_edits_go_on(monkeypatch):
    """live_map with full maps slower than MAP_WAIT_S: while alpha keeps changing each frame
    starts and shows a PREVIEW_RESOLUTION map of the edited data; once the edits have paused
    PREVIEW_QUIET_S the loop's tick (poll_map) starts the full map, which the next frame shows."""
    import time

    from explorer.viewer import state as S
    pb = G1Problem(0.0, 0.0, math.radians(40), 1.0, 0.0, math.radians(50), -2 / 3, 24, "design map")
    st = ViewerState([pb], "numpy", map_resolution=80, map_backend="numpy", map_overlap=True)
    try:
        solved = []
        st._jobs._solve = lambda key: (solved.append(key), _Grid(key, (64, 64) if key[-1] == "preview" else (80, 80)))[1]
        assert st.live_map()
        st.key("m")
        st.key("1")
        assert st.update_map() and st.design.count.shape == (80, 80)                  # quick at first: waited for
        st._full_ms = 3 * 1e3 * S.MAP_WAIT_S                                          # the maps are slow here
        for _ in range(3):                                                            # alpha held on
            st.key("right")
            assert _wait(lambda: st._jobs.ready(st.map_key() + ("preview",)))
            assert st.update_map() and st.design.count.shape == (64, 64) and st.design.alpha == st.edit.alpha
            assert st.map_behind() and not st._jobs.pending(st.map_key())             # no full map yet
            assert st.map_ms == 1e3 * st._map_s[st._design_key]                       # the preview's own solve time
        st.poll_map()
        assert not st._jobs.pending(st.map_key())                                     # not paused yet: no full map
        time.sleep(S.PREVIEW_QUIET_S)
        st.poll_map()                                                                 # the edits paused: the full map
        assert st._jobs.pending(st.map_key())
        assert _wait(lambda: st._jobs.ready(st.map_key())) and st.poll_map()
        assert st.update_map() and st.design.count.shape == (80, 80) and not st.map_behind()
        assert [k[-1] == "preview" for k in solved] == [False, True, True, True, False]
        assert len(st._maps) == 2 and all(k[-1] != "preview" for k in st._maps)    # the full maps kept, not the previews
    finally:
        st.close()
