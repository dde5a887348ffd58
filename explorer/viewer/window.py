"""`dlac view`: a glfw window whose moderngl context draws the same figures as `dlac render`,
re-solving the edited G1 problem on the selected backend as keys and drags change it.

The mouse goes to ViewerState.press / move / release (handles, pan, right-drag, clicks);
cursor moves are coalesced: a frame applies the latest one only, so that a slow solve never
queues stale positions.  --script events are played through the same calls once the first
frame is drawn (explorer.viewer.script)."""
from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

from kernels import auto_choice
from kernels.extras import require

from ..io.atomic import write_bytes_atomic
from ..model.errors import BackendError, DLACError, InputError
from ..figure.gl import create_context
from .interactive import Painter, drag_path
from .mapjobs import live_default
from ..figure.raster import encode_png
from .solver import FrameSolver
from .state import DRAG_PX, ViewerState  # noqa: F401 - DRAG_PX: the right-drag step, for drivers

CLICK_PX = 3.0


def _glfw():
    return require("glfw", "the live viewer")


def key_name(glfw, key: int, mods: int) -> str | None:
    names = {glfw.KEY_LEFT: "left", glfw.KEY_RIGHT: "right", glfw.KEY_UP: "up", glfw.KEY_DOWN: "down",
             glfw.KEY_TAB: "tab", glfw.KEY_PAGE_UP: "page_up", glfw.KEY_PAGE_DOWN: "page_down",
             glfw.KEY_ESCAPE: "escape", glfw.KEY_EQUAL: "plus", glfw.KEY_KP_ADD: "plus",
             glfw.KEY_MINUS: "minus", glfw.KEY_KP_SUBTRACT: "minus"}
    for ch in "1234mcrhsquy":
        names[getattr(glfw, f"KEY_{ch.upper()}")] = ch
    name = names.get(key)
    if mods & glfw.MOD_CONTROL:
        if key == glfw.KEY_Z:
            return "ctrl+shift+z" if mods & glfw.MOD_SHIFT else "ctrl+z"
        if key == glfw.KEY_Y:
            return "ctrl+y"
        return None
    if name in ("left", "right", "tab") and mods & glfw.MOD_SHIFT:
        name = "shift+" + name
    return name


def _stats(ms: list[float]) -> dict | None:
    if not ms:
        return None
    return {"count": len(ms), "median": statistics.median(ms), "max": max(ms), "min": min(ms)}


class Viewer:
    def __init__(self, state: ViewerState | None, title: str, size=(1280, 800), save_dir: str = "."):
        """state may be set after the window opens (before the first frame)."""
        glfw = self.glfw = _glfw()
        errors = []
        glfw.set_error_callback(lambda code, msg: errors.append(msg.decode() if isinstance(msg, bytes) else str(msg)))
        if not glfw.init():
            why = errors[-1] if errors else "glfw.init failed"
            raise BackendError(f"cannot open a window ({why}): run under a display, e.g. "
                            "`Xvfb :99 & DISPLAY=:99 dlac view ...` (apt-get install xvfb), or use `dlac render`")
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        self.window = glfw.create_window(size[0], size[1], f"dlac view \u2014 {title}", None, None)
        if not self.window:
            why = errors[-1] if errors else "no window"
            glfw.terminate()
            raise BackendError(f"cannot open a {size[0]}x{size[1]} OpenGL 3.3 window ({why}): "
                            "apt-get install libgl1-mesa-dri libglx-mesa0")
        glfw.make_context_current(self.window)
        glfw.swap_interval(1)
        self.ctx = create_context(window=True)
        self.painter = Painter(self.ctx)
        self.state, self.title, self.save_dir = state, title, Path(save_dir)
        self.info = None
        self.dirty = True
        self.pending = None       # the latest cursor position not yet applied (coalesced moves)
        self.saved = 0
        self.drag_frames: list[tuple[float, float]] = []     # (solve ms, frame ms) of scripted drag frames
        for cb, fn in ((glfw.set_key_callback, self._on_key), (glfw.set_mouse_button_callback, self._on_button),
                       (glfw.set_cursor_pos_callback, self._on_cursor), (glfw.set_scroll_callback, self._on_scroll),
                       (glfw.set_framebuffer_size_callback, lambda *_: self._touch())):
            cb(self.window, fn)

    @property
    def target(self):
        return self.painter.target

    # --- events --------------------------------------------------------------------------------
    def _touch(self):
        self.dirty = True

    def _pixel(self, x, y):
        """Window (cursor) coordinates -> framebuffer pixels."""
        glfw = self.glfw
        ww, wh = glfw.get_window_size(self.window)
        fw, fh = glfw.get_framebuffer_size(self.window)
        return x * fw / max(1, ww), y * fh / max(1, wh)

    def _panel(self):
        return self.info.curves.get(0) if self.info else None

    def _shift(self) -> bool:
        glfw = self.glfw
        return bool(glfw.get_key(self.window, glfw.KEY_LEFT_SHIFT) == glfw.PRESS or
                    glfw.get_key(self.window, glfw.KEY_RIGHT_SHIFT) == glfw.PRESS)

    def _on_key(self, win, key, scancode, action, mods):
        if action not in (self.glfw.PRESS, self.glfw.REPEAT):
            return
        name = key_name(self.glfw, key, mods)
        if name:
            self.state.key(name)
            self.dirty = True

    def _apply_pending(self):
        if self.pending is not None:
            (x, y), shift = self.pending
            self.pending = None
            if self.state.move(x, y, self.info, shift):
                self.dirty = True

    def _on_button(self, win, button, action, mods):
        glfw = self.glfw
        self._apply_pending()
        x, y = self._pixel(*glfw.get_cursor_pos(win))
        if action == glfw.PRESS:
            which = "right" if button == glfw.MOUSE_BUTTON_RIGHT else "left"
            self.state.press(x, y, self.info, which, shift=bool(mods & glfw.MOD_SHIFT))
        elif action == glfw.RELEASE:
            self.state.release(x, y, self.info)
        self.dirty = True

    def _on_cursor(self, win, xpos, ypos):
        self.pending = (self._pixel(xpos, ypos), self._shift())
        if self.state.gesture is not None:
            self.dirty = True
        else:                                           # hover: cheap, apply at once
            self._apply_pending()

    def _on_scroll(self, win, dx, dy):
        panel = self._panel()
        if panel is None or dy == 0:
            return
        x, y = self._pixel(*self.glfw.get_cursor_pos(win))
        self.state.zoom_at(1.15 ** dy, x, y, panel)
        self.dirty = True

    # --- drawing -------------------------------------------------------------------------------
    def draw(self):
        fw, fh = self.glfw.get_framebuffer_size(self.window)
        fw, fh = max(1, fw), max(1, fh)
        self.info = self.painter.paint(self.state, self.title, (fw, fh))
        t = self.target
        if self.painter.samples:
            # resolve first (same format), then blit: GL forbids a blit between a multisampled
            # framebuffer and one of another format, and the window's format is the driver's choice
            self.ctx.copy_framebuffer(t.resolved, t.msaa)
            self.ctx.copy_framebuffer(self.ctx.screen, t.resolved)
        else:
            self.ctx.copy_framebuffer(self.ctx.screen, t.msaa)
        self.dirty = False

    def frame(self, move=None, swap: bool = True) -> float:
        """One frame: apply a cursor move (x, y, shift) if given, draw, and return the
        milliseconds from the move to the finished picture (the status line shows them)."""
        t = time.perf_counter()
        if move is not None:
            self.state.move(move[0], move[1], self.info, move[2])
        self.draw()
        self.ctx.finish()
        ms = 1e3 * (time.perf_counter() - t)
        self.state.frame_ms = ms
        if swap:
            self.glfw.swap_buffers(self.window)
        return ms

    def read_screen(self):
        """The window's back buffer, blitted into a fresh framebuffer cleared to black and read
        there (moderngl's read of the default framebuffer selects an invalid read buffer)."""
        import numpy as np
        ctx = self.ctx
        fw, fh = self.target.size
        rb = ctx.renderbuffer((fw, fh), 4)
        grab = ctx.framebuffer(color_attachments=[rb])
        try:
            grab.clear(0.0, 0.0, 0.0, 1.0)
            ctx.copy_framebuffer(grab, ctx.screen)
            raw = grab.read(viewport=(0, 0, fw, fh), components=3, alignment=1)
        finally:
            ctx.screen.use()
            grab.release()
            rb.release()
        return np.frombuffer(raw, np.uint8).reshape(fh, fw, 3)[::-1].copy()

    def save_view(self, path=None) -> Path:
        """Write the current view as PNG, atomically; returns its path."""
        if path is None:
            stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in self.title)[:40] or "view"
            while True:
                self.saved += 1
                path = self.save_dir / f"dlac-view-{stem}-{self.saved:03d}.png"
                if not path.exists():
                    break
        write_bytes_atomic(path, encode_png(self.target.read()))
        return Path(path)

    # --- scripts -------------------------------------------------------------------------------
    def play(self, events):
        """Play --script events through the state's input calls, a frame after each (and one
        per mouse move of a drag: the frames the drag statistics count)."""
        for ev in events:
            if self.info is None:
                self.frame()
            if ev.kind == "key":
                self.state.key(ev.name)
                self._save_if_asked()
                self.frame()
            elif ev.kind == "drag":
                path = drag_path(self.state, self.info, ev.name, ev.values if len(ev.values) == 2 else ev.values[0],
                                 ev.steps)
                x, y = self.info.curves[0].handles[ev.name]
                self.state.press(float(x), float(y), self.info, "left")
                for p in path:
                    ms = self.frame((float(p[0]), float(p[1]), ev.shift))
                    self.drag_frames.append((self.state.solve_ms, ms))
                self.state.release(float(path[-1][0]), float(path[-1][1]), self.info)
                self.frame()
            elif ev.kind == "click":
                x, y = self._cell_pixel(*ev.values)
                self.state.press(x, y, self.info, "left")
                self.state.release(x, y, self.info)
                self.frame()
            elif ev.kind == "hover":
                x, y = self._cell_pixel(*ev.values)
                self.state.move(x, y, self.info)
                self.frame()
            if self.state.quit:
                break

    def _cell_pixel(self, t0: float, t1: float):
        if not self.info.maps:
            raise InputError("--script click:design / hover:design: no design map on screen (press m first)")
        ax, _ = self.info.maps[0]
        return float(ax.x(t0)), float(ax.y(t1))

    def _save_if_asked(self):
        if self.state.save_requested:
            self.state.save_requested = False
            if self.info is None:
                self.frame()
            self.state.message = f"saved {self.save_view()}"
            self.dirty = True

    def run(self, screenshot=None, frames: int = 3, script=()) -> int:
        glfw = self.glfw
        frame = 0
        if script:
            self.play(script)
            self.state.quit = self.state.quit and screenshot is None
        if screenshot is None and not self.state.quit and live_default():     # by hand: frames never wait for the map
            self.state.live_map(on_ready=glfw.post_empty_event)
        while not glfw.window_should_close(self.window) and not self.state.quit:
            self._apply_pending()
            if self.state.poll_map():                       # a map is ready (or the full one started)
                self.dirty = True
            if self.dirty or screenshot is not None:
                self.frame(swap=False)
                frame += 1
                if self.state.save_requested:
                    self._save_if_asked()
                    continue
                if screenshot is not None and frame >= frames:
                    pixels = self.read_screen()          # the window's own back buffer
                    write_bytes_atomic(screenshot, encode_png(pixels))
                    break
                glfw.swap_buffers(self.window)
            if screenshot is not None:
                glfw.poll_events()
            else:                                           # a map settling: its full one starts on a tick
                glfw.wait_events_timeout(0.03 if self.state.map_settling() else 0.1)
        return 0

    def gl_error(self) -> str:
        return self.ctx.error

    def close(self):
        if self.state is not None:          # None where the state could not be made (bad input)
            self.state.close()
        self.painter.release()
        self.glfw.destroy_window(self.window)
        self.glfw.terminate()


def view(scene, backend: str = "auto", size=(1280, 800), index: int = 0, screenshot=None,
         frames: int = 3, script=(), save_dir: str = ".", map_resolution: int | None = None) -> int:
    """Open the live viewer on the scene's problem `index`.  Its design map (m) is
    map_resolution x map_resolution problems at the edited alpha, N and ends, over the
    scene's swept tangent ranges (else -90..90 degrees), solved on the batch backend (None:
    256, or 48 on the numpy reference)."""
    viewer = Viewer(None, scene.title, size, save_dir)        # no display: say so before any solve
    try:
        solver = FrameSolver(backend, probe=scene.problems[index])
        state = viewer.state = ViewerState(scene.problems, solver.backend, index, solve=solver.solve,
                                           sweep_axes=scene.sweep_axes, map_resolution=map_resolution,
                                           map_backend=auto_choice() if backend == "auto" else backend)
        if state.family is None:                               # the scene's own problem does not solve
            name = scene.problems[index].name or f"problem {index + 1}"
            raise DLACError(f"{scene.path}: {name}: {state.message}")
        rc = viewer.run(screenshot, frames, script)
        gl_error = viewer.gl_error()
    finally:
        viewer.close()
    if screenshot is not None:
        solve_ms = [f[0] for f in viewer.drag_frames]
        frame_ms = [f[1] for f in viewer.drag_frames]
        print(json.dumps({**state.summary(), "gl_error": gl_error, "backend_times": solver.times,
                          "drag_frames": {"solve_ms": _stats(solve_ms), "frame_ms": _stats(frame_ms),
                                          "size": list(viewer.target.size)}}), file=sys.stdout)
    return rc
