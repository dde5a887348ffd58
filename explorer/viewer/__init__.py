"""The viewer: figures of G1 problems, their feasible dLAC families and the chosen member.

Data flows one way: families (explorer.solve) -> a Canvas of 2-D primitives in pixels
(figure.py and its panels) -> a GL renderer (renderer.py) into an offscreen framebuffer or a
glfw window (window.py).  gl.py is the one place that makes GL contexts.
"""
from .figure import FigureOptions, build_figure, figure_for_scene
from .gl import create_context
from .raster import encode_png, render_canvas, render_scene

__all__ = ["FigureOptions", "build_figure", "create_context", "encode_png", "figure_for_scene",
           "render_canvas", "render_scene"]
