"""Explore a scene live: a window to change alpha, theta0, theta1 and N and watch the family.

Keys: 1-4 choose alpha / theta0 / theta1 / N, left/right (or right-drag) change it and re-solve
on --backend, Tab cycles the solution (a click picks one), drag pans, the wheel zooms, m and c
toggle the parameter map and the curvature comb, PgUp/PgDn switch problem, s saves the view as
PNG, q quits.  --screenshot PATH renders --frames K frames in the real window, saves its
contents as PNG and exits (for tests and CI under Xvfb).
"""
from __future__ import annotations

from pathlib import Path

from ...model.errors import DLACError
from ..options import add_limit_arguments, load_scene


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene file, or a built-in scene by name (e.g. figure11)")
    p.add_argument("--backend", default="numpy", help="kernel backend for re-solving (see `dlac backends`)")
    p.add_argument("--size", default="1280x800", metavar="WxH", help="window size (default 1280x800)")
    p.add_argument("--problem", type=int, default=1, metavar="I", help="start at the scene's I-th problem")
    p.add_argument("--save-dir", default=".", metavar="DIR", help="where the s key saves PNGs (default .)")
    p.add_argument("-o", "--output", "--screenshot", dest="screenshot", metavar="OUT.png",
                   help="render, save the window as PNG and exit")
    p.add_argument("--frames", type=int, default=3, metavar="K", help="frames before --screenshot (default 3)")
    p.add_argument("--script", default="", metavar="KEYS",
                   help="comma-separated keys applied at start, e.g. 3,right,right,tab,c")
    add_limit_arguments(p, solve=False)


def run(args):
    from ...viewer.state import KEYS
    from ...viewer.window import view
    from .render import check_output, parse_size
    size = parse_size(args.size)
    if args.frames < 1:
        raise DLACError(f"--frames must be at least 1, got {args.frames}")
    if args.screenshot:
        check_output(args.screenshot)
    if not Path(args.save_dir).is_dir():
        raise DLACError(f"--save-dir {args.save_dir}: no such folder")
    script = [k.strip() for k in args.script.split(",") if k.strip()]
    bad = [k for k in script if k not in KEYS]
    if bad:
        raise DLACError(f"--script: unknown key {bad[0]!r}; known: {', '.join(sorted(KEYS))}")
    scene = load_scene(args)
    if not 1 <= args.problem <= len(scene.problems):
        raise DLACError(f"--problem {args.problem}: the scene has {len(scene.problems)} problem(s)")
    from kernels import get_backend
    get_backend(args.backend)                         # unknown backend: one line, before a window
    return view(scene, args.backend, size, args.problem - 1, args.screenshot, args.frames, script, args.save_dir)
