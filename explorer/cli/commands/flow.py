"""Evolve the curves of a scene by the discrete Burgers flow (39)-(42) and write the frames.

Initial curves: the chosen C-shaped dLAC of every problem (constant turning angle; S-shaped
ones change the sign of the turning angle and are skipped) and the scene's dqac curves.
--power evolves the power curve (segments q_n^a) instead, on which a dLAC/dqAC of any slope
is stationary (44).  Writes DIR/frame_MMMM.json (every --every steps), DIR/flow.csv and
DIR/summary.json (per curve: u drift, turning-angle error, (42) residual); --png also
DIR/frame_MMMM.png, drawn by the viewer's offscreen GL renderer (EGL) in one fixed frame.
A progress bar (the steps of every curve, then the frames written) shows on stderr when it is
a terminal and the run lasts more than a second.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ...io.atomic import check_target, write_bytes_atomic
from ...io.progress import Progress
from ...model.errors import DLACError, InputError, OutputError
from ..options import add_limit_arguments, add_output_arguments, guarded_outputs, limits_from_args, load_scene
from ..render_flags import parse_size


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene file, or a built-in scene by name (e.g. flow)")
    p.add_argument("--steps", type=int, required=True, metavar="K", help="number of time steps")
    p.add_argument("--sigma", type=float, default=None,
                   help="time step sigma (default: 0.1 kappa^2 of each curve, sigma/kappa^2 = 0.1)")
    p.add_argument("--boundary", default="auto", choices=("auto", "riccati", "fixed", "periodic"),
                   help="ghost segments at the ends (explorer.theory.flow); auto: riccati, or fixed for a "
                        "curve whose (54) continuation leaves q > 0 during the run")
    p.add_argument("--power", action="store_true", help="evolve the power curves q_n^a (stationary for dqAC)")
    p.add_argument("--every", type=int, default=1, metavar="E", help="write every E-th frame (default 1)")
    p.add_argument("-o", "--output", "--out", dest="out", required=True, metavar="DIR",
                   help="output folder (created; its parent must exist)")
    p.add_argument("--png", action="store_true", help="also write frame_MMMM.png (offscreen GL)")
    p.add_argument("--size", default="1200x800", metavar="WxH", help="PNG size (default 1200x800)")
    p.add_argument("--choose", default="energy", choices=("energy", "limit"))
    p.add_argument("--backend", default="numpy")
    add_limit_arguments(p)
    add_output_arguments(p)


def initial_curves(scene, args):
    from ...pipeline.solve import solve_problems
    out, skipped = [], []
    for i, fam in enumerate(solve_problems(scene.problems, backend=args.backend, criterion=args.choose,
                                           limits=limits_from_args(args))):
        name = fam.problem.name or f"problem {i + 1}"
        if fam.chosen is None:
            skipped.append(f"{name}: no chosen dLAC")
        elif fam.shape != "C":
            skipped.append(f"{name}: S-shaped (the turning angle changes sign)")
        else:
            out.append((name, fam.chosen.vertices, fam.problem.a))
    for c in scene.curves:
        if c.kind == "dqac":
            lo, hi = c.theta_range()
            out.append((c.name, c.points(), c.alpha - 1.0))
        else:
            skipped.append(f"{c.name}: a smooth curve")
    return out, skipped


def frame_pngs(results, args) -> dict[int, bytes]:
    """PNG bytes per written frame: every curve at step m, one world box for all frames."""
    from ...figure.curveplot import bounds, curves_canvas, render_png
    from ...io.export import Item
    size = parse_size(args.size)
    steps = list(range(0, args.steps + 1, args.every))
    box = bounds([v for _, r in results for v in (r.vertices[m] for m in steps)])
    canvases = [curves_canvas([Item("dqac", n, None, None, "ok", r.vertices[m]) for n, r in results],
                              f"discrete Burgers flow (39)-(42), step {m}", size, box) for m in steps]
    return dict(zip(steps, render_png(canvases)))


FLOW_STEP_BYTES = 8 * 6 + 60          # per vertex and step: the vertices, q and u kept, flow.csv's row
FLOW_STEP_WORK = 30                    # term evaluations per vertex and step of (39)-(42)


def flow_estimate(curves, args):
    """Memory and work of the flow: every step's vertices are kept until the frames are written
    (explorer.pipeline.limits.Estimate)."""
    from ...pipeline.limits import Estimate
    vertices = float(sum(len(V) for _, V, _ in curves))
    steps = float(args.steps) + 1.0
    what = f"{len(curves)} curve(s) of {vertices:.0f} vertices over {args.steps} steps"
    return Estimate(steps * vertices * FLOW_STEP_BYTES, steps * vertices * FLOW_STEP_WORK, what, what)


def run(args):
    with guarded_outputs(args, [], [(args.out, r"frame_\d+\.(json|png)|flow\.csv|summary\.json")]):
        return _checked(args)


def _checked(args):
    if args.steps < 0 or args.every < 1:
        raise InputError("--steps must be >= 0 and --every >= 1")
    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"--output {args.out} exists and is not a folder")
    if out_dir.is_symlink() and not out_dir.exists():
        raise OutputError(f"--output {args.out} is a dangling symbolic link")
    check_target(args.out, folder_ok=True, writable=True)
    limits = limits_from_args(args)                     # bad --max-memory / --max-work: before anything
    scene = load_scene(args)
    curves, skipped = initial_curves(scene, args)
    if not curves:
        more = f"; and {len(skipped) - 3} more" if len(skipped) > 3 else ""
        raise InputError(f"{args.scene}: no curve of constant turning angle to evolve ({'; '.join(skipped[:3])}{more})")
    flow_estimate(curves, args).check(limits)
    frames = len(range(0, args.steps + 1, args.every))
    bar = Progress(len(curves) * args.steps + frames, label="flow", unit="steps")   # a terminal only
    try:
        return _run(args, scene, curves, skipped, out_dir, bar)
    finally:
        bar.close()


def _run(args, scene, curves, skipped, out_dir, bar):
    from ...theory.flow import evolve, power_curve
    results = []
    for c, (name, V, a) in enumerate(curves):        # everything is computed before any write
        V0 = power_curve(V, a) if args.power else V
        from ...theory.flow import constant_turning
        try:
            kappa = constant_turning(V0)
            sigma = args.sigma if args.sigma is not None else 0.1 * kappa ** 2
            a_flow = 1.0 if args.power else a
            tick = (lambda m, base=c * args.steps: bar.update(base + m))  # noqa: E731
            if args.boundary == "auto":
                try:
                    r = evolve(V0, args.steps, sigma, "riccati", a_flow, progress=tick)
                except DLACError as e:
                    if "ghost" not in str(e):
                        raise
                    r = evolve(V0, args.steps, sigma, "fixed", a_flow, progress=tick)
            else:
                r = evolve(V0, args.steps, sigma, args.boundary, a_flow, progress=tick)
            results.append((name, r))
        except DLACError as e:
            raise type(e)(f"{name}: {e}") from None
    pngs = frame_pngs(results, args) if args.png else {}
    try:
        out_dir.mkdir(exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot create {args.out}: {e.strerror or e}") from None
    for m, data in pngs.items():
        write_bytes_atomic(out_dir / f"frame_{m:04d}.png", data)
    rows = ["curve,name,step,t,k,x,y"]
    for j, m in enumerate(range(0, args.steps + 1, args.every)):
        frame = {"step": m, "curves": []}
        for c, (name, r) in enumerate(results):
            V = r.vertices[m]
            frame["curves"].append({"name": name, "t": m * r.sigma, "kappa": r.kappa,
                                    "vertices": V.tolist(), "q": r.q[m].tolist(), "u": r.u[m].tolist()})
            rows += [f'{c},"{name}",{m},{m * r.sigma:.12g},{k},{x:.12g},{y:.12g}' for k, (x, y) in enumerate(V)]
        write_bytes_atomic(out_dir / f"frame_{m:04d}.json", json.dumps(frame).encode())
        bar.update(len(curves) * args.steps + j + 1)
    write_bytes_atomic(out_dir / "flow.csv", ("\n".join(rows) + "\n").encode())
    summary = {"scene": scene.path, "steps": args.steps, "power": args.power,
               "skipped": skipped,
               "curves": [{"name": n, "boundary": r.boundary, "kappa": r.kappa, "sigma": r.sigma,
                           "u_drift": r.u_drift,
                           "turning_error": r.turning_error, "residual_42": r.residual_42,
                           "stationary": r.u_drift < 1e-9} for n, r in results]}
    write_bytes_atomic(out_dir / "summary.json", (json.dumps(summary, indent=1) + "\n").encode())
    for n, r in results:
        print(f"{n}: boundary {r.boundary}, kappa = {r.kappa:.6g}, u drift {r.u_drift:.3g}, turning error {r.turning_error:.3g}, "
              f"(42) residual {r.residual_42:.3g}")
    for s in skipped:
        print(f"dlac: note: skipped {s}", file=sys.stderr)
    return 0
