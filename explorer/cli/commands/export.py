"""Export the curves of a scene as SVG, DXF, JSON, CSV or PNG.

JSON holds every family in full (all members, their q_k, curvature and vertices, the choice,
the rejected candidates and the reason when empty) and the scene's [[curve]] entries; CSV, SVG
and DXF hold the chosen dLAC of each problem (--all-members: every member) and the scene curves.
SVG and DXF are in the curves' own coordinates (world units, y up) for CAD and drawing tools:
layers chosen / family / rejected / smooth / scene_curves / tangents (SVG: groups, a legend
group and metadata in <desc>; DXF: one LWPOLYLINE per curve).  PNG draws the same through the
viewer's offscreen GL renderer (EGL).  --smooth adds the smooth LAC solving each G1 problem;
--choose energy,limit draws the member of each criterion.  Written atomically to -o/--output
(default: standard output; PNG needs -o).  The format follows the file's suffix (.svg, .dxf,
.json, .csv, .png); --format may name it (it must then agree with the suffix) and is needed
for standard output; an unknown suffix is an error.

SVG and DXF are drawn to scale in the scene's `units` (default mm): SVG width and height in
those units with the viewBox in the curves' coordinates, DXF $INSUNITS set.  The scene's
[render] table gives the defaults of --size (PNG), --choose and --include-rejected; a flag
given here overrides its key.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import PurePath

from ...io.atomic import check_target, write_bytes_atomic
from ...io.progress import Progress
from ...model.errors import InputError
from ..options import (add_limit_arguments, add_output_arguments, guarded_outputs, limits_from_args, load_scene,
                       output_format)
from ..render_flags import check_render_flags, render_options

FORMATS = ("svg", "dxf", "json", "csv", "png")


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene file, or a built-in scene by name (e.g. figure11)")
    p.add_argument("--format", default=None, choices=FORMATS,
                   help="the format (default: the suffix of -o/--output; needed for standard output)")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="PNG size in pixels (default: the scene's [render] size, else 1600x1000)")
    p.add_argument("-o", "--output", "--out", dest="out", metavar="PATH",
                   help="output file (default: standard output)")
    p.add_argument("--choose", default=None, metavar="CRITERIA",
                   help="choice criterion, energy or limit (see `dlac solve --help`); energy,limit draws both "
                        "(default: the scene's [render] choose, else energy)")
    p.add_argument("--include-rejected", action=argparse.BooleanOptionalAction, default=None,
                   help="S-shaped: also members violating (83)/(84), flagged (Fig. 10) "
                        "(default: the scene's [render] or [candidates] include_rejected)")
    p.add_argument("--all-members", action="store_true", help="CSV/SVG/DXF/PNG: every member, not only the chosen")
    p.add_argument("--smooth", action="store_true", help="add the smooth LAC of each G1 problem")
    p.add_argument("--backend", default="numpy", help="kernel backend (see `dlac backends`)")
    add_limit_arguments(p)
    add_output_arguments(p)


def parse_criteria(text: str) -> list[str]:
    from ...pipeline.choose import CRITERIA
    names = [c.strip() for c in text.split(",") if c.strip()]
    bad = [c for c in names if c not in CRITERIA]
    if not names or bad:
        raise InputError(f"--choose: unknown criterion {(bad or [text])[0]!r}; known: {', '.join(sorted(CRITERIA))}")
    return list(dict.fromkeys(names))


def check_format(args) -> None:
    """args.format from the suffix of -o/--output (or checked against it)."""

    named = bool(args.out) and (bool(PurePath(args.out).suffix) or args.format is None)   # a bare name takes --format
    by_suffix = output_format(args.out, {f".{f}": f for f in FORMATS}) if named else None
    if args.format and by_suffix and args.format != by_suffix:
        raise InputError(f"--format {args.format} and -o/--output {args.out} disagree (its suffix means {by_suffix})")
    args.format = args.format or by_suffix
    if args.format is None:
        raise InputError("give --format FORMAT (svg, dxf, json, csv or png) or -o/--output with one of their suffixes")


def run(args):
    with guarded_outputs(args, [args.out], ()):
        return _run(args)


def _run(args):
    from ...io import export
    from ...pipeline.choose import choose
    from ...pipeline.solve import solve_problems
    if args.choose is not None:
        parse_criteria(args.choose)
    check_format(args)
    if args.out:
        check_target(args.out)                                # a folder, or a missing one: before solving
    check_render_flags(args)
    if args.format == "png" and not args.out:
        raise InputError("--format png needs -o/--output PATH")
    limits = limits_from_args(args)
    scene = load_scene(args)
    opts = render_options(scene, args, keys=("size", "include_rejected"))     # [render], flags over it
    criteria = parse_criteria(args.choose if args.choose is not None else opts.choose)
    all_n = opts.include_rejected
    bar = Progress(1.0, label="solve", unit="")                # a terminal only, after a second
    try:
        from ...pipeline.choose import ALWAYS_TWO_SIDED
        two = "always" if any(c in ALWAYS_TWO_SIDED for c in criteria) else None     # every criterion's members
        families = solve_problems(scene.problems, backend=args.backend, all_n=all_n, criterion=criteria[0], two_sided=two,
                                  limits=limits, progress=bar.update)
    finally:
        bar.close()
    also = {c: [choose(f, c) for f in families] for c in criteria[1:]}
    items = export.collect(scene, families, all_members=args.all_members, smooth=args.smooth, also=also)
    meta = export.drawing_meta(scene)
    data = None
    if args.format == "json":
        data = export.to_json(scene, families, items).encode()
    elif not items:
        raise InputError(f"{args.scene}: nothing to export (no chosen curve and no [[curve]])")
    elif args.format == "csv":
        data = export.to_csv(items).encode()
    elif args.format == "svg":
        data = export.to_svg(items, scene.title, families, meta, units=scene.units).encode()
    elif args.format == "dxf":
        data = export.to_dxf(items, scene.title, families, meta, units=scene.units)
    for i, fam in enumerate(families):
        if fam.choice is None:
            name = fam.problem.name or f"problem {i + 1}"
            print(f"dlac: note: {name}: no chosen curve: {fam.reason()}", file=sys.stderr)
    if data is None:
        from ...figure.curveplot import curves_canvas, render_png
        (data,) = render_png([curves_canvas(items, scene.title, opts.size)])
    if args.out:
        write_bytes_atomic(args.out, data)
    else:
        sys.stdout.write(data.decode())
    return 0
