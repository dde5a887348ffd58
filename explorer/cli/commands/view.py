"""Design dLACs by hand in a live window: drag the end points and tangent handles, watch the family re-solve.

Mouse: drag the start and end points and the tips of the two end-tangent arrows (shift snaps:
tangents to 1 degree, points to 0.01 of the chord); the family re-solves and redraws on every
move, and the view holds still while you drag (r frames the curves again).  A click picks a
member; m shows the design map (--map-resolution R: R x R problems over theta0 x theta1 at
the edited alpha, N and ends, solved again when they change): the mouse over a cell shows
its numbers, a click opens that problem; dragging elsewhere pans, the wheel zooms.  Keys: ctrl+z or u undo, ctrl+y,
ctrl+shift+z or y redo; 1-4 choose alpha / theta0 / theta1 / N, left/right (or right-drag)
change it; Tab cycles the solution; m and c toggle the maps and the curvature comb;
PgUp/PgDn switch problem; s saves the view as PNG; h hides the help; q quits.  The status
line shows the backend, the solve time and the frame time.  --backend auto (the default)
times one solve on the automatic choice, Warp's CPU device and numpy and keeps the fastest.
--screenshot PATH plays --script, renders --frames K frames in the real window, saves its
contents as PNG, prints a JSON summary (with the drag frames' times) and exits (for tests and
CI under Xvfb).

The scene's [render] table gives the window size and whether the maps and the curvature comb
show from the start (its size, map and comb keys); --size, --map/--no-map and --comb/--no-comb
override them.
"""
from __future__ import annotations

from pathlib import Path

from ...model.errors import InputError, OutputError
from ..options import add_limit_arguments, add_output_arguments, guarded_outputs, load_scene
from ..render_flags import add_render_arguments, check_output, parse_size, render_options

DEFAULT_WINDOW = (1280, 800)


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene file, or a built-in scene by name (e.g. figure11)")
    p.add_argument("--backend", default="auto",
                   help="kernel backend for re-solving (default auto: the fastest here; see `dlac backends`)")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="window size (default: the scene's [render] size, else 1280x800)")
    add_render_arguments(p, keys=("map", "comb"))
    p.add_argument("--map-resolution", default=None, metavar="R",
                   help="the design map (m): R x R problems over (theta0, theta1) at the edited alpha, N and "
                        "ends, solved again when they change, on --backend (auto: the automatic choice); 2..1024, "
                        "default 256 (48 on the numpy reference, where 65 536 problems take minutes)")
    p.add_argument("--problem", type=int, default=1, metavar="I", help="start at the scene's I-th problem")
    p.add_argument("--save-dir", default=".", metavar="DIR", help="where the s key saves PNGs (default .)")
    p.add_argument("-o", "--output", "--screenshot", dest="screenshot", metavar="OUT.png",
                   help="play --script, save the window as PNG and exit")
    p.add_argument("--frames", type=int, default=3, metavar="K", help="frames before --screenshot (default 3)")
    p.add_argument("--script", default="", metavar="EVENTS",
                   help="comma-separated keys and mouse events played in the window, e.g. "
                        "3,right,tab,c or drag:theta1:30,drag:end:1.2:0.1:shift,m,click:design:40:-15")
    add_limit_arguments(p, solve=False)
    add_output_arguments(p)


def run(args):
    with guarded_outputs(args, [args.screenshot], ()):
        return _run(args)


def _run(args):
    from ...viewer.script import parse_script
    from ...viewer.window import view
    if args.size is not None:
        parse_size(args.size)
    if args.frames < 1:
        raise InputError(f"--frames must be at least 1, got {args.frames}")
    if args.screenshot:
        check_output(args.screenshot)
    if not Path(args.save_dir).is_dir():
        raise OutputError(f"--save-dir {args.save_dir}: no such folder")
    parse_script(args.script)
    from ...pipeline.design import parse_resolution
    resolution = None if args.map_resolution is None else parse_resolution(args.map_resolution, "--map-resolution")
    scene = load_scene(args)
    opts = render_options(scene, args, keys=("size", "map", "comb"))       # [render], flags over it
    size = opts.size if args.size is not None or "size" in opts.given else DEFAULT_WINDOW
    # the maps and the comb shown from the start: their keys (m, c) played before --script
    script = parse_script(",".join((["m"] if opts.map else []) + (["c"] if opts.comb else []) +
                                   ([args.script] if args.script.strip() else [])))
    if not 1 <= args.problem <= len(scene.problems):
        raise InputError(f"--problem {args.problem}: the scene has {len(scene.problems)} problem(s)")
    if args.backend != "auto":
        from kernels import get_backend
        get_backend(args.backend)                     # unknown backend: one line, before a window
    return view(scene, args.backend, size, args.problem - 1, args.screenshot, args.frames, script, args.save_dir,
                resolution)
