"""The live viewer's frame: re-solve the edited problem and redraw it, as fast as this machine
allows.  One code path for a drag in the window, for `--script` drags and for
frame_time() (the "viewer frame" of `dlac bench`):

    state.move(x, y, info)     the handle follows the mouse: the problem changes, and the
                               state's FrameSolver re-solves it (explorer.viewer.solver)
    Painter.paint(state)       build_figure -> Renderer.draw into an offscreen target

map_frame_time() is the design map's frame (`dlac bench`'s "design map" rows): a changed alpha
to the new 256 x 256 map on screen.
"""
from __future__ import annotations

import gc
import math
import time

import numpy as np

from kernels import auto_choice

from ..model.errors import InputError
from ..model.problem import G1Problem
from ..figure.curve_panel import TANGENT_LENGTH
from ..figure.figure import build_figure, prebuild_cards
from ..figure.gl import create_context
from ..figure.raster import Target
from ..figure.renderer import Renderer
from ..figure.text import clear_string_caches
from .state import ViewerState


def settle_heap() -> None:
    """Once a process, after the viewer's first frame: collect the garbage, then gc.freeze()
    what is alive (the modules, kernels, glyph tables and caches of the start-up: some 40 000
    objects).  A full collection traverses every tracked object, 8-16 ms on the 2-core CPU, and
    it would land in some frame of a drag; frozen objects are not traversed again, and what a
    later frame leaves behind is collected as before."""
    if gc.get_freeze_count() == 0:
        gc.collect()
        gc.freeze()


class Painter:
    """Draws the viewer's figure into an offscreen target of the frame's size (no
    multisampling: lines and dots are anti-aliased by their distance fields).  Its first frame
    settles the heap (settle_heap)."""

    def __init__(self, ctx, samples: int = 0):
        self.ctx, self.samples = ctx, samples
        self.renderer = Renderer(ctx, cache=True)
        self.target = None
        self._painted = False

    def paint(self, state, title: str, size):
        """Build and draw the figure of the state; returns the FigureInfo (panels, maps)."""
        if self.target is None or self.target.size != tuple(size):
            if self.target is not None:
                self.target.release()
            self.target = Target(self.ctx, size[0], size[1], samples=self.samples)
        cards = None
        if hasattr(state, "update_map"):
            if state.start_map():                  # the map on the worker: its card drawn meanwhile
                cards = prebuild_cards([state.family], state.options(), size, band=True)
            state.update_map()                     # the design map, where alpha, N or the ends changed
        canvas, info = build_figure(title, [state.family], state.options(), size, sweep_axes=state.sweep_axes,
                                    cards=cards)
        self.renderer.draw(canvas, self.target.msaa)
        if not self._painted:
            self._painted = True
            settle_heap()
        return info

    def release(self):
        if self.target is not None:
            self.target.release()
        self.renderer.release()


def drag_path(state, info, handle: str, target, steps: int):
    """Pixels from the handle's position to `target` (a world point for start / end, degrees
    for theta0 / theta1), in `steps` equal moves; the view is the one the press will hold."""
    panel = info.curves[0]
    p0 = np.asarray(panel.handles[handle], float)
    e = state.edit
    if handle in ("start", "end"):
        goal = panel.view.to_px(np.asarray(target, float))
        return [p0 + (goal - p0) * (k / steps) for k in range(1, steps + 1)]
    fam = state.family
    L = TANGENT_LENGTH * fam.frame.ell
    a0 = getattr(e, handle)
    out = []
    for k in range(1, steps + 1):
        a = math.radians(a0 + (float(target) - a0) * k / steps)
        u = np.array([math.cos(a), math.sin(a)])
        w = np.asarray(e.end) + L * u if handle == "theta1" else np.asarray(e.start) - L * u
        out.append(panel.view.to_px(w))
    return out


def frame_time(backend: str = "auto", N: int = 39, repeats: int = 30, size=(1280, 800), ctx=None,
               stats: dict | None = None) -> np.ndarray:
    """Seconds per frame of a drag of the end-tangent handle of an S-shaped problem (alpha = -2/3,
    theta0 = 60 deg, theta1 from 15 deg to 35 deg, N), offscreen: each frame moves the handle
    (re-solving the family) and redraws the figure, exactly as a drag frame of `dlac view`
    (the window then only copies the picture to the screen).  Returns `repeats` times; a
    `stats` dict gets the backend used ("auto": the fastest, see FrameSolver) and the
    seconds of each frame's solve."""
    if repeats < 1:
        raise InputError(f"repeats must be at least 1, got {repeats}")
    pb = G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15), -2 / 3, int(N), f"N = {N}")
    state = ViewerState([pb], backend)
    clear_string_caches()                   # a drag's labels are new strings, as in a session's first drag
    own = ctx is None
    ctx = create_context() if own else ctx
    painter = Painter(ctx)
    try:
        info = painter.paint(state, "viewer frame", size)
        path = drag_path(state, info, "theta1", 35.0, repeats)
        x, y = info.curves[0].handles["theta1"]
        state.press(x, y, info)
        out = np.empty(repeats)
        solves = []
        for k, (x, y) in enumerate(path):
            t = time.perf_counter()
            state.move(x, y, info)
            solves.append(state.solve_ms / 1e3)
            info = painter.paint(state, "viewer frame", size)
            ctx.finish()
            out[k] = time.perf_counter() - t
            state.frame_ms = 1e3 * out[k]
        state.release(x, y, info)
        if stats is not None:
            solve = np.asarray(solves)
            stats.update(backend=state.backend, solve=solve, draw=out - solve, size=tuple(size))
        return out
    finally:
        painter.release()
        if own:
            ctx.release()


def _map_state(backend: str, resolution: int, N: int, overlap: bool | None = None) -> ViewerState:
    """The design map's timed problem (start (0, 0), end (1, 0), theta0 = 40 deg, theta1 = 50
    deg, alpha -2/3, N) in a viewer state with its map on `backend` at resolution, as `dlac view`
    makes it ("auto": the curve panel races the one problem, FrameSolver)."""
    pb = G1Problem(0.0, 0.0, math.radians(40), 1.0, 0.0, math.radians(50), -2 / 3, int(N), "design map")
    return ViewerState([pb], backend, map_resolution=resolution,
                       map_backend=auto_choice() if backend == "auto" else backend, map_overlap=overlap)


def map_frame_time(backend: str = "auto", resolution: int = 256, N: int = 24, repeats: int = 3,
                   size=(1280, 800), ctx=None, stats: dict | None = None, overlap: bool | None = None) -> np.ndarray:
    """Seconds from a changed alpha to the new design map on screen (offscreen), the live
    viewer's path: alpha steps by one key press (the one problem re-solved), the frame solves
    the resolution x resolution map again as one batch on `backend` (explorer.pipeline.design)
    and draws it beside the family.  The problem: start (0, 0), end (1, 0), theta0 = 40 deg,
    theta1 = 50 deg, alpha from -2/3, N; the map over -90..90 deg of each tangent.  A `stats`
    dict gets the map's backend ("backend") and the curve panel's ("curve_backend": on "auto" the
    fastest for one problem, FrameSolver), the map's solve seconds of each frame ("solve"), the
    rest ("draw") and the seconds of one key back to the last alpha but one ("back": its map
    kept, not solved again).  Every timed frame steps alpha up (a map not seen before).
    overlap: the map solved on a worker thread while the frame goes on (ViewerState.map_overlap;
    None: mapjobs.overlap_default); "solve" is then the worker's time, and "draw" the frame's
    time beyond it ("overlap" in stats says which)."""
    if repeats < 1:
        raise InputError(f"repeats must be at least 1, got {repeats}")
    state = _map_state(backend, resolution, N, overlap)
    own = ctx is None
    ctx = create_context() if own else ctx
    painter = Painter(ctx)
    clear_string_caches()                   # the labels of each alpha drawn anew (see frame_time)
    try:
        state.key("m")
        state.key("1")                                   # alpha: the active parameter
        painter.paint(state, "design map", size)        # warm: the map solved once, kernels built
        out, solves = np.empty(repeats), []
        for k in range(repeats):                         # a new alpha each frame: no map from the cache
            t = time.perf_counter()
            state.key("right")
            painter.paint(state, "design map", size)
            ctx.finish()
            out[k] = time.perf_counter() - t
            solves.append(state.map_ms / 1e3)
        t = time.perf_counter()
        state.key("left")                                # a key back: the map kept (ViewerState.MAP_CACHE)
        painter.paint(state, "design map", size)
        ctx.finish()
        back = time.perf_counter() - t
        if stats is not None:
            solve = np.asarray(solves)
            stats.update(backend=state.map_backend, curve_backend=state.backend, solve=solve, draw=out - solve,
                         size=tuple(size), cells=int(state.design.count.size) if state.design is not None else 0,
                         back=back, overlap=state.map_overlap)
        return out
    finally:
        state.close()
        painter.release()
        if own:
            ctx.release()


def held_key_time(backend: str = "auto", live: bool = True, resolution: int = 256, N: int = 24,
                  seconds: float = 2.0, period: float = 0.033, size=(1280, 800), ctx=None) -> dict:
    """alpha held on with the design map shown (a key every `period` seconds for `seconds`, as a
    key's auto-repeat sends them), the frames drawn as the window's own loop draws them: on a
    key, and with live (ViewerState.live_map: frames that do not wait for the map) also when a
    map is ready (its previews meanwhile, state.PREVIEW_RESOLUTION).  Offscreen, the
    problem of map_frame_time.  Returns {"frames": seconds of each frame, "maps": the full maps
    shown, "previews": the previews shown, "last": seconds from the last key to its full map on
    screen (the frame under way included), "backend", "map_backend", "live"}."""
    if not (seconds > 0 and period > 0):
        raise InputError(f"seconds and period must be positive, got {seconds}, {period}")
    state = _map_state(backend, resolution, N)
    own = ctx is None
    ctx = create_context() if own else ctx
    painter = Painter(ctx)
    clear_string_caches()

    def frame():
        painter.paint(state, "design map", size)
        ctx.finish()

    try:
        state.key("m")
        state.key("1")
        frame()                                          # the first map, waited for
        live = bool(live) and state.live_map()
        full = (len(state.map_axes[0]), len(state.map_axes[1]))

        def settled():                                   # the edited data's full map on screen
            d = state.design
            return d is not None and d.alpha == state.edit.alpha and d.count.shape == full

        def settle():
            while not settled():
                if state.poll_map() or not state.map_behind():
                    frame()
                else:
                    time.sleep(0.001)
            return time.perf_counter()

        if live:                                         # warm: the map's own backend builds its programs
            state.key("right")
            frame()
            settle()
        times, maps, previews = [], set(), set()
        t0 = nxt = time.perf_counter()
        key_at = t0
        while time.perf_counter() - t0 < seconds:
            now = time.perf_counter()
            due = now >= nxt
            if due:
                state.key("right")
                key_at, nxt = now, max(nxt + period, now)
            if not (due or live and state.poll_map()):
                time.sleep(0.001)                        # the loop waits for an event (a key, a map)
                continue
            t = time.perf_counter()
            frame()
            times.append(time.perf_counter() - t)
            d = state.design
            if d is not None:
                (maps if d.count.shape == full else previews).add(d.alpha)
        shown_at = settle()                              # the last key's full map
        return dict(frames=np.asarray(times), maps=len(maps), previews=len(previews), last=shown_at - key_at,
                    backend=state.backend, map_backend=state.map_backend, live=live)
    finally:
        state.close()
        painter.release()
        if own:
            ctx.release()
