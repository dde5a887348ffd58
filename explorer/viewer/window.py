"""`dlac view`: a glfw window whose moderngl context draws the same figures as `dlac render`,
re-solving the edited G1 problem on the selected backend as keys and drags change it."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..model.errors import DLACError
from .figure import build_figure
from .gl import create_context
from .raster import Target, encode_png
from .renderer import Renderer
from .state import ViewerState

DRAG_PX = 6.0          # pixels of right-drag per parameter step
CLICK_PX = 3.0


def _glfw():
    try:
        import glfw
    except ImportError as e:
        raise DLACError(f'the live viewer needs glfw ({e}): pip install "dlac-explorer[view]"') from None
    return glfw


def key_name(glfw, key: int, mods: int) -> str | None:
    names = {glfw.KEY_LEFT: "left", glfw.KEY_RIGHT: "right", glfw.KEY_UP: "up", glfw.KEY_DOWN: "down",
             glfw.KEY_TAB: "tab", glfw.KEY_PAGE_UP: "page_up", glfw.KEY_PAGE_DOWN: "page_down",
             glfw.KEY_ESCAPE: "escape", glfw.KEY_EQUAL: "plus", glfw.KEY_KP_ADD: "plus",
             glfw.KEY_MINUS: "minus", glfw.KEY_KP_SUBTRACT: "minus"}
    for ch in "1234mcrhsq":
        names[getattr(glfw, f"KEY_{ch.upper()}")] = ch
    name = names.get(key)
    if name in ("left", "right", "tab") and mods & glfw.MOD_SHIFT:
        name = "shift+" + name
    return name


class Viewer:
    def __init__(self, state: ViewerState, title: str, size=(1280, 800), save_dir: str = "."):
        glfw = self.glfw = _glfw()
        errors = []
        glfw.set_error_callback(lambda code, msg: errors.append(msg.decode() if isinstance(msg, bytes) else str(msg)))
        if not glfw.init():
            why = errors[-1] if errors else "glfw.init failed"
            raise DLACError(f"cannot open a window ({why}): run under a display, e.g. "
                            "`Xvfb :99 & DISPLAY=:99 dlac view ...` (apt-get install xvfb), or use `dlac render`")
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        self.window = glfw.create_window(size[0], size[1], f"dlac view \u2014 {title}", None, None)
        if not self.window:
            why = errors[-1] if errors else "no window"
            glfw.terminate()
            raise DLACError(f"cannot open a {size[0]}x{size[1]} OpenGL 3.3 window ({why}): "
                            "apt-get install libgl1-mesa-dri libglx-mesa0")
        glfw.make_context_current(self.window)
        glfw.swap_interval(1)
        self.ctx = create_context(window=True)
        self.renderer = Renderer(self.ctx)
        self.state, self.title, self.save_dir = state, title, Path(save_dir)
        self.target = None
        self.info = None
        self.dirty = True
        self.drag = None          # (button, x0, y0, x, y, steps applied)
        self.saved = 0
        for cb, fn in ((glfw.set_key_callback, self._on_key), (glfw.set_mouse_button_callback, self._on_button),
                       (glfw.set_cursor_pos_callback, self._on_cursor), (glfw.set_scroll_callback, self._on_scroll),
                       (glfw.set_framebuffer_size_callback, lambda *_: self._touch())):
            cb(self.window, fn)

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

    def _on_key(self, win, key, scancode, action, mods):
        if action not in (self.glfw.PRESS, self.glfw.REPEAT):
            return
        name = key_name(self.glfw, key, mods)
        if name:
            self.state.key(name)
            self.dirty = True

    def _on_button(self, win, button, action, mods):
        glfw = self.glfw
        x, y = self._pixel(*glfw.get_cursor_pos(win))
        if action == glfw.PRESS:
            right = button == glfw.MOUSE_BUTTON_RIGHT or (mods & glfw.MOD_SHIFT)
            self.drag = ["param" if right else "pan", x, y, x, y, 0]
        elif action == glfw.RELEASE and self.drag:
            kind, x0, y0 = self.drag[:3]
            panel = self._panel()
            if kind == "pan" and abs(x - x0) < CLICK_PX and abs(y - y0) < CLICK_PX and panel \
                    and panel.rect.contains(x, y):
                self.state.pick_at(x, y, panel)
            self.drag = None
            self.dirty = True

    def _on_cursor(self, win, xpos, ypos):
        if not self.drag:
            return
        x, y = self._pixel(xpos, ypos)
        kind, x0, y0, px, py, done = self.drag
        panel = self._panel()
        if kind == "pan" and panel:
            self.state.pan_by(x - px, y - py, panel)
        elif kind == "param":
            steps = int((x - x0) / DRAG_PX)
            if steps != done:                     # re-solve while dragging
                self.state.change(self.state.active, steps - done)
                done = steps
        self.drag = [kind, x0, y0, x, y, done]
        self.dirty = True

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
        if self.target is None or self.target.size != (fw, fh):
            if self.target is not None:
                self.target.release()
            self.target = Target(self.ctx, fw, fh)
        fam = self.state.family
        canvas, self.info = build_figure(self.title, [fam], self.state.options(), (fw, fh))
        self.renderer.draw(canvas, self.target.msaa)
        # resolve first (same format), then blit: GL forbids a multisample blit between
        # formats, and the window's format is the driver's choice
        self.ctx.copy_framebuffer(self.target.resolved, self.target.msaa)
        self.ctx.copy_framebuffer(self.ctx.screen, self.target.resolved)
        self.dirty = False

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
        from ..io.atomic import write_bytes_atomic
        if path is None:
            stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in self.title)[:40] or "view"
            while True:
                self.saved += 1
                path = self.save_dir / f"dlac-view-{stem}-{self.saved:03d}.png"
                if not path.exists():
                    break
        write_bytes_atomic(path, encode_png(self.target.read()))
        return Path(path)

    def run(self, screenshot=None, frames: int = 3) -> int:
        glfw = self.glfw
        frame = 0
        while not glfw.window_should_close(self.window) and not self.state.quit:
            if self.dirty or screenshot is not None:
                self.draw()
                frame += 1
                if self.state.save_requested:
                    self.state.save_requested = False
                    self.state.message = f"saved {self.save_view()}"
                    self.dirty = True
                if screenshot is not None and frame >= frames:
                    pixels = self.read_screen()          # the window's own back buffer
                    from ..io.atomic import write_bytes_atomic
                    write_bytes_atomic(screenshot, encode_png(pixels))
                    break
                glfw.swap_buffers(self.window)
            if screenshot is not None:
                glfw.poll_events()
            else:
                glfw.wait_events_timeout(0.1)
        return 0

    def gl_error(self) -> str:
        return self.ctx.error

    def close(self):
        if self.target is not None:
            self.target.release()
        self.renderer.release()
        self.glfw.destroy_window(self.window)
        self.glfw.terminate()


def view(scene, backend: str = "numpy", size=(1280, 800), index: int = 0, screenshot=None,
         frames: int = 3, script=(), save_dir: str = ".") -> int:
    state = ViewerState(scene.problems, backend, index)
    for name in script:                     # scripted keys, exactly as typed in the window
        state.key(name)
    state.quit = False
    viewer = Viewer(state, scene.title, size, save_dir)
    try:
        rc = viewer.run(screenshot, frames)
        gl_error = viewer.gl_error()
    finally:
        viewer.close()
    if screenshot is not None:
        print(json.dumps({**state.summary(), "gl_error": gl_error}), file=sys.stdout)
    return rc
