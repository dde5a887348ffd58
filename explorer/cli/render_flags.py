"""What the commands that draw share: the [render] flags (--size, --map, --comb, --max-panels,
--choose, --include-rejected) and their check, the PNG output's check, a solved scene's PNG
(explorer.figure.figure) and the design map of --resolution.  Commands import these from here,
never from one another."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..io.atomic import check_target
from ..model.errors import InputError, OutputError
from .options import scene_include_rejected


def parse_size(text, what: str = "--size") -> tuple[int, int]:
    """'WIDTHxHEIGHT' -> (w, h): explorer.io.render_spec.parse_size, the one parser of sizes
    (imported here, not when the parser is built)."""
    from ..io.render_spec import parse_size as parse
    return parse(text, what)


def add_render_arguments(p, keys=("size", "map", "comb", "max_panels", "choose", "include_rejected")):
    """The options a scene's [render] table may set: default None (not given: the scene's key,
    else the default of explorer.io.render_spec.RenderVariant)."""
    flag = argparse.BooleanOptionalAction
    if "size" in keys:
        p.add_argument("--size", default=None, metavar="WxH",
                       help="image size in pixels (default: [render] size, else 1600x1000)")
    if "choose" in keys:
        p.add_argument("--choose", default=None, choices=("energy", "limit", "two_sided"),
                       help="choice criterion (see `dlac solve --help`; default: [render] choose, else energy)")
    if "include_rejected" in keys:
        p.add_argument("--include-rejected", action=flag, default=None,
                       help="S-shaped: also draw members violating (83)/(84), dashed red (Fig. 10) "
                            "(default: [render] or [candidates] include_rejected)")
    if "map" in keys:
        p.add_argument("--map", action=flag, default=None,
                       help="add the parameter-space map of each problem, and the design-space map of sweeps "
                            "(default: [render] map)")
    if "comb" in keys:
        p.add_argument("--comb", action=flag, default=None,
                       help="add the curvature comb and the curvature / log-curvature-graph panel "
                            "(default: [render] comb)")
    if "max_panels" in keys:
        p.add_argument("--max-panels", type=int, default=None, metavar="K",
                       help="at most K problem panels; larger scenes are sampled evenly "
                            "(default: [render] max_panels, else 12)")


def render_options(scene, args, keys=("size", "map", "comb", "max_panels", "choose", "include_rejected"),
                   variant: str | None = None):
    """The scene's [render] variant (explorer.io.render_spec) with the flags of args over it;
    include_rejected also from the scene's [candidates] where neither the flag nor [render] sets it."""
    from dataclasses import replace       # (dataclasses imports inspect: not at `dlac --help`)

    from ..io import render_spec
    v = render_spec.pick(scene.render, variant, scene.path)
    v = render_spec.resolve(v, **{k: getattr(args, k, None) for k in keys})
    if getattr(args, "include_rejected", None) is None and "include_rejected" not in v.given:
        v = replace(v, include_rejected=scene_include_rejected(scene))
    return v


def check_render_flags(args) -> None:
    """The flags of add_render_arguments, checked before the scene is read."""
    if getattr(args, "size", None) is not None:
        parse_size(args.size)
    if getattr(args, "resolution", None) is not None:
        from ..pipeline.design import parse_resolution
        args.resolution = parse_resolution(args.resolution)
    if getattr(args, "max_panels", None) is not None and args.max_panels < 1:
        raise InputError(f"--max-panels must be at least 1, got {args.max_panels}")


def check_output(path: str, create_folder: bool = False) -> None:
    if not path.lower().endswith(".png"):
        raise InputError(f"output {path!r} must end with .png")
    folder = Path(path).parent
    if create_folder and not folder.exists():
        try:
            folder.mkdir(parents=True)
        except OSError as e:
            raise OutputError(f"cannot write {path}: cannot create folder {folder}: {e.strerror or e}") from None
    check_target(path)


def render_png(scene, families, *, size, backend: str, map_: bool = False, comb: bool = False,
               max_panels: int = 12, ctx=None, design=None) -> tuple[bytes, object]:
    """PNG bytes of the figure of a solved scene (explorer.figure.figure) and its FigureInfo;
    design: a DesignGrid to draw as the design map (--resolution)."""
    from ..figure import FigureOptions, create_context, encode_png, figure_for_scene, render_canvas
    own = ctx is None
    ctx = create_context() if own else ctx
    try:
        opts = FigureOptions(map=map_, comb=comb, backend=backend, max_panels=max_panels, design=design)
        canvas, info = figure_for_scene(scene, families, opts, size)
        return encode_png(render_canvas(canvas, ctx)), info
    finally:
        if own:
            ctx.release()


def design_map(scene, resolution: int, backend: str, limits):
    """The R x R design map of the scene (explorer.pipeline.design): at its first problem's
    alpha, N and ends, over the tangents' swept ranges, one batch on the backend."""
    from ..pipeline.design import design_cells, grid_axes
    from ..figure.design_map import DesignGrid
    if not len(scene.problems):
        raise InputError(f"--resolution: {scene.path} has no G1 problem to map (only [[curve]] entries)")
    pb = scene.problems[0]
    t0, t1 = grid_axes(scene.problems, resolution)
    return DesignGrid.of(design_cells(t0, t1, pb.alpha, pb.N, (pb.x0, pb.y0), (pb.x1, pb.y1),
                                      backend=backend, limits=limits))
