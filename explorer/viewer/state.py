"""The live viewer's state, apart from any window: the G1 data being edited, the family solved
on the selected backend, the picked member, panel toggles, zoom and pan, the handle being
dragged and the undo history.  Keys arrive as names ("left", "tab", "m", ...) and the mouse as
pixel positions with the FigureInfo of the last frame (press / move / release), so that tests
and --script drive exactly what the window does.

Design by hand: drag the start and end points and the two tangent handles (the free ends of
the end-tangent arrows) with the left button; the family re-solves on every move.  Shift
snaps: tangents to whole degrees, points to a grid of 0.01 of the chord (its length when the
drag began).  While a handle is dragged the view holds still (it stays held afterwards; r
frames the curves again).  Every edit can be undone (ctrl+z or u) and redone (ctrl+y,
ctrl+shift+z or y); so can opening another problem (PgUp/PgDn, a click on the design map).

The design map (m): map_resolution x map_resolution problems over (theta0, theta1) at the
edited alpha, N and ends (explorer.pipeline.design, one batch on map_backend), solved again
whenever one of those changes (a drag of an end point or a right-drag of alpha or N: when it
is let go); the mouse over a
cell shows that problem's numbers (map_hover), a click loads it into the curve panel.  With
map_overlap (DLAC_MAP_OVERLAP=1; mapjobs.overlap_default) the map is solved on a worker thread
(MapJobs) while the frame goes on: the curve panel's solve on a CPU backend and the drawing of
its card.  The window's own loop takes live_map: the map always on the worker, and frames that
do not wait for it (they draw the map they have until the new one is ready; where the full map
is slow, a PREVIEW_RESOLUTION preview while the edits go on, the full map once they pause).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from kernels import auto_choice, own_backend

from ..model.errors import DLACError, InputError
from ..model.problem import G1Problem
from ..model.problems import as_problems
from ..pipeline.design import design_cells, grid_axes
from ..figure.curve_panel import HANDLES, feasible
from ..figure.design_map import DesignGrid, cell_index
from ..figure.figure import FigureOptions
from ..figure.layout import fmt, fmt_alpha
from .mapjobs import MapJobs, apart, backend_kind, overlap_default
from .solver import FrameSolver

PARAMS = ("alpha", "theta0", "theta1", "N")
STEP = {"alpha": 0.02, "theta0": 0.5, "theta1": 0.5, "N": 1}
LABEL = {"alpha": "\u03b1", "theta0": "\u03b8\u2080", "theta1": "\u03b8\u2081", "N": "N"}
HELP = ("drag the end points and tangent tips (shift: snap to 1\u00b0 / 0.01 chord) \u00b7 ctrl+z, u: undo \u00b7 "
        "ctrl+y, y: redo \u00b7 1-4: \u03b1 \u03b8\u2080 \u03b8\u2081 N \u00b7 \u2190/\u2192, right-drag: change it \u00b7 "
        "Tab, click: pick a curve \u00b7 drag: pan \u00b7 wheel, +/\u2212: zoom \u00b7 r: reframe \u00b7 "
        "m: maps (hover a design cell for its numbers, click to open it) \u00b7 c: comb \u00b7 PgUp/PgDn: problem \u00b7 s: save PNG \u00b7 "
        "h: help \u00b7 q: quit")
KEYS = {"1", "2", "3", "4", "left", "right", "up", "down", "shift+left", "shift+right", "tab",
        "shift+tab", "m", "c", "r", "h", "plus", "minus", "page_up", "page_down", "s", "q", "escape",
        "u", "y", "ctrl+z", "ctrl+y", "ctrl+shift+z"}
UNDO_KEYS, REDO_KEYS = {"u", "ctrl+z"}, {"y", "ctrl+y", "ctrl+shift+z"}
GRAB_PX = 12.0           # a press within this many pixels of a handle grabs it
CLICK_PX = 3.0           # a press and release closer than this is a click
DRAG_PX = 6.0            # pixels of right-drag per parameter step
SNAP_DEG = 1.0           # shift-snapping of the tangent directions
SNAP_CHORD = 0.01        # shift-snapping of the points: this share of the chord
HISTORY = 500            # undo steps kept
SIMPLIFY_PX = 0.25       # the thin family members may deviate by this much (pixels)
MAP_RESOLUTION = 256     # the design map's cells an axis
MAP_CACHE = 8            # design maps kept (by alpha, N, ends): undo or a key back shows one at once
NUMPY_MAP_RESOLUTION = 48   # on the numpy reference (256 x 256 problems take minutes there)
MAP_WAIT_S = 0.05        # live_map: a frame waits this long for a map whose last one took no longer
PREVIEW_RESOLUTION = 64  # live_map, maps slower than MAP_WAIT_S: the cells an axis of the map shown while
PREVIEW_QUIET_S = 0.12   # the edits go on; the full map once they have paused this long


@dataclass
class Edit:
    alpha: float
    theta0: float          # degrees
    theta1: float          # degrees
    N: int
    start: tuple
    end: tuple
    name: str


@dataclass
class Gesture:
    """A mouse drag in progress: what it moves, where it began and the state to undo to."""
    kind: str              # "handle", "pan" or "param"
    x0: float
    y0: float
    x: float
    y: float
    handle: str | None = None
    offset: tuple = (0.0, 0.0)      # the handle's pixel minus the cursor's at the press
    grid: float = 0.0               # point snapping step (world), from the chord at the press
    steps: int = 0                  # parameter steps applied (right-drag)
    before: tuple | None = None     # the snapshot to undo to
    changed: bool = False


def _wrap_deg(d: float) -> float:
    return (d + 180.0) % 360.0 - 180.0


class ViewerState:
    def __init__(self, problems, backend: str = "numpy", index: int = 0, solve=None, sweep_axes=None,
                 map_resolution=None, map_backend: str | None = None, map_overlap: bool | None = None):
        self.problems, self.backend = problems, backend
        cols = as_problems(problems)
        self.map_backend = map_backend or (auto_choice() if backend == "auto" else backend)
        if map_resolution is None:                     # by backend: a map within a second or so
            map_resolution = NUMPY_MAP_RESOLUTION if self.map_backend == "numpy" else MAP_RESOLUTION
        res = map_resolution if isinstance(map_resolution, tuple) else (map_resolution, map_resolution)
        self.map_axes = (grid_axes(cols, res[0])[0], grid_axes(cols, res[1])[1])   # degrees
        pr = (min(res[0], PREVIEW_RESOLUTION), min(res[1], PREVIEW_RESOLUTION))
        self._preview_axes = None if pr == tuple(res) else (grid_axes(cols, pr[0])[0], grid_axes(cols, pr[1])[1])
        self._full_ms = 0.0                            # the last full map's solve (live_map: previews where slow)
        self._edit_key, self._edit_t = None, 0.0       # the data of the last edit of the map's data, and when
        self.design: DesignGrid | None = None
        self._design_key = None
        self._maps: dict = {}                          # the last MAP_CACHE maps by map_key (undo, a key back)
        self._map_s: dict = {}                         # the worker's seconds of the maps it solved, by key
        self.map_ms = 0.0                              # the last design map's solve
        # the map on a worker thread while the frame goes on (MapJobs): mapjobs.overlap_default
        # (DLAC_MAP_OVERLAP; never by default on a CPU, whose cores the map's solve takes)
        self.map_overlap = overlap_default(self.map_backend) if map_overlap is None else bool(map_overlap)
        self.map_wait = True                           # a frame waits for its map (live_map: it does not)
        self._map_be = None                            # the map's own backend object (live_map), else by name
        self.on_map_ready = None                       # called on the worker when a map's job ends (live_map)
        self._jobs = MapJobs(self._solve_map, on_done=self._map_done)
        self.map_hover: dict | None = None             # the numbers of the design cell under the mouse
        self.map_seen: dict | None = None              # the last ones shown (the summary's)
        self.solver = None
        if solve is None:
            self.solver = FrameSolver(backend, probe=problems[index % len(problems)])
            solve = self.solver.solve
            self.backend = self.solver.backend
        self._solve = solve
        self.sweep_axes = dict(sweep_axes or {})
        self.active = "theta1"
        self.show_map = self.show_comb = False
        self.show_help = True
        self.message = ""
        self.family = None
        self.solve_ms = 0.0
        self.frame_ms = 0.0                            # the last frame drawn (set by the window)
        self.quit = False
        self.save_requested = False
        self.gesture: Gesture | None = None
        self.hover: str | None = None
        self.view_lock: tuple | None = None            # (cx, cy, scale) while the view is held
        self.history: list[tuple] = []
        self.future: list[tuple] = []
        self.load(index, remember=False)

    # --- data --------------------------------------------------------------------------------
    def _edit_of(self, index: int) -> Edit:
        pb = self.problems[index]
        return Edit(pb.alpha, round(math.degrees(pb.theta0), 9), round(math.degrees(pb.theta1), 9),
                    pb.N, (pb.x0, pb.y0), (pb.x1, pb.y1), pb.name)

    def load(self, index: int, remember: bool = True):
        if remember:
            self.remember()
        self.index = index % len(self.problems)
        self.edit = self._edit_of(self.index)
        self.pick = None
        self.reset_view()
        self.resolve()

    def problem(self) -> G1Problem:
        e = self.edit
        name = e.name or f"problem {self.index + 1}"
        if e != self._edit_of(self.index):
            name += " (edited)"
        return G1Problem(e.start[0], e.start[1], math.radians(e.theta0), e.end[0], e.end[1],
                         math.radians(e.theta1), e.alpha, int(e.N), name)

    def resolve(self):
        """Solve the edited problem on the backend; bad data keeps the last family, says why.
        Where the design map overlaps the frame and this solve runs on a CPU backend of another
        library (mapjobs.apart), the map of the edited data starts first (start_map), so that
        the two solve side by side."""
        if self.map_overlap and self._map_due() and self._apart() and \
                backend_kind(self.backend) == "cpu":             # (asked only where a map is due)
            self.start_map()                                     # (live_map, the edits going on: its preview)
        t = time.perf_counter()
        try:
            fam = self._solve(self.problem())
        except DLACError as e:
            self.message = str(e)
            return False
        self.solve_ms = 1e3 * (time.perf_counter() - t)
        self.family, self.message = fam, ""
        if self.pick is not None and self.pick not in feasible(fam):
            self.pick = None
        return True

    def change(self, param: str, steps: int, remember: bool = True) -> bool:
        if remember:
            self.remember()
        e = self.edit
        if param == "N":
            e.N = int(min(400, max(2, e.N + steps)))
        elif param == "alpha":
            a = round(e.alpha + steps * STEP["alpha"], 10)
            if abs(a - 1.0) < 1e-9:                     # alpha = 1 is excluded (a = 0)
                a = round(a + math.copysign(STEP["alpha"], steps), 10)
            e.alpha = a
        else:
            setattr(e, param, round(getattr(e, param) + steps * STEP[param], 10))
        self.pick = None
        return self.resolve()

    # --- undo ----------------------------------------------------------------------------------
    def snapshot(self) -> tuple:
        return (self.index, replace(self.edit))

    def remember(self, snap: tuple | None = None):
        """Push the state to undo to (default: the current one); a new edit clears the redo list."""
        self.history.append(snap or self.snapshot())
        del self.history[:-HISTORY]
        self.future.clear()

    def _restore(self, snap: tuple):
        index, edit = snap
        if index != self.index:
            self.reset_view()
        self.index, self.edit = index, replace(edit)
        self.pick = None
        self.resolve()

    def undo(self) -> bool:
        if not self.history:
            self.message = "nothing to undo"
            return False
        self.future.append(self.snapshot())
        self._restore(self.history.pop())
        return True

    def redo(self) -> bool:
        if not self.future:
            self.message = "nothing to redo"
            return False
        self.history.append(self.snapshot())
        self._restore(self.future.pop())
        return True

    # --- keys ----------------------------------------------------------------------------------
    def key(self, name: str):
        if name not in KEYS:
            raise InputError(f"unknown key {name!r}; known: {', '.join(sorted(KEYS))}")
        if name in ("1", "2", "3", "4"):
            self.active = PARAMS[int(name) - 1]
        elif name in ("left", "right", "down", "up", "shift+left", "shift+right"):
            sign = 1 if name.endswith(("right", "up")) else -1
            self.change(self.active, sign * (10 if name.startswith("shift") else 1))
        elif name in ("tab", "shift+tab"):
            self.cycle_pick(-1 if name == "shift+tab" else 1)
        elif name in UNDO_KEYS:
            self.undo()
        elif name in REDO_KEYS:
            self.redo()
        elif name == "m":
            self.show_map = not self.show_map
        elif name == "c":
            self.show_comb = not self.show_comb
        elif name == "h":
            self.show_help = not self.show_help
        elif name == "r":
            self.reset_view()
        elif name in ("plus", "minus"):
            f = 1.25 if name == "plus" else 0.8
            if self.view_lock is not None:
                cx, cy, s, *pin = self.view_lock
                self.view_lock = (cx, cy, s * f, *pin)
            else:
                self.zoom *= f
        elif name in ("page_up", "page_down"):
            self.load(self.index + (1 if name == "page_down" else -1))
        elif name == "s":
            self.save_requested = True
        elif name in ("q", "escape"):
            self.quit = True

    def cycle_pick(self, d: int):
        ok = feasible(self.family) if self.family else []
        if not ok:
            return
        cur = self.pick if self.pick is not None else self.family.choice
        i = ok.index(cur) if cur in ok else -d
        self.pick = ok[(i + d) % len(ok)]

    def pick_at(self, x: float, y: float, panel, radius: float = 10.0) -> bool:
        """Pick the member whose polyline passes nearest (x, y) pixels, within radius."""
        best, best_d = None, radius
        for i, px in panel.members:
            a, b = px[:-1], px[1:]
            ab = b - a
            L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
            t = np.clip(((x - a[:, 0]) * ab[:, 0] + (y - a[:, 1]) * ab[:, 1]) / L2, 0, 1)
            d = np.hypot(a[:, 0] + t * ab[:, 0] - x, a[:, 1] + t * ab[:, 1] - y).min()
            if d < best_d:
                best, best_d = i, d
        if best is not None:
            self.pick = best
        return best is not None

    # --- view ----------------------------------------------------------------------------------
    def reset_view(self):
        self.zoom, self.pan = 1.0, (0.0, 0.0)
        self.view_lock = None

    def hold_view(self, panel, size=None):
        """Hold the panel's current view until reset: the world point at its pixel centre stays
        at that pixel (of a frame of `size`), at the same scale."""
        v = panel.view
        self.view_lock = (v.cx, v.cy, v.scale, v.px, v.py, *(size or (0, 0)))

    def zoom_at(self, factor: float, x: float, y: float, panel):
        """Zoom about the pixel (x, y): the world point under it stays put."""
        wx, wy = panel.view.to_world(x, y)
        v = panel.view
        new_scale = v.scale * factor
        cx = wx - (x - v.px) / new_scale
        cy = wy + (y - v.py) / new_scale
        if self.view_lock is not None:
            self.view_lock = (cx, cy, new_scale, v.px, v.py, *self.view_lock[5:])
            return
        self.zoom *= factor
        self.pan = (self.pan[0] + cx - v.cx, self.pan[1] + cy - v.cy)

    def pan_by(self, dx: float, dy: float, panel):
        s = panel.view.scale
        if self.view_lock is not None:
            cx, cy, sc, *pin = self.view_lock
            self.view_lock = (cx - dx / s, cy + dy / s, sc, *pin)
            return
        self.pan = (self.pan[0] - dx / s, self.pan[1] + dy / s)

    # --- handles -------------------------------------------------------------------------------
    def handle_at(self, x: float, y: float, panel, radius: float = GRAB_PX) -> str | None:
        """The handle nearest the pixel (x, y), within radius (ends before tangent tips)."""
        best, best_d = None, radius
        for name in HANDLES:
            p = panel.handles.get(name)
            if p is None:
                continue
            d = math.hypot(p[0] - x, p[1] - y)
            if d < best_d - 1e-9:
                best, best_d = name, d
        return best

    def move_handle(self, handle: str, wx: float, wy: float, snap: bool = False, grid: float = 0.0) -> bool:
        """Put a handle at the world point (wx, wy) and re-solve: an end point moves there, a
        tangent turns to point at it (from the start point the start tangent's arrow comes in,
        to the end point's the end tangent goes out).  Angles change continuously (no jump at
        +-180 degrees); snap rounds them to SNAP_DEG, points to multiples of grid."""
        e = self.edit
        if handle in ("start", "end"):
            if snap and grid > 0:
                wx, wy = (round(round(v / grid) * grid, 12) for v in (wx, wy))
            new = (float(wx), float(wy))
            if handle == "start":
                e.start = new
            else:
                e.end = new
        elif handle in ("theta0", "theta1"):
            if handle == "theta0":
                raw = math.degrees(math.atan2(e.start[1] - wy, e.start[0] - wx))
            else:
                raw = math.degrees(math.atan2(wy - e.end[1], wx - e.end[0]))
            old = getattr(e, handle)
            new = old + _wrap_deg(raw - old)
            if snap:
                new = round(new / SNAP_DEG) * SNAP_DEG
            setattr(e, handle, round(new, 9))
        else:
            raise InputError(f"unknown handle {handle!r}; known: {', '.join(HANDLES)}")
        self.pick = None
        return self.resolve()

    # --- the mouse -----------------------------------------------------------------------------
    def press(self, x: float, y: float, info, button: str = "left", shift: bool = False):
        """A mouse button went down at the pixel (x, y) of the frame described by info."""
        panel = info.curves.get(0) if info else None
        handle = self.handle_at(x, y, panel) if panel is not None and button == "left" else None
        if handle is not None:
            self.hold_view(panel, getattr(info, "size", None))
            ell = math.hypot(self.edit.end[0] - self.edit.start[0], self.edit.end[1] - self.edit.start[1])
            p = panel.handles[handle]
            self.gesture = Gesture("handle", x, y, x, y, handle, (p[0] - x, p[1] - y), SNAP_CHORD * ell,
                                   before=self.snapshot())
            self.hover = handle
        elif button == "right" or shift:
            self.gesture = Gesture("param", x, y, x, y, before=self.snapshot())
        else:
            self.gesture = Gesture("pan", x, y, x, y)

    def move(self, x: float, y: float, info, shift: bool = False) -> bool:
        """The mouse moved to (x, y); returns whether the frame changed.  Without a button down
        it only updates the handle under the mouse (highlighted)."""
        panel = info.curves.get(0) if info else None
        g = self.gesture
        if g is None:
            hover = self.handle_at(x, y, panel) if panel is not None else None
            changed, self.hover = hover != self.hover, hover
            cell = self.map_cell(x, y, info)
            if cell is not None or self.map_hover is not None:
                new = cell[0].cell(*cell[1]) if cell is not None else None
                changed, self.map_hover = changed or new != self.map_hover, new
                self.map_seen = new or self.map_seen
            return changed
        px, py = g.x, g.y
        g.x, g.y = x, y
        if g.kind == "handle" and panel is not None:
            wx, wy = panel.view.to_world(x + g.offset[0], y + g.offset[1])
            self.move_handle(g.handle, wx, wy, snap=shift, grid=g.grid)
            g.changed = True
        elif g.kind == "pan" and panel is not None:
            self.pan_by(x - px, y - py, panel)
        elif g.kind == "param":
            steps = int((x - g.x0) / DRAG_PX)
            if steps != g.steps:                     # re-solve while dragging
                self.change(self.active, steps - g.steps, remember=False)
                g.steps, g.changed = steps, True
        return True

    def release(self, x: float, y: float, info) -> bool:
        """The button came up: a drag that changed the data becomes one undo step; a click
        (no motion) picks the member under it or opens the design-space cell under it."""
        g, self.gesture = self.gesture, None
        if g is None:
            return False
        if g.changed and g.before is not None:
            self.remember(g.before)
        if g.kind == "pan" and abs(x - g.x0) < CLICK_PX and abs(y - g.y0) < CLICK_PX and info is not None:
            cell = self.map_cell(x, y, info)
            if cell is not None:
                grid, (i, j) = cell
                self.map_hover = self.map_seen = grid.cell(i, j)
                return self.open_cell(float(grid.theta0[i]), float(grid.theta1[j]), grid)
            panel = info.curves.get(0)
            if panel is not None and panel.rect.contains(x, y):
                self.pick_at(x, y, panel)
        return True

    # --- the design map ----------------------------------------------------------------------
    def map_cell(self, x: float, y: float, info):
        """(DesignGrid, (i, j)) of the design-map cell under the pixel (x, y), None off the maps."""
        for ax, grid in getattr(info, "maps", None) or []:
            ij = cell_index(ax, grid, x, y)
            if ij is not None:
                return grid, ij
        return None

    def map_key(self) -> tuple:
        e = self.edit
        return (e.alpha, int(e.N), tuple(e.start), tuple(e.end))

    def _map_due(self) -> bool:
        """The maps are shown and the edited data's map is not the one shown, and no drag of an
        end point or of a parameter is under way (its frames must stay quick: the map follows
        when it is let go)."""
        g = self.gesture
        if not self.show_map or self._design_key == self.map_key():
            return False
        return not (g is not None and (g.kind == "param" or g.kind == "handle" and g.handle in ("start", "end")))

    def _solve_map(self, key) -> DesignGrid:
        """The map of a job's key: map_key(), or map_key() + ("preview",) (PREVIEW_RESOLUTION)."""
        axes = self._preview_axes if key[-1] == "preview" else self.map_axes
        cells = design_cells(*axes, key[0], key[1], key[2], key[3], backend=self._map_be or self.map_backend)
        return DesignGrid.of(cells)

    def _previews(self) -> bool:
        """live_map shows previews while the edits go on: its full maps take longer than
        MAP_WAIT_S (the last one did) and a preview has fewer cells."""
        return not self.map_wait and self._preview_axes is not None and self._full_ms > 1e3 * MAP_WAIT_S

    def _previewing(self, key) -> bool:
        """live_map may show key's preview: previews are on (_previews), and key's full map is
        neither kept nor under way."""
        return self._previews() and key not in self._maps and not self._jobs.pending(key)

    def _job_key(self):
        """The job a frame starts: the edited data's map, or its preview (live_map, while the
        edits go on and the full map's job has not begun)."""
        key = self.map_key()
        return key + ("preview",) if self._previewing(key) and not self._quiet(key) else key

    def _quiet(self, key) -> bool:
        """The map's data have not changed for PREVIEW_QUIET_S (the edits have paused)."""
        now = time.perf_counter()
        if key != self._edit_key:
            self._edit_key, self._edit_t = key, now
        return now - self._edit_t >= PREVIEW_QUIET_S

    def poll_map(self) -> bool:
        """live_map, the window loop's tick: start the full map where the edits have paused
        (PREVIEW_QUIET_S: the previews shown meanwhile); whether a finished map awaits a frame."""
        if not self.map_wait and self._map_due():
            key = self.map_key()
            if self._previewing(key) and self._quiet(key):
                self.start_map(key)
        return self.map_arrived()

    def map_settling(self) -> bool:
        """live_map: the map shown is not yet the edited data's full map (the loop polls often)."""
        return not self.map_wait and self._map_due()

    def _map_done(self) -> None:
        cb = self.on_map_ready
        if cb is not None:
            cb()

    def _apart(self) -> bool:
        """The curve panel's solve and the map's may run at once (mapjobs.apart, or the map on a
        backend object of its own)."""
        return self._map_be is not None or apart(self.backend, self.map_backend)

    def live_map(self, on_ready=None) -> bool:
        """The window's own loop: the map solved on the worker thread whenever it is due, and
        frames that do not wait for it: update_map keeps the map shown until the new one is
        ready (it waits MAP_WAIT_S at most, and only where the last map took no longer: a
        GPU's map is then drawn in the frame of its key).  on_ready() is called on the worker
        when a job ends, to wake the loop.  Where the curve panel's backend and the map's are
        one (the same OpenCL device), the map gets an object of its own (kernels.own_backend:
        its own context and queue).  Returns whether it is on: not where both are Warp's (one
        runtime for the two threads)."""
        if not self._apart():
            try:
                self._map_be = own_backend(self.map_backend)
            except DLACError:
                return False
        self.map_overlap, self.map_wait, self.on_map_ready = True, False, on_ready
        return True

    def start_map(self, key=None) -> bool:
        """With map_overlap, start solving the edited data's design map on the worker thread
        where update_map would solve it (a map kept from lately is not solved again; key: a
        job's key, map_key() + ("preview",) for its preview); returns whether a job for it is
        under way."""
        if not self.map_overlap or not self._map_due():
            return False
        key = key or self._job_key()
        if key in self._maps:
            return False
        self._jobs.start(key)
        return True

    def map_pending(self) -> bool:
        """A job for the edited data's map is under way (start_map): update_map will wait for it."""
        return self._map_due() and self._jobs.pending(self.map_key())

    def map_arrived(self) -> bool:
        """live_map: a map has been solved on the worker that no frame has drawn yet (the
        window's loop draws one on it)."""
        return not self.map_wait and self._map_due() and self._jobs.finished()

    def map_behind(self) -> bool:
        """The map shown is not yet the edited data's full map, nor ready to be (live_map: the
        frames do not wait for it; its job under way, or a preview shown while the edits go on)."""
        return not self.map_wait and self._map_due() and not self._jobs.ready(self.map_key())

    def update_map(self) -> bool:
        """With the maps shown, solve the design map again where alpha, N or the ends changed
        (not during a drag of an end point or of a parameter, whose frames must stay quick:
        when it is let go): the job start_map began, waited for, else solved here.  Returns
        whether it did.  map_ms: the map's solve (on the worker, its own time there)."""
        if not self._map_due():
            return False
        key = self.map_key()
        done = self._jobs.done(other_than=key)
        for k, g, spent in done:                       # maps of data left behind: kept for a key back
            self._maps.setdefault(k, g)
            self._map_s[k] = spent
        if not self.map_wait and key not in self._maps:     # live_map: the map shown until this one is ready
            if self._previewing(key) and not self._quiet(key):
                return self._preview(key, done)            # the edits go on: a preview of these data
            self.start_map(key)
            quick = self._full_ms <= 1e3 * MAP_WAIT_S       # the last map was quick: this one is waited for, a while
            if not (self._jobs.ready(key) or quick and self._jobs.wait(key, MAP_WAIT_S)):
                return self._show_newer(done)
        t = time.perf_counter()
        spent = None
        grid = self._maps.pop(key, None)              # a map of these data seen lately: as it was
        if grid is None:
            try:
                job = self._jobs.take(key)
                grid, spent = job if job is not None else (self._solve_map(key), None)
            except DLACError as e:
                self.message = f"design map: {e}"
                self.design, self._design_key = None, key
                return False
        self._maps[key] = grid
        for k in [k for k in self._maps if k[-1] == "preview"]:     # a full map shown: its previews are done with
            del self._maps[k]
        while len(self._maps) > MAP_CACHE:
            self._maps.pop(next(iter(self._maps)))
        self._map_s = {k: v for k, v in self._map_s.items() if k in self._maps}
        self.design, self._design_key = grid, key
        self.map_ms = 1e3 * (spent if spent is not None else time.perf_counter() - t)
        if spent is not None or self.map_wait:        # a solve's own time (not a map kept from lately)
            self._full_ms = self.map_ms
        return True

    def _preview(self, key, done: list) -> bool:
        """live_map while the edits go on: the preview of these data started (its job replaces
        any queued one), shown where it is done; else the newest map finished since."""
        pkey = key + ("preview",)
        grid = self._maps.get(pkey)
        if grid is None:
            self.start_map(pkey)
            return self._show_newer(done)
        if self._design_key == pkey:
            return False
        self._show(pkey, grid)
        return True

    def _show_newer(self, done: list) -> bool:
        """live_map, the edited data's map not ready: the latest map finished since (of data
        passed on the way, a key held down) in place of the one shown; whether there was one."""
        if not done:
            return False
        self._show(done[-1][0], done[-1][1])
        return True

    def _show(self, key, grid) -> None:
        """A map finished on the worker (of data passed on the way, or a preview) shown, with
        its own solve's time."""
        self.design, self._design_key = grid, key
        self.map_ms = 1e3 * self._map_s.get(key, self.map_ms / 1e3)

    def close(self) -> None:
        """Stop the map's worker thread (after the job under way)."""
        self._jobs.close()

    def open_cell(self, theta0: float, theta1: float, grid: DesignGrid | None = None) -> bool:
        """Load the problem of the design map's cell (theta0, theta1) degrees into the curve
        panel: the scene's problem with those data where it has one, else the edited problem
        with these tangents (one undo step either way).  grid: the map clicked, whose alpha, N
        and ends the problem takes where they are not the edited ones (live_map shows an older
        map while the new one is solved: the click opens what the hover showed)."""
        e = self.edit
        if grid is not None and (grid.alpha, int(grid.N), tuple(grid.ends[0]), tuple(grid.ends[1])) != \
                (e.alpha, int(e.N), tuple(e.start), tuple(e.end)):
            self.remember()
            e.alpha, e.N, e.start, e.end = grid.alpha, int(grid.N), tuple(grid.ends[0]), tuple(grid.ends[1])
            e.theta0, e.theta1 = theta0, theta1
            self.pick = None
            return self.resolve()
        if (e.theta0, e.theta1) == (theta0, theta1):
            return True
        cols = as_problems(self.problems)
        same = ((cols.alpha == e.alpha) & (cols.N == e.N) & (cols.x0 == e.start[0]) & (cols.y0 == e.start[1]) &
                (cols.x1 == e.end[0]) & (cols.y1 == e.end[1]) &
                (np.abs(np.degrees(cols.theta0) - theta0) < 1e-6) & (np.abs(np.degrees(cols.theta1) - theta1) < 1e-6))
        hit = np.flatnonzero(same)
        if len(hit):
            self.load(int(hit[0]))
            return True
        self.remember()
        e.theta0, e.theta1 = theta0, theta1             # exactly the cell's problem
        self.pick = None
        return self.resolve()

    # --- figure --------------------------------------------------------------------------------
    def status_line(self) -> str:
        e = self.edit
        vals = {"alpha": fmt_alpha(e.alpha), "theta0": fmt(e.theta0, 4) + "\u00b0",
                "theta1": fmt(e.theta1, 4) + "\u00b0", "N": str(e.N)}
        parts = [("\u25b8 " if p == self.active else "") + f"{LABEL[p]} = {vals[p]}" for p in PARAMS]
        fam = self.family
        n_ok = len(feasible(fam)) if fam else 0
        pick = self.pick if self.pick is not None else (fam.choice if fam else None)
        what = ""
        if fam is not None and pick is not None:
            s = fam.solutions[pick]
            what = (f"n = {s.n}, \u03b4 = {fmt(s.delta, 4)}" if s.shape == "S" else f"\u03b2 = {fmt(s.beta, 4)}") + \
                f", E = {fmt(s.energy, 5)}" + (" (min E)" if pick == fam.choice else " (picked)")
        ends = f"({fmt(e.start[0], 3)}, {fmt(e.start[1], 3)}) \u2192 ({fmt(e.end[0], 3)}, {fmt(e.end[1], 3)})"
        line = (f"problem {self.index + 1}/{len(self.problems)} \u00b7 " + "   ".join(parts) + f" \u00b7 {ends}" +
                f" \u00b7 {n_ok} feasible" + (f" \u00b7 {what}" if what else "") +
                f" \u00b7 {self.backend}: solve {self.solve_ms:.1f} ms, frame {self.frame_ms:.1f} ms")
        if self.show_map and self.design is not None:
            r = self.design.count.shape
            line += f" \u00b7 map {r[0]}\u00d7{r[1]} on {self.map_backend}: {self.map_ms:.0f} ms"
            if self.map_behind():
                line += f" ({self._map_under_way()})"
            if self.map_hover is not None:
                h = self.map_hover
                i = int(np.argmin(np.abs(self.design.theta0 - h["theta0"])))
                j = int(np.argmin(np.abs(self.design.theta1 - h["theta1"])))
                line += " \u00b7 " + self.design.cell_text(i, j)
        elif self.show_map and self.map_behind():
            line += f" \u00b7 {self._map_under_way()}"
        return line + (f" \u00b7 {self.message}" if self.message else "")

    def _map_under_way(self) -> str:
        return f"the map of \u03b1 = {fmt_alpha(self.edit.alpha)}, N = {self.edit.N} under way"

    def options(self) -> FigureOptions:
        e = self.edit
        mark = (e.theta0, e.theta1) if self.show_map and self.design is not None else None
        return FigureOptions(design=self.design if self.show_map else None, map=self.show_map, comb=self.show_comb, backend=self.backend,
                             max_panels=1, highlight={0: self.pick} if self.pick is not None else {},
                             zoom={0: self.zoom}, pan={0: self.pan},
                             view={0: self.view_lock} if self.view_lock is not None else {},
                             handles={0: self.hover or ""}, simplify=SIMPLIFY_PX, design_mark=mark,
                             help_line=HELP if self.show_help else "", status_line=self.status_line())

    def summary(self) -> dict:
        fam = self.family
        chosen = fam.chosen if fam is not None else None
        tangents = None
        if chosen is not None:
            d = np.diff(chosen.vertices, axis=0)
            tangents = [math.degrees(math.atan2(d[0, 1], d[0, 0])), math.degrees(math.atan2(d[-1, 1], d[-1, 0]))]
        return {"problem": self.index, "alpha": self.edit.alpha, "theta0": self.edit.theta0,
                "theta1": self.edit.theta1, "N": self.edit.N, "start": list(self.edit.start),
                "end": list(self.edit.end), "active": self.active, "backend": self.backend,
                "feasible": len(feasible(fam)) if fam else 0,
                "choice": fam.choice if fam else None, "pick": self.pick,
                "chosen_tangents": tangents,          # first and last segment directions, degrees
                "map": self.show_map, "comb": self.show_comb, "zoom": self.zoom, "held_view": self.view_lock is not None,
                "undo": len(self.history), "redo": len(self.future), "message": self.message,
                "energy": chosen.energy if chosen is not None else None,
                "chosen_n": chosen.n if chosen is not None and chosen.shape == "S" else None,
                "map_hover": self.map_seen, "map_ms": self.map_ms,
                "map_resolution": list(self.design.count.shape) if self.design is not None else None}
