"""The figure engine: figures of G1 problems, their feasible dLAC families, the chosen member,
splines, curves and design maps, drawn headless into PNGs.

Data flows one way: families (explorer.solve) -> a Canvas of 2-D primitives in pixels
(figure.py and its panels: curve_panel, curvature_panel, param_map, design_map, plot; curveplot
and splineplot for curves and splines) -> a GL renderer (renderer.py) into an offscreen
framebuffer (raster.py).  gl.py is the one place that makes GL contexts.  Used by `dlac render`,
`export`, `spline`, `flow`, `regress`, `bench` and the interactive viewer (explorer.viewer),
which sits above it.
"""
from .figure import FigureOptions, build_figure, figure_for_scene, render_scene
from .gl import create_context
from .raster import encode_png, render_canvas

__all__ = ["FigureOptions", "build_figure", "create_context", "encode_png", "figure_for_scene",
           "render_canvas", "render_scene"]
