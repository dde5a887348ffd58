"""Render a scene to PNG offscreen (EGL): each problem's feasible dLAC family and its chosen member.

One panel per G1 problem: the feasible family thin and coloured by energy (legend: n, delta,
energy), the chosen member bold with the inflection edge red, negative turning green and
positive turning blue (the paper's Fig. 11), vertices, chord and end tangents.  --map adds the
parameter-space map of each problem (and the design-space map of a theta0 x theta1 sweep),
--comb the curvature comb and the curvature / log-curvature-graph panel.
"""
from __future__ import annotations

import re
import sys

from ...model.errors import DLACError

SIZE_RE = re.compile(r"^\s*(\d+)\s*[xX\u00d7]\s*(\d+)\s*$")
MIN_SIZE, MAX_SIZE = 200, 8192


def parse_size(text: str) -> tuple[int, int]:
    m = SIZE_RE.match(text or "")
    if not m:
        raise DLACError(f"--size must be WIDTHxHEIGHT in pixels, like 1600x1000, got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (MIN_SIZE <= w <= MAX_SIZE and MIN_SIZE <= h <= MAX_SIZE):
        raise DLACError(f"--size {w}x{h}: each side must be between {MIN_SIZE} and {MAX_SIZE} pixels")
    return w, h


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene (see scenes/)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png", help="PNG to write (atomically)")
    p.add_argument("--size", default="1600x1000", metavar="WxH", help="image size in pixels (default 1600x1000)")
    p.add_argument("--backend", default="numpy", help="kernel backend for the solves (see `dlac backends`)")
    p.add_argument("--map", action="store_true",
                   help="add the parameter-space map of each problem, and the design-space map of sweeps")
    p.add_argument("--comb", action="store_true",
                   help="add the curvature comb and the curvature / log-curvature-graph panel")
    p.add_argument("--max-panels", type=int, default=12, metavar="K",
                   help="at most K problem panels; larger scenes are sampled evenly (default 12)")


def check_output(path: str) -> None:
    from pathlib import Path
    if not path.lower().endswith(".png"):
        raise DLACError(f"output {path!r} must end with .png")
    folder = Path(path).parent
    if not folder.is_dir():
        raise DLACError(f"cannot write {path}: folder {folder} does not exist")


def run(args):
    from ...io.atomic import write_bytes_atomic
    from ...io.scene import load_scene
    from ...pipeline.solve import solve_problems
    from ...viewer import FigureOptions, create_context, encode_png, figure_for_scene, render_canvas

    size = parse_size(args.size)
    if args.max_panels < 1:
        raise DLACError(f"--max-panels must be at least 1, got {args.max_panels}")
    check_output(args.output)
    scene = load_scene(args.scene)
    ctx = create_context()                                    # fail early without a GL driver
    try:
        families = solve_problems(scene.problems, backend=args.backend)
        opts = FigureOptions(map=args.map, comb=args.comb, backend=args.backend, max_panels=args.max_panels)
        canvas, info = figure_for_scene(scene, families, opts, size)
        pixels = render_canvas(canvas, ctx)
    finally:
        ctx.release()
    write_bytes_atomic(args.output, encode_png(pixels))
    if len(info.shown) < len(families):
        print(f"dlac: note: {args.output} shows {len(info.shown)} of {len(families)} problems "
              f"(evenly sampled, to keep panels legible); a larger --size or --max-panels shows more",
              file=sys.stderr)
    return 0
