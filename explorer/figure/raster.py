"""Canvas -> pixels: an offscreen multisampled framebuffer, resolved and read back; PNG bytes."""
from __future__ import annotations

import io

import numpy as np

from ..model.errors import LimitError
from .canvas import Canvas
from .gl import create_context, max_samples
from .renderer import Renderer

MAX_SIZE = 8192


class Target:
    """A multisampled colour target and its single-sample resolve, for one size."""

    def __init__(self, ctx, width: int, height: int, samples: int | None = None):
        """samples: multisampling of the colour target (default: 4 where the driver offers
        them, see gl.max_samples; 0 none)."""
        limit = min(MAX_SIZE, ctx.info.get("GL_MAX_RENDERBUFFER_SIZE", MAX_SIZE))
        if width > limit or height > limit:
            raise LimitError(f"size {width}x{height} exceeds this GL driver's limit of {limit} pixels a side")
        self.ctx, self.size = ctx, (width, height)
        self.previous = ctx.fbo if ctx.fbo is not None else ctx.detect_framebuffer(0)
        s = max_samples(ctx) if samples is None else min(int(samples), ctx.max_samples)
        self.msaa = ctx.framebuffer(color_attachments=[ctx.renderbuffer((width, height), 4, samples=s)])
        self.resolved = ctx.framebuffer(color_attachments=[ctx.renderbuffer((width, height), 4)])

    def read(self) -> np.ndarray:
        """(H, W, 3) uint8, rows top-down."""
        self.ctx.copy_framebuffer(self.resolved, self.msaa)
        w, h = self.size
        raw = self.resolved.read(viewport=(0, 0, w, h), components=3, alignment=1)
        return np.frombuffer(raw, np.uint8).reshape(h, w, 3)[::-1].copy()

    def release(self):
        # bind the framebuffer that was current before ours: moderngl rebinds ctx.fbo after
        # creating a framebuffer, which would be a deleted name once ours are released
        self.previous.use()
        for fb in (self.msaa, self.resolved):
            for att in fb.color_attachments:
                att.release()
            fb.release()


def render_canvas(canvas: Canvas, ctx=None) -> np.ndarray:
    """Render a Canvas offscreen; returns (H, W, 3) uint8.  Makes (and frees) an EGL context
    when none is given."""
    own = ctx is None
    if own:
        ctx = create_context()
    try:
        renderer = Renderer(ctx)
        target = Target(ctx, canvas.width, canvas.height)
        try:
            renderer.draw(canvas, target.msaa)
            return target.read()
        finally:
            target.release()
            renderer.release()
    finally:
        if own:
            ctx.release()


def encode_png(pixels: np.ndarray) -> bytes:
    """PNG bytes of an (H, W, 3) uint8 image; no metadata, so equal pixels give equal bytes."""
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(pixels), "RGB").save(buf, format="PNG", optimize=False,
                                                               compress_level=9)
    return buf.getvalue()
