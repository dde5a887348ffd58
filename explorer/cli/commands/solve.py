"""Solve G1 Hermite problems with dLACs and print the family (table or JSON).

One problem from flags (--alpha, --N, --theta0, --theta1, --start, --end) or every problem of
a scene (--scene FILE, or a built-in scene by name: --scene figure11).  Angles in degrees unless
--radians.  A problem without a feasible dLAC is an error (exit 2) when given by flags; in a
scene it is reported in its entry.  --render PNG also draws the families (as `dlac render`: the
feasible family coloured by energy, the chosen member bold) and prints the PNG's path;
-o/--output writes the table or JSON to a file instead of standard output, by its suffix:
.json JSON (as --json), .txt (or none) the table; any other suffix is an error.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from types import SimpleNamespace

from ...io.atomic import check_target, write_bytes_atomic
from ...io.progress import Progress
from ...model.errors import DLACError, InputError
from ..options import (add_limit_arguments, add_output_arguments, guarded_outputs, limits_from_args, load_scene,
                       output_format, scene_include_rejected)
from ..render_flags import check_output, parse_size, render_png


def add_arguments(p):
    p.add_argument("--scene", metavar="SCENE", help="TOML scene file with one or many problems, or a built-in "
                   "scene by name (e.g. figure11)")
    p.add_argument("--alpha", type=str, help="slope alpha of the dLAC (a = alpha - 1); a fraction like -2/3 is fine")
    p.add_argument("--N", type=parse_N, help="N: N + 2 vertices, N + 1 segments (an integer; 39.0 is 39)")
    p.add_argument("--theta0", type=parse_angle, help="tangent direction at the start")
    p.add_argument("--theta1", type=parse_angle, help="tangent direction at the end")
    p.add_argument("--start", default="0,0", metavar="X,Y", help="start point (default 0,0)")
    p.add_argument("--end", default="1,0", metavar="X,Y", help="end point (default 1,0)")
    p.add_argument("--radians", action="store_true", help="angles are in radians")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--all-n", "--include-rejected", dest="all_n", action="store_true",
                   help="S-shaped: also solve every n in 1..N-1 outside Lemma 7.1's range, flagged "
                        "violates_83/violates_84 (Fig. 10); a scene may ask for it with "
                        "[candidates] include_rejected = true")
    p.add_argument("--choose", default="energy", choices=("energy", "limit", "two_sided"),
                   help="choice criterion: energy = minimum discrete fairing energy (87)/(89) "
                        "(Sec. 7.2; the two-sided S-dLAC where its (110) is less); limit = the member "
                        "nearest the smooth LAC of the same data; two_sided = the two-sided S-dLAC (112) "
                        "where one exists (docs/two_sided_s.md), else energy")
    p.add_argument("--backend", default="numpy", help="kernel backend (see `dlac backends`; auto picks one)")
    p.add_argument("--render", metavar="OUT.png",
                   help="also render the families to this PNG (offscreen GL; its folder is created) and print its path")
    p.add_argument("--size", default="1600x1000", metavar="WxH", help="--render size in pixels (default 1600x1000)")
    p.add_argument("-o", "--output", metavar="PATH", help="write the table (.txt) or JSON (.json) here (atomically) "
                   "instead of standard output; the format follows the suffix")
    add_limit_arguments(p)
    add_output_arguments(p)


def parse_point(text: str, flag: str) -> tuple[float, float]:
    from ...model.numbers import parse_number, quote
    parts = text.split(",")
    if len(parts) != 2:
        raise InputError(f"{flag} must be X,Y (two numbers), got {quote(text)}")
    return tuple(parse_number(v, f"{flag} {'XY'[i]}", finite=False) for i, v in enumerate(parts))


def parse_N(text: str) -> int:
    """--N: an integer of any size, or a float of integral value (39.0); its range is checked
    with the problem (explorer.model.problem)."""
    from ...model.numbers import parse_integer
    try:
        return parse_integer(text, "N")
    except DLACError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def parse_angle(text: str) -> float:
    """--theta0 / --theta1: a number (a fraction like 1/3 too); non-finite values are named
    with the problem."""
    from ...model.numbers import parse_number
    try:
        return parse_number(text, "the angle", finite=False)
    except DLACError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def parse_alpha(text: str) -> float:
    from ...model.numbers import parse_number
    return parse_number(text, "--alpha")


def problems_from_args(args):
    """(problems, scene or None): the scene's problems, or one problem from the flags."""
    from ...model.problem import G1Problem
    if args.scene:
        given = [f for f in ("alpha", "N", "theta0", "theta1") if getattr(args, f) is not None]
        if given:
            raise InputError(f"--scene cannot be combined with --{given[0]}")
        scene = load_scene(args)
        return scene.problems, scene
    missing = [f"--{f}" for f in ("alpha", "N", "theta0", "theta1") if getattr(args, f) is None]
    if missing:
        raise InputError(f"missing {', '.join(missing)} (or give --scene FILE)")
    to_rad = (lambda v: v) if args.radians else math.radians
    x0, y0 = parse_point(args.start, "--start")
    x1, y1 = parse_point(args.end, "--end")
    return [G1Problem(x0, y0, to_rad(args.theta0), x1, y1, to_rad(args.theta1),
                      parse_alpha(args.alpha), args.N)], None


def format_z(s) -> str:
    """z with 6 digits; where it lies outside the float range (near alpha = 1: inf or 0), from
    its log (Solution.log_z), e.g. 1.2346e+4500."""
    if s.z is not None and 0 < s.z < math.inf or s.log_z is None:
        return f"{s.z:.6g}"
    e = s.log_z / math.log(10.0)
    k = math.floor(e)
    m = 10.0 ** (e - k)
    if m >= 9.99995:                                  # rounds to 10.0000
        m, k = m / 10.0, k + 1
    return f"{m:.4f}e{k:+d}"


def format_table(fam) -> str:
    from ...model.problem import alpha_text
    pb = fam.problem
    head = (f"{pb.name + ': ' if pb.name else ''}{fam.shape}-shaped dLAC, alpha = {alpha_text(pb.alpha)}, "
            f"N = {pb.N}, l = {fam.frame.ell:.6g}")
    lines = [head]
    if fam.shape == "S":
        lo, hi = fam.n_range
        lines.append(f"  Lemma 7.1 (85): {lo:.3f} <= n <= {hi:.3f};  (86) N >= {fam.bound_86:.3f}")
        e_heads = ("energy (89)", "energy (87)") if pb.alpha != 1 else ("E (a->0)", "E (a->0) sum")
        lines.append(f"  {'':1}{'#':>3} {'n':>4} {'delta' if pb.alpha != 1 else 'ratio':>14} {'z':>12} {'kappa(deg)':>11} "
                     f"{e_heads[0]:>14} {e_heads[1]:>14}  status")
        for i, s in enumerate(fam.solutions):
            lines.append(s_line(fam, i, s))
    else:
        e_heads = ("energy", "energy (87)") if pb.alpha != 1 else ("E (a->0)", "E (a->0) sum")
        lines.append(f"  {'':1}{'#':>3} {'beta':>14} {'q0':>12} {'kappa(deg)':>11} "
                     f"{e_heads[0]:>14} {e_heads[1]:>14}  status")
        for i, s in enumerate(fam.solutions):
            mark = "*" if i == fam.choice else " "
            if s.two_sided:                                  # inflecting C data: the two-sided S-dLAC
                lines.append(s_line(fam, i, s))
                continue
            lines.append(f"  {mark}{i:>3} {s.beta:>14.8g} {s.q[0]:>12.6g} {math.degrees(s.kappa):>11.5f} "
                         f"{s.energy:>14.8g} {s.energy_direct:>14.8g}  {s.status}")
    counts = fam.status_counts()
    rej = {k: v for k, v in counts.items() if k != "ok"}
    if rej:
        lines.append("  rejected: " + ", ".join(f"{v} {k}" for k, v in sorted(rej.items())))
    if pb.alpha == 1 and fam.solutions:
        lines.append("  E (a->0): at alpha = 1 (a = 0) both energy columns hold 2N + 2 sum (log u_k)^2, the limit "
                     "of 2N + ((87) - 2N)/a^2 (the closed form, and the sum)")
    for note in fam.notes:
        lines.append(f"  note: {note}")
    if fam.choice is not None:
        label = CRITERION_LABELS.get(fam.criterion, fam.criterion)
        if pb.alpha == 1 and fam.criterion == "energy":
            label = "minimum energy E (a->0)"
        lines.append(f"  * chosen: {label}")
    else:
        lines.append(f"  {fam.reason()}")
    return "\n".join(lines)


def s_line(fam, i: int, s) -> str:
    """One S member's table line; a two-sided one (docs/two_sided_s.md) with its right branch:
    delta and kappa are delta_L and kappa_L there."""
    mark = "*" if i == fam.choice else " "
    d = s.delta if s.delta is not None else s.ratio      # alpha = 1: the ratio q_{k+1}/q_k
    line = (f"  {mark}{i:>3} {s.n:>4} {d:>14.8g} {format_z(s):>12} "
            f"{math.degrees(s.kappa):>11.5f} {s.energy:>14.8g} {s.energy_direct:>14.8g}  {s.status}")
    if s.two_sided:
        line += f" (two-sided: kappa_R = {math.degrees(s.kappa_r):.5f} deg, delta_R = {s.delta_r:.8g})"
    return line


CRITERION_LABELS = {"energy": "minimum energy (87)/(89)/(110)",
                    "limit": "limit-consistent (nearest the smooth LAC of the same data)",
                    "two_sided": "the two-sided S-dLAC (112)"}


def include_rejected(args, problems_scene) -> bool:
    """--include-rejected, or the scene's [candidates] include_rejected = true."""
    return bool(args.all_n or scene_include_rejected(problems_scene))


def run(args):
    with guarded_outputs(args, [args.output, args.render], ()):
        return _run(args)


def _run(args):
    from kernels import get_backend

    from ...pipeline.solve import solve_problems
    limits = limits_from_args(args)
    problems, scene = problems_from_args(args)
    from_scene = scene is not None
    ctx = size = None
    if args.render:
        from ...figure import create_context
        size = parse_size(args.size)
        if not args.render.lower().endswith(".png"):
            raise InputError(f"--render {args.render!r} must end with .png")
    if args.output:
        fmt = output_format(args.output, {".json": "json", ".txt": "table"}, default="json" if args.json else "table")
        if fmt == "table" and args.json:
            raise InputError(f"-o/--output {args.output}: --json writes JSON, to a .json file")
        args.json = fmt == "json"
        check_target(args.output)                             # a folder, or a missing one: before solving
    backend = get_backend(args.backend)
    if args.backend.strip() == "auto":
        print(f"dlac: backend auto -> {backend.name} ({backend.device_name})", file=sys.stderr)
    if args.render:
        ctx = create_context()                                # fail early without a GL driver
    bar = Progress(1.0, label="solve", unit="")           # a terminal only, after a second (large N)
    try:
        families = solve_problems(problems, backend=backend, all_n=include_rejected(args, scene),
                                  criterion=args.choose, limits=limits, progress=bar.update)
        bar.close()
        if not from_scene and families[0].choice is None:
            raise DLACError(families[0].reason())
        if args.json:
            out = [f.to_dict() for f in families]
            text = json.dumps(out if from_scene else out[0], allow_nan=False) + "\n"
        else:
            text = "\n\n".join(format_table(f) for f in families) + "\n"
        png = None
        if args.render:
            png, _ = render_png(scene if scene is not None else flag_scene(families[0]), families, size=size,
                                backend=backend.name, ctx=ctx)
    finally:
        bar.close()
        if ctx is not None:
            ctx.release()
    notes = []
    if args.output:
        write_bytes_atomic(args.output, text.encode())
        notes.append(f"wrote {args.output}")
    else:
        sys.stdout.write(text)
    if png is not None:
        check_output(args.render, create_folder=True)
        write_bytes_atomic(args.render, png)
        notes.append(f"rendered {args.render}")
    stream = sys.stderr if args.json and not args.output else sys.stdout
    for line in notes:
        print(line if stream is sys.stdout else f"dlac: {line}", file=stream)
    return 0


def flag_scene(fam):
    """What the figure needs of a scene, for one problem given by flags."""
    pb = fam.problem
    title = (f"{fam.shape}-shaped dLAC, alpha = {pb.alpha:.6g}, N = {pb.N}, theta0 = {math.degrees(pb.theta0):.6g} deg, "
             f"theta1 = {math.degrees(pb.theta1):.6g} deg")
    return SimpleNamespace(title=title, sweep_axes={}, curves=[])
