"""Export the curves of a scene as SVG, JSON, CSV or PNG.

JSON holds every family in full (all members, their q_k, curvature and vertices, the choice,
the rejected candidates and the reason when empty) and the scene's [[curve]] entries; CSV and
SVG hold the chosen dLAC of each problem (--all-members: every member) and the scene curves;
PNG draws the same through the viewer's offscreen GL renderer (EGL).
--smooth adds the smooth LAC solving each G1 problem.  Written atomically to --out (default:
standard output).
"""
from __future__ import annotations

import sys
from pathlib import Path

from ...model.errors import DLACError


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene")
    p.add_argument("--format", required=True, choices=("svg", "json", "csv", "png"))
    p.add_argument("--size", default="1600x1000", metavar="WxH", help="PNG size in pixels (default 1600x1000)")
    p.add_argument("--out", metavar="PATH", help="output file (default: standard output)")
    p.add_argument("--choose", default="energy", choices=("energy", "limit"),
                   help="choice criterion (see `dlac solve --help`)")
    p.add_argument("--include-rejected", action="store_true",
                   help="S-shaped: also members violating (83)/(84), flagged (Fig. 10)")
    p.add_argument("--all-members", action="store_true", help="CSV/SVG: every member, not only the chosen")
    p.add_argument("--smooth", action="store_true", help="add the smooth LAC of each G1 problem")
    p.add_argument("--backend", default="numpy", help="kernel backend (see `dlac backends`)")


def run(args):
    from ...io import export
    from ...io.atomic import write_bytes_atomic
    from ...io.scene import load_scene
    from ...pipeline.solve import solve_problems
    from .solve import no_choice_reason, scene_include_rejected
    if args.out:
        folder = Path(args.out).parent
        if not folder.is_dir():
            raise DLACError(f"cannot write {args.out}: folder {folder} does not exist")
    if args.format == "png":
        from .render import parse_size
        parse_size(args.size)
        if not args.out:
            raise DLACError("--format png needs --out PATH")
    scene = load_scene(args.scene)
    all_n = args.include_rejected or scene_include_rejected(scene)
    families = solve_problems(scene.problems, backend=args.backend, all_n=all_n, criterion=args.choose)
    items = export.collect(scene, families, all_members=args.all_members, smooth=args.smooth)
    if args.format == "json":
        text = export.to_json(scene, families, items)
    elif not items:
        raise DLACError(f"{args.scene}: nothing to export (no chosen curve and no [[curve]])")
    elif args.format == "png":
        text = None
    else:
        text = export.to_csv(items) if args.format == "csv" else export.to_svg(items, scene.title)
    for i, fam in enumerate(families):
        if fam.choice is None:
            name = fam.problem.name or f"problem {i + 1}"
            print(f"dlac: note: {name}: no chosen curve: {no_choice_reason(fam)}", file=sys.stderr)
    if text is None:
        from ...viewer.curveplot import curves_canvas, render_png
        from .render import parse_size
        if not args.out:
            raise DLACError("--format png needs --out PATH")
        (data,) = render_png([curves_canvas(items, scene.title, parse_size(args.size))])
        write_bytes_atomic(args.out, data)
    elif args.out:
        write_bytes_atomic(args.out, text.encode())
    else:
        sys.stdout.write(text)
    return 0
