"""The live viewer's frame: re-solve the edited problem and redraw it, as fast as this machine
allows.  One code path for a drag in the window, for `--script` drags and for
frame_time() (the "viewer frame" of `dlac bench`):

    state.move(x, y, info)     the handle follows the mouse: the problem changes, and
                               FrameSolver.solve re-solves it (explorer.pipeline.solve)
    Painter.paint(state)       build_figure -> Renderer.draw into an offscreen target

The solve goes through the pipeline on the fastest usable backend: with "auto", FrameSolver
times one solve of the first problem on kernels.auto_choice(), on Warp's CPU device and on the
numpy reference, and keeps the fastest (a backend that does not start is skipped).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..model.errors import DLACError
from ..model.problem import G1Problem

RACE_REPEATS = 3


def _solve_on(backend: str, problem):
    from ..pipeline.solve import solve_problems
    return solve_problems([problem], backend=backend)[0]


def race_candidates() -> list[str]:
    """The backends worth timing for one problem at a time: the automatic choice, Warp's CPU
    device (launches cheap for small batches) and the numpy reference, each once."""
    from kernels import auto_choice, available_backends
    names = available_backends()
    out = [auto_choice()] + (["warp:cpu"] if "warp:cpu" in names else []) + ["numpy"]
    return list(dict.fromkeys(out))


def fastest_backend(problem, candidates=None, repeats: int = RACE_REPEATS) -> tuple[str, dict]:
    """(name, {name: seconds}) of the backend that solves `problem` fastest (the best of
    `repeats` solves after a first one that compiles and warms up).  A backend that fails
    is left out; numpy always works."""
    import warnings
    times = {}
    for name in candidates or race_candidates():
        try:
            with warnings.catch_warnings():            # e.g. an OpenCL compiler's notes on first use
                warnings.simplefilter("ignore")
                _solve_on(name, problem)
            best = math.inf
            for _ in range(repeats):
                t = time.perf_counter()
                _solve_on(name, problem)
                best = min(best, time.perf_counter() - t)
            times[name] = best
        except DLACError:
            raise                                   # bad data: the same on every backend
        except Exception:  # noqa: BLE001 - a backend that does not start here is no candidate
            continue
    if not times:
        return "numpy", times
    return min(times, key=times.get), times


class FrameSolver:
    """Solves the viewer's one problem on a backend ("auto": the fastest usable, timed on a
    probe problem) through explorer.pipeline.solve.solve_problems."""

    def __init__(self, backend: str = "auto", probe=None):
        self.requested = backend
        self.times: dict = {}
        if backend == "auto":
            if probe is None:
                probe = G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15), -2 / 3, 39)
            try:
                backend, self.times = fastest_backend(probe)
            except DLACError:
                backend, self.times = fastest_backend(
                    G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15), -2 / 3, 39))
        else:
            from kernels import get_backend
            get_backend(backend)                    # an unknown backend: one line, at once
        self.backend = backend

    def solve(self, problem):
        return _solve_on(self.backend, problem)


class Painter:
    """Draws the viewer's figure into an offscreen target of the frame's size (no
    multisampling: lines and dots are anti-aliased by their distance fields)."""

    def __init__(self, ctx, samples: int = 0):
        from .renderer import Renderer
        self.ctx, self.samples = ctx, samples
        self.renderer = Renderer(ctx, cache=True)
        self.target = None

    def paint(self, state, title: str, size):
        """Build and draw the figure of the state; returns the FigureInfo (panels, maps)."""
        from .figure import build_figure
        from .raster import Target
        if self.target is None or self.target.size != tuple(size):
            if self.target is not None:
                self.target.release()
            self.target = Target(self.ctx, size[0], size[1], samples=self.samples)
        canvas, info = build_figure(title, [state.family], state.options(), size,
                                    sweep_axes=state.sweep_axes, scene_families=state.scene_families)
        self.renderer.draw(canvas, self.target.msaa)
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
    from .curve_panel import TANGENT_LENGTH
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
    from .gl import create_context
    from .state import ViewerState
    if repeats < 1:
        raise DLACError(f"repeats must be at least 1, got {repeats}")
    pb = G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15), -2 / 3, int(N), f"N = {N}")
    state = ViewerState([pb], backend)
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
            stats.update(backend=state.backend, solve=np.asarray(solves), size=tuple(size))
        return out
    finally:
        painter.release()
        if own:
            ctx.release()
