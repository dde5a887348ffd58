"""Draw a Canvas with moderngl: anti-aliased lines and dots from distance fields in the fragment
shader, hatched fills, images and Pillow text atlases; everything into a multisampled target."""
from __future__ import annotations

import numpy as np

from . import text as T
from .canvas import Canvas

_HEAD = """
#version 330
uniform vec2 u_size;
vec4 to_clip(vec2 p) { return vec4(p.x / u_size.x * 2.0 - 1.0, 1.0 - p.y / u_size.y * 2.0, 0.0, 1.0); }
"""

FILL_VS = _HEAD + """
in vec2 in_pos; in vec4 in_color; in float in_pattern;
out vec2 v_pos; out vec4 v_color; out float v_pattern;
void main() { v_pos = in_pos; v_color = in_color; v_pattern = in_pattern; gl_Position = to_clip(in_pos); }
"""
FILL_FS = """
#version 330
in vec2 v_pos; in vec4 v_color; in float v_pattern; out vec4 f_color;
void main() {
    float cov = 1.0;
    if (v_pattern > 0.5) {                       // 45-degree hatch, period 7 px
        float d = abs(mod(v_pos.x - v_pos.y, 7.0) - 3.5);
        cov = clamp(d - 2.25, 0.0, 1.0);
    }
    if (cov <= 0.0) discard;
    f_color = vec4(v_color.rgb, v_color.a * cov);
}
"""

LINE_VS = _HEAD + """
in vec2 in_pos; in vec2 in_a; in vec2 in_b; in float in_hw; in vec4 in_color; in vec2 in_dash; in float in_s0;
out vec2 v_pos; flat out vec2 v_a; flat out vec2 v_b; flat out float v_hw; flat out vec4 v_color;
flat out vec2 v_dash; flat out float v_s0;
void main() {
    v_pos = in_pos; v_a = in_a; v_b = in_b; v_hw = in_hw; v_color = in_color; v_dash = in_dash; v_s0 = in_s0;
    gl_Position = to_clip(in_pos);
}
"""
LINE_FS = """
#version 330
in vec2 v_pos; flat in vec2 v_a; flat in vec2 v_b; flat in float v_hw; flat in vec4 v_color;
flat in vec2 v_dash; flat in float v_s0; out vec4 f_color;
void main() {
    vec2 ab = v_b - v_a;
    float L = length(ab);
    vec2 u = L > 0.0 ? ab / L : vec2(1.0, 0.0);
    vec2 ap = v_pos - v_a;
    float t = dot(ap, u);
    float d = length(ap - u * clamp(t, 0.0, L));          // distance to the segment: a capsule
    float hw = max(v_hw, 0.5);
    float cov = clamp(hw + 0.5 - d, 0.0, 1.0) * min(1.0, v_hw / 0.5);
    if (v_dash.x > 0.0) {
        if (t < 0.0 || t > L) discard;                    // dashes have butt ends
        float s = mod(v_s0 + t, v_dash.x);
        cov *= clamp(0.5 + min(s, v_dash.y - s), 0.0, 1.0);
    }
    if (cov <= 0.0) discard;
    f_color = vec4(v_color.rgb, v_color.a * cov);
}
"""

LINE_INSTANCED_VS = _HEAD + """
uniform float u_margin;
in vec2 in_corner; in vec2 in_a; in vec2 in_b; in float in_hw; in vec4 in_color; in vec2 in_dash; in float in_s0;
out vec2 v_pos; flat out vec2 v_a; flat out vec2 v_b; flat out float v_hw; flat out vec4 v_color;
flat out vec2 v_dash; flat out float v_s0;
void main() {                   // expand_lines' quad corner in_corner (end 0 / 1, side +1 / -1) of this segment
    vec2 ab = in_b - in_a;
    float L = length(ab);
    vec2 u = L > 0.0 ? ab / L : vec2(1.0, 0.0);
    vec2 nrm = vec2(-u.y, u.x);
    float e = max(in_hw, 0.5) + u_margin;
    vec2 p = (in_corner.x < 0.5 ? in_a - u * e : in_b + u * e) + nrm * (e * in_corner.y);
    v_pos = p; v_a = in_a; v_b = in_b; v_hw = in_hw; v_color = in_color; v_dash = in_dash; v_s0 = in_s0;
    gl_Position = to_clip(p);
}
"""
CORNERS = np.array([[0, 1], [0, -1], [1, 1], [1, 1], [0, -1], [1, -1]], np.float32)   # expand_lines' c0 c1 c2 c2 c1 c3

STRIP_VS = _HEAD + """
in vec2 in_pos; in float in_d; in float in_hw; in vec4 in_color;
out float v_d; flat out float v_hw; flat out vec4 v_color;
void main() { v_d = in_d; v_hw = in_hw; v_color = in_color; gl_Position = to_clip(in_pos); }
"""
STRIP_FS = """
#version 330
in float v_d; flat in float v_hw; flat in vec4 v_color; out vec4 f_color;
void main() {                  // LINE_FS's coverage, the distance to the line across the strip
    float hw = max(v_hw, 0.5);
    float cov = clamp(hw + 0.5 - abs(v_d), 0.0, 1.0) * min(1.0, v_hw / 0.5);
    if (cov <= 0.0) discard;
    f_color = vec4(v_color.rgb, v_color.a * cov);
}
"""
MITRE_LIMIT = 4.0   # a strip's mitre at most this many half widths long (a sharper turn is cut)

DOT_VS = _HEAD + """
in vec2 in_pos; in vec2 in_c; in float in_r; in vec4 in_fill; in vec4 in_stroke; in float in_sw;
out vec2 v_pos; flat out vec2 v_c; flat out float v_r; flat out vec4 v_fill; flat out vec4 v_stroke; flat out float v_sw;
void main() {
    v_pos = in_pos; v_c = in_c; v_r = in_r; v_fill = in_fill; v_stroke = in_stroke; v_sw = in_sw;
    gl_Position = to_clip(in_pos);
}
"""
DOT_FS = """
#version 330
in vec2 v_pos; flat in vec2 v_c; flat in float v_r; flat in vec4 v_fill; flat in vec4 v_stroke; flat in float v_sw;
out vec4 f_color;
void main() {
    float d = length(v_pos - v_c);
    float outer = clamp(v_r + 0.5 - d, 0.0, 1.0);
    float inner = clamp(v_r - v_sw + 0.5 - d, 0.0, 1.0);
    vec4 c = mix(v_stroke, v_fill, inner);
    if (outer * c.a <= 0.0) discard;
    f_color = vec4(c.rgb, c.a * outer);
}
"""

TEX_VS = _HEAD + """
in vec2 in_pos; in vec2 in_uv; in vec4 in_color;
out vec2 v_uv; out vec4 v_color;
void main() { v_uv = in_uv; v_color = in_color; gl_Position = to_clip(in_pos); }
"""
TEXT_FS = """
#version 330
uniform sampler2D u_tex; in vec2 v_uv; in vec4 v_color; out vec4 f_color;
void main() {
    float a = texture(u_tex, v_uv).r * v_color.a;
    if (a <= 0.0) discard;
    f_color = vec4(v_color.rgb, a);
}
"""
IMAGE_FS = """
#version 330
uniform sampler2D u_tex; in vec2 v_uv; in vec4 v_color; out vec4 f_color;
void main() { f_color = texture(u_tex, v_uv) * v_color; }
"""


def _quads(x0, y0, x1, y1, u0, v0, u1, v1) -> np.ndarray:
    """(Q, 6, 4) vertices (x, y, u, v) of axis-aligned quads, two triangles each."""
    c = [(x0, y0, u0, v0), (x1, y0, u1, v0), (x1, y1, u1, v1),
         (x0, y0, u0, v0), (x1, y1, u1, v1), (x0, y1, u0, v1)]
    return np.stack([np.stack(np.broadcast_arrays(*v), axis=-1) for v in c], axis=-2)


MARGIN = 0.5        # pixels a line's or dot's quad extends beyond its width: where coverage ends


def expand_lines(rows: np.ndarray) -> np.ndarray:
    """Segments (S, 12) -> (6 S, 14) vertices of quads that cover each capsule plus half a pixel
    (every pixel centre that LINE_FS gives coverage, no more: the fragments are the frame's cost)."""
    a, b, hw = rows[:, 0:2], rows[:, 2:4], rows[:, 4:5]
    d = b - a
    L = np.hypot(d[:, 0], d[:, 1])[:, None]
    u = np.where(L > 0, d / np.where(L > 0, L, 1.0), np.array([[1.0, 0.0]]))
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
    e = np.maximum(hw, 0.5) + MARGIN           # LINE_FS's coverage is 0 from d = hw + 0.5 on
    c0, c1 = a - u * e + nrm * e, a - u * e - nrm * e
    c2, c3 = b + u * e + nrm * e, b + u * e - nrm * e
    corners = np.stack([c0, c1, c2, c2, c1, c3], axis=1)           # (S, 6, 2)
    attrs = np.repeat(np.concatenate([rows[:, 0:9], rows[:, 9:12]], axis=1)[:, None, :], 6, axis=1)
    return np.concatenate([corners, attrs], axis=2).reshape(-1, 14)


def expand_strips(rows: np.ndarray) -> np.ndarray:
    """Canvas.strips rows (K, 8) -> (V, 8) vertices (x, y, d, hw, rgba) of one triangle strip:
    at every point the two corners P +- o (o along the bisector of the normals of the segments
    before and after it, of length e / cos(half the turn) up to MITRE_LIMIT e, e = max(hw, 0.5)
    + MARGIN as a line's quad), d = +-e the signed distance across (what STRIP_FS shades);
    polylines joined by two repeated vertices (triangles of no area)."""
    K = len(rows)
    P, hw = rows[:, 0:2], rows[:, 2]
    first = rows[:, 7] > 0.5
    last = np.r_[first[1:], True]
    d = P[1:] - P[:-1]
    L = np.hypot(d[:, 0], d[:, 1])
    u = np.where((L > 0)[:, None], d / np.where(L > 0, L, 1.0)[:, None], np.array([[1.0, 0.0]]))
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)                     # (K - 1, 2): of segment i -> i + 1
    n_next = np.empty((K, 2))
    n_prev = np.empty((K, 2))
    n_next[:-1], n_next[-1] = nrm, nrm[-1]                             # K >= 2: Canvas.strips' polylines
    n_prev[1:], n_prev[0] = nrm, n_next[0]
    n_next[last] = n_prev[last]                                      # a polyline's last point: its last segment's
    n_prev[first] = n_next[first]                                    # its first: its first segment's
    m = n_prev + n_next
    mL = np.hypot(m[:, 0], m[:, 1])
    m = np.where((mL > 1e-12)[:, None], m / np.where(mL > 1e-12, mL, 1.0)[:, None], n_next)
    cos = np.sum(m * n_next, axis=1)
    e = np.maximum(hw, 0.5) + MARGIN
    off = m * (e / np.maximum(cos, 1.0 / MITRE_LIMIT))[:, None]
    v = np.empty((K, 2, 8))
    v[:, 0, 0:2], v[:, 1, 0:2] = P + off, P - off
    v[:, 0, 2], v[:, 1, 2] = e, -e
    v[:, :, 3] = hw[:, None]
    v[:, :, 4:8] = rows[:, None, 3:7]
    v = v.reshape(-1, 8)
    starts = np.flatnonzero(first)[1:]                               # joins: the point before's -o, this one's +o
    if len(starts) == 0:
        return v
    out = np.insert(v, np.repeat(2 * starts, 2), np.stack([v[2 * starts - 1], v[2 * starts]], axis=1).reshape(-1, 8),
                    axis=0)
    return out


def expand_dots(rows: np.ndarray) -> np.ndarray:
    """Dots (D, 12) -> (6 D, 14) vertices of their bounding quads."""
    c, r = rows[:, 0:2], rows[:, 2] + MARGIN        # DOT_FS's coverage is 0 from d = r + 0.5 on
    q = _quads(c[:, 0] - r, c[:, 1] - r, c[:, 0] + r, c[:, 1] + r, 0, 0, 0, 0)[..., :2]
    attrs = np.repeat(rows[:, None, :], 6, axis=1)
    return np.concatenate([q, attrs], axis=2).reshape(-1, 14)


def _by_clip(entries):
    """Group (clip, item) entries by clip, in order of first appearance."""
    groups: dict = {}
    for clip, item in entries:
        groups.setdefault(clip, []).append(item)
    return groups.items()


class Atlas:
    """The live viewer's text atlas, kept between frames: each string's bitmap is written into
    one texture once (its rectangle only) and found again by the bitmap object (text.bitmap's
    cache hands out the same array for the same string; the atlas holds it, so that its id
    stays its own).  Full: cleared and filled again."""
    SIZE = 2048

    def __init__(self, ctx):
        self.ctx, self.tex = ctx, None
        self._clear()

    def _clear(self):
        self.places: dict = {}
        self.x = self.y = self.shelf = 0
        self.written = 0                    # bitmaps written since the atlas was (last) cleared

    def place(self, bitmaps, again: bool = True):
        """The T.Placed of every bitmap, new ones written; None where one cannot fit."""
        import moderngl
        if self.tex is None:
            self.tex = self.ctx.texture((self.SIZE, self.SIZE), 1, alignment=1)
            self.tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        out = []
        for b in bitmaps:
            hit = self.places.get(id(b))
            if hit is None:
                h, w = b.shape
                if self.x + w + 1 > self.SIZE:
                    self.x, self.y, self.shelf = 0, self.y + self.shelf + 1, 0
                if w + 1 > self.SIZE or self.y + h + 1 > self.SIZE:
                    if not again:
                        return None
                    self._clear()
                    return self.place(bitmaps, again=False)
                hit = self.places[id(b)] = (T.Placed(self.x, self.y, w, h), b)
                self.tex.write(np.ascontiguousarray(b, np.uint8).tobytes(), viewport=(self.x, self.y, w, h),
                               alignment=1)
                self.x += w + 1
                self.shelf = max(self.shelf, h)
                self.written += 1
            out.append(hit[0])
        return out

    def release(self):
        if self.tex is not None:
            self.tex.release()
        self.tex = None


class Renderer:
    """GL programs for one context; draw(canvas, fbo) renders a whole Canvas.

    With cache=True (the live viewer) the renderer keeps a copy of the target after the
    longest run of draw calls that the last two canvases began with (the page, the cards, the
    grid of a held view ...): a canvas that begins with the same calls starts from that copy
    and draws only the rest, to the same pixels.  The target must then be single-sampled; its
    text comes from an Atlas kept between frames (a string's bitmap uploaded once)."""

    def __init__(self, ctx, cache: bool = False):
        self.ctx = ctx
        self.fill = ctx.program(vertex_shader=FILL_VS, fragment_shader=FILL_FS)
        self.line = ctx.program(vertex_shader=LINE_VS, fragment_shader=LINE_FS)
        self.line_i = ctx.program(vertex_shader=LINE_INSTANCED_VS, fragment_shader=LINE_FS)
        self.corners = ctx.buffer(CORNERS.tobytes())
        self.dot = ctx.program(vertex_shader=DOT_VS, fragment_shader=DOT_FS)
        self.strip = ctx.program(vertex_shader=STRIP_VS, fragment_shader=STRIP_FS)
        self.text = ctx.program(vertex_shader=TEX_VS, fragment_shader=TEXT_FS)
        self.img = ctx.program(vertex_shader=TEX_VS, fragment_shader=IMAGE_FS)
        self.cache = cache
        self._last_keys: list = []          # the previous canvas's draw calls
        self._cached_keys: list = []        # the calls whose result _cache_fb holds
        self._cache_fb = None
        self.reused = 0                     # draw calls the last draw() took from the copy
        self.atlas = Atlas(ctx) if cache else None
        self._pool: dict = {}               # (program, format) -> kept [buffer, vertex array]s
        self._taken: dict = {}              # how many of each this draw() has used
        self.uploads = 0                    # vertex buffers written (all draws)

    def release(self):
        for p in (self.fill, self.line, self.line_i, self.dot, self.strip, self.text, self.img, self.corners):
            p.release()
        self._drop_cache()
        self._drop_pool()
        if self.atlas is not None:
            self.atlas.release()

    def _drop_pool(self):
        for slots in self._pool.values():
            for buf, vao, _ in slots:
                vao.release()
                buf.release()
        self._pool, self._taken = {}, {}

    def _stream(self, prog, fmt: str, names, data: np.ndarray, extra=()):
        """The vertex array of a buffer kept between frames, holding data (float32) at its start:
        the k-th draw of this program and format in a frame takes the k-th kept buffer; it is
        written only where its bytes differ from what it holds (orphaned first, so that no
        frame in flight waits), and replaced where too small.  No buffer or vertex array is made
        and freed each call."""
        raw = np.ascontiguousarray(data, np.float32).tobytes()
        kind = (id(prog), fmt)
        k = self._taken.get(kind, 0)
        self._taken[kind] = k + 1
        slots = self._pool.setdefault(kind, [])
        if k < len(slots) and slots[k][0].size >= len(raw):
            buf, vao, held = slots[k]
            if held != raw:                            # bytes compared, not a hash: never stale
                buf.orphan()
                buf.write(raw)
                slots[k][2] = raw
                self.uploads += 1
            return vao
        size = 1 << max(12, (len(raw) - 1).bit_length())
        buf = self.ctx.buffer(reserve=size)
        buf.write(raw)
        self.uploads += 1
        vao = self.ctx.vertex_array(prog, list(extra) + [(buf, fmt, *names)])
        if k < len(slots):
            slots[k][1].release()
            slots[k][0].release()
            slots[k] = [buf, vao, raw]
        else:
            slots.append([buf, vao, raw])
        return vao

    def _drop_cache(self):
        if self._cache_fb is not None:
            for att in self._cache_fb.color_attachments:
                att.release()
            self._cache_fb.release()
        self._cache_fb, self._cached_keys = None, []

    def _draw(self, prog, data: np.ndarray, fmt: str, names: list[str], size, texture=None):
        if len(data) == 0:
            return
        vao = self._stream(prog, fmt, names, data)
        prog["u_size"].value = size
        if texture is not None:
            texture.use(0)
            prog["u_tex"].value = 0
        vao.render(vertices=len(data))

    def _lines(self, rows: np.ndarray, size):
        """Segments (S, 12) as instances of one quad (LINE_INSTANCED_VS makes expand_lines'
        corners on the device): 12 floats a segment uploaded, not 6 x 14."""
        if len(rows) == 0:
            return
        vao = self._stream(self.line_i, "2f 2f 1f 4f 2f 1f/i", ("in_a", "in_b", "in_hw", "in_color", "in_dash", "in_s0"),
                           rows, extra=[(self.corners, "2f", "in_corner")])
        self.line_i["u_size"].value = size
        self.line_i["u_margin"].value = MARGIN
        vao.render(vertices=len(CORNERS), instances=len(rows))

    def _strips(self, rows: np.ndarray, size):
        """Canvas.strips rows as one triangle strip (expand_strips)."""
        import moderngl
        if len(rows) == 0:
            return
        verts = expand_strips(rows)
        vao = self._stream(self.strip, "2f 1f 1f 4f", ("in_pos", "in_d", "in_hw", "in_color"), verts)
        self.strip["u_size"].value = size
        vao.render(moderngl.TRIANGLE_STRIP, vertices=len(verts))

    def _calls(self, canvas: Canvas) -> list:
        """The canvas's draw calls in order: (key, run); equal keys draw equal pixels."""
        size = (float(canvas.width), float(canvas.height))
        H = canvas.height
        calls = []

        def key(*parts, data=None):
            return parts + (() if data is None else (data.shape, hash(data.tobytes())))

        for k in sorted(canvas.layers):
            layer = canvas.layers[k]
            for clip, rows in _by_clip(layer.fills):
                data = np.concatenate(rows)
                calls.append((key("fills", k, clip, data=data), lambda clip=clip, data=data: (
                    self._scissor(clip, H), self._draw(self.fill, data, "2f 4f 1f",
                                                       ["in_pos", "in_color", "in_pattern"], size))))
            for clip, items in _by_clip(layer.images):
                ident = tuple((x, y, w, h, smooth, rgba.shape, hash(rgba.tobytes())) for x, y, w, h, rgba, smooth in items)
                calls.append((key("images", k, clip, ident), lambda clip=clip, items=items: (
                    self._scissor(clip, H), [self._image(*it, size) for it in items])))
            for clip, rows in _by_clip(layer.strips):
                data = np.concatenate(rows)
                calls.append((key("strips", k, clip, data=data), lambda clip=clip, data=data: (
                    self._scissor(clip, H), self._strips(data, size))))
            for clip, rows in _by_clip(layer.lines):
                data = np.concatenate(rows)
                calls.append((key("lines", k, clip, data=data), lambda clip=clip, data=data: (
                    self._scissor(clip, H), self._lines(data, size))))
            for clip, rows in _by_clip(layer.dots):
                data = np.concatenate(rows)
                calls.append((key("dots", k, clip, data=data), lambda clip=clip, data=data: (
                    self._scissor(clip, H), self._draw(self.dot, expand_dots(data), "2f 2f 1f 4f 4f 1f",
                                                       ["in_pos", "in_c", "in_r", "in_fill", "in_stroke", "in_sw"],
                                                       size))))
            for clip, items in _by_clip(layer.texts):
                ident = tuple((x, y, s, c, b.shape) for x, y, b, c, s in items)
                calls.append((key("texts", k, clip, ident), lambda clip=clip, items=items: (
                    self._scissor(clip, H), self._texts(items, size))))
        return calls

    def draw(self, canvas: Canvas, fbo):
        import moderngl
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, canvas.width, canvas.height)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA,
                          moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        self._taken = {}
        calls = self._calls(canvas)
        keys = [("canvas", canvas.width, canvas.height, canvas.background)] + [c[0] for c in calls]
        start = 0
        if self.cache:
            m = 0                                          # the run shared with the last canvas
            for a, b in zip(keys, self._last_keys):
                if a != b:
                    break
                m += 1
            self._last_keys = keys
            c = len(self._cached_keys)
            if c and keys[:c] == self._cached_keys and c >= m:
                ctx.scissor = None
                ctx.copy_framebuffer(fbo, self._cache_fb)
                fbo.use()
                start = c - 1
            else:
                fbo.clear(*canvas.background)
                try:
                    for _, run in calls[:max(0, m - 1)]:
                        run()
                finally:
                    ctx.scissor = None
                if m > 1:
                    self._snapshot(fbo, canvas, keys[:m])
                    fbo.use()
                start = max(0, m - 1)
        else:
            fbo.clear(*canvas.background)
        self.reused = start
        try:
            for _, run in calls[start:]:
                run()
        finally:
            ctx.scissor = None

    def _snapshot(self, fbo, canvas: Canvas, keys: list):
        size = (canvas.width, canvas.height)
        if self._cache_fb is None or self._cache_fb.size != size:
            self._drop_cache()
            self._cache_fb = self.ctx.framebuffer(color_attachments=[self.ctx.renderbuffer(size, 4)])
        self.ctx.copy_framebuffer(self._cache_fb, fbo)
        self._cached_keys = keys

    def _scissor(self, clip, height: int):
        if clip is None:
            self.ctx.scissor = None
        else:
            x, y, w, h = clip
            self.ctx.scissor = (x, height - y - h, w, h)      # GL counts rows from the bottom

    def _image(self, x, y, w, h, rgba, smooth, size):
        import moderngl
        tex = self.ctx.texture((rgba.shape[1], rgba.shape[0]), 4, rgba.tobytes(), alignment=1)
        f = moderngl.LINEAR if smooth else moderngl.NEAREST
        tex.filter = (f, f)
        tex.repeat_x = tex.repeat_y = False
        q = _quads(x, y, x + w, y + h, 0.0, 0.0, 1.0, 1.0).reshape(-1, 4)
        data = np.concatenate([q, np.ones((len(q), 4))], axis=1)
        self._draw(self.img, data, "2f 2f 4f", ["in_pos", "in_uv", "in_color"], size, tex)
        tex.release()

    def _texts(self, texts, size):
        import moderngl
        places = self.atlas.place([t[2] for t in texts]) if self.atlas is not None else None
        if places is not None:
            tex, own = self.atlas.tex, False
            H = W = Atlas.SIZE
        else:
            atlas, places = T.pack([t[2] for t in texts])
            H, W = atlas.shape
            tex, own = self.ctx.texture((W, H), 1, atlas.tobytes(), alignment=1), True
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        left = np.array([t[0] for t in texts], float)
        top = np.array([t[1] for t in texts], float)
        px, py, pw, ph = (np.array([getattr(p, a) for p in places], float) for a in "xywh")
        q = _quads(left, top, left + pw, top + ph, px / W, py / H, (px + pw) / W, (py + ph) / H)   # (Q, 6, 4)
        colors = np.repeat(np.array([t[3] for t in texts], float)[:, None, :], 6, axis=1)
        verts = np.concatenate([q, colors], axis=2).reshape(-1, 8)
        self._draw(self.text, verts, "2f 2f 4f", ["in_pos", "in_uv", "in_color"], size, tex)
        if own:
            tex.release()
