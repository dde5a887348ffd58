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

import sys

from ...io.atomic import write_bytes_atomic
from ...io.progress import Progress
from ...model.errors import InputError
from ..options import add_limit_arguments, add_output_arguments, guarded_outputs, limits_from_args, load_scene
from ..render_flags import (add_render_arguments, check_output, check_render_flags, design_map, render_options,
                            render_png)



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


def run(args):
    with guarded_outputs(args, [args.output], ()):
        return _run(args)


def _run(args):
    from ...pipeline.solve import solve_problems
    from ...figure import create_context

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
