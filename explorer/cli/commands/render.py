"""Render a scene to PNG offscreen (EGL): each problem's feasible dLAC family and its chosen member.

One panel per G1 problem: the feasible family thin and coloured by energy (legend: n, delta,
energy), the chosen member bold with the inflection edge red, negative turning green and
positive turning blue (the paper's Fig. 11), vertices, chord and end tangents; members kept
although they violate (83)/(84) (--include-rejected, or the scene's [candidates]
include_rejected, Fig. 10) dashed red.  A scene's [[curve]] entries get a panel of their own
(a scene of curves alone: that panel, Figs. 1 and 6).  --choose picks the chosen member by
another criterion, --map adds the parameter-space map of each problem (and the design-space map
of a theta0 x theta1 sweep), --comb the curvature comb and the curvature / log-curvature-graph
panel.

The scene's [render] table (size, map, comb, max_panels, choose, include_rejected;
explorer/io/render_spec.py) gives the defaults of these options; a flag given here overrides
its key (--no-map, --no-comb, --no-include-rejected turn a key off), and --variant NAME renders
one of its [render.variants] instead of the plain render.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ...io.atomic import check_target, write_bytes_atomic
from ...io.progress import Progress
from ...model.errors import InputError, OutputError
from ..options import (add_limit_arguments, add_output_arguments, guarded_outputs, limits_from_args, load_scene,
                       scene_include_rejected)



def parse_size(text, what: str = "--size") -> tuple[int, int]:
    """'WIDTHxHEIGHT' -> (w, h): explorer.io.render_spec.parse_size, the one parser of sizes
    (imported here, not when the parser is built)."""
    from ...io.render_spec import parse_size as parse
    return parse(text, what)


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene file, or a built-in scene by name (e.g. figure11)")
    p.add_argument("-o", "--output", "--out", dest="output", required=True, metavar="OUT.png",
                   help="PNG to write (atomically)")
    add_render_arguments(p)
    p.add_argument("--backend", default="numpy", help="kernel backend for the solves (see `dlac backends`)")
    p.add_argument("--resolution", default=None, metavar="R",
                   help="with --map: the design map as R x R problems over (theta0, theta1) at the first "
                        "problem's alpha, N and ends (the sweep's ranges, else -90..90 degrees), solved as one "
                        "batch on --backend (2..1024; default: the sweep's own cells)")
    p.add_argument("--variant", default=None, metavar="NAME",
                   help="render the scene's [render.variants] NAME (its keys, then the flags here)")
    add_limit_arguments(p)
    add_output_arguments(p)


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

    from ...io import render_spec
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
        from ...pipeline.design import parse_resolution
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
    """PNG bytes of the figure of a solved scene (explorer.viewer.figure) and its FigureInfo;
    design: a DesignGrid to draw as the design map (--resolution)."""
    from ...viewer import FigureOptions, create_context, encode_png, figure_for_scene, render_canvas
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
    from ...pipeline.design import design_cells, grid_axes
    from ...viewer.design_map import DesignGrid
    if not len(scene.problems):
        raise InputError(f"--resolution: {scene.path} has no G1 problem to map (only [[curve]] entries)")
    pb = scene.problems[0]
    t0, t1 = grid_axes(scene.problems, resolution)
    return DesignGrid.of(design_cells(t0, t1, pb.alpha, pb.N, (pb.x0, pb.y0), (pb.x1, pb.y1),
                                      backend=backend, limits=limits))


def run(args):
    with guarded_outputs(args, [args.output], ()):
        return _run(args)


def _run(args):
    from ...pipeline.solve import solve_problems
    from ...viewer import create_context

    check_render_flags(args)
    check_output(args.output)
    limits = limits_from_args(args)
    scene = load_scene(args)
    opts = render_options(scene, args, variant=args.variant)  # [render] (or a variant), flags over it
    if args.resolution is not None and not opts.map:
        raise InputError("--resolution sets the design map's cells: give --map too (or [render] map = true)")
    ctx = create_context()                                    # fail early without a GL driver
    try:
        bar = Progress(1.0, label="solve", unit="")            # a terminal only, after a second
        try:
            families = solve_problems(scene.problems, backend=args.backend, criterion=opts.choose,
                                      all_n=opts.include_rejected, limits=limits, progress=bar.update)
        finally:
            bar.close()
        design = design_map(scene, args.resolution, args.backend, limits) if args.resolution else None
        data, info = render_png(scene, families, size=opts.size, backend=args.backend, map_=opts.map,
                                comb=opts.comb, max_panels=opts.max_panels, ctx=ctx, design=design)
    finally:
        ctx.release()
    write_bytes_atomic(args.output, data)
    if len(info.shown) < len(families):
        print(f"dlac: note: {args.output} shows {len(info.shown)} of {len(families)} problems "
              f"(evenly sampled, to keep panels legible); a larger --size or --max-panels shows more",
              file=sys.stderr)
    return 0
