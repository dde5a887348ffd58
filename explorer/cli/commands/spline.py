"""Solve the [[spline]] entries of a scene: dLAC splines through rows of points.

Each span between consecutive points is a G1 problem solved by the C- or S-shaped dLAC of
minimum fairing energy; the tangents at the points are found by a batched coarse-to-fine
search minimising the spans' excess energies plus w x the squared curvature jumps at the
joints (docs/spline.md), then a G2 polish; --ends sets the end conditions (free, clamped,
natural, or start,end).  Prints a table per spline (or --json: one object per spline);
-o/--output writes by the file's suffix: .parquet one row per span, .json or .csv the splines
as JSON or CSV polylines (as --export does); any other suffix is an error; --render draws the
splines and their curvature to PNG.  --baseline also reports the spline with the
standard (Bessel) tangents.
"""
from __future__ import annotations

import json
import math
import sys

from ...io.atomic import atomic_path, check_target, write_bytes_atomic
from ...io.progress import Progress
from ...model.errors import InputError
from ..options import add_limit_arguments, add_output_arguments, guarded_outputs, load_scene
from ..render_flags import parse_size


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene with [[spline]] tables (see docs/spline.md)")
    p.add_argument("--json", action="store_true", help="print JSON (one object per spline) instead of tables")
    p.add_argument("-o", "--output", "--out", dest="out", metavar="OUT.parquet|OUT.json|OUT.csv",
                   help="write (atomically) by the suffix: .parquet one row per span, .json / .csv the splines")
    p.add_argument("--export", metavar="OUT.json|OUT.csv", help="write the splines as JSON or CSV polylines")
    p.add_argument("--render", metavar="OUT.png", help="draw the splines and their curvature (offscreen GL)")
    p.add_argument("--size", default="1600x1000", metavar="WxH", help="--render image size (default 1600x1000)")
    p.add_argument("--backend", default="auto", help="kernel backend (see `dlac backends`; default auto: for the "
                   "search's small batches the host's OpenCL CPU device first)")
    p.add_argument("--M", type=int, default=None, metavar="M", help="DP candidates per point of the first level (64)")
    p.add_argument("--samples", type=int, default=None, metavar="S",
                   help="solved candidates per point and level (7); 0: every DP candidate solved")
    p.add_argument("--tol", type=float, default=None, metavar="RAD", help="angle tolerance in radians (1e-6)")
    p.add_argument("--search", choices=("auto", "direct", "grid", "fast", "newton"), default=None,
                   help="auto (default): direct, and where the data inflect also grid + G2 (first), the G2 state "
                        "of least energy taken; direct: the G2 state solved directly from the cubic's / circle's "
                        "tangents, else grid + G2; "
                        "grid: coarse-to-fine levels with a DP; fast: a coarse DP, refining DP rounds and Newton; "
                        "newton: Newton on the tangents")
    p.add_argument("--ends", default=None, metavar="COND[,COND]",
                   help="end conditions: free (least energy), clamped (the scene's start_tangent / end_tangent), "
                        "natural (zero end curvature, alpha < 0); one for both ends or start,end "
                        "(default: the scene's 'ends', else free)")
    p.add_argument("--no-g2", dest="g2", action="store_false",
                   help="skip the G2 polish (Newton on the joints' curvature jumps) after the search")
    p.add_argument("--baseline", action="store_true", help="also solve each spline at its Bessel tangents")
    add_limit_arguments(p, solve=False)
    add_output_arguments(p)


def _options(args):
    from ...splines import SearchOptions
    kw = {}
    if args.M is not None:
        kw["M"] = args.M
    if args.samples is not None:
        if args.samples < 0:
            raise InputError(f"--samples must be >= 0, got {args.samples}")
        kw["samples"] = None if args.samples == 0 else args.samples
    if args.tol is not None:
        kw["tol"] = args.tol
    if args.search is not None:
        kw["search"] = args.search
    kw["g2"] = args.g2
    return SearchOptions(**kw).check()


def _ends(text):
    """--ends: "natural" or "natural,clamped" -> the value SplineSpec.with_ends takes (None: the scene's)."""
    if text is None:
        return None
    parts = [t.strip() for t in text.split(",")]
    return parts[0] if len(parts) == 1 else parts


def _check_out(path: str, suffixes: tuple, flag: str) -> None:
    if not path.lower().endswith(suffixes):
        raise InputError(f"{flag} {path!r} must end with {' or '.join(suffixes)}")
    check_target(path)


def format_table(r, baseline=None) -> str:
    spec = r.spec
    lines = [f"{spec.label()}: {len(spec.points)} points, {spec.span_count} spans"
             f"{' (closed)' if spec.closed else ''}, alpha = {spec.alpha:.6g}, w = {spec.weight:g}"]
    lines.append(f"  {'pt':>3} {'x':>10} {'y':>10} {'tangent(deg)':>13}  {'fixed':5}")
    for i, (P, t) in enumerate(zip(spec.points, r.tangents)):
        lines.append(f"  {i:>3} {P[0]:>10.5g} {P[1]:>10.5g} {math.degrees(t):>13.6f}  {'yes' if i in spec.fixed else ''}")
    lines.append(f"  {'span':>4} {'pts':>7} {'shape':>5} {'N':>4} {'n':>4} {'excess':>12} {'k start':>11} "
                 f"{'k end':>11}")
    for sp in r.spans:
        shape = "S2" if sp.two_sided else sp.shape          # S2: the two-sided S-dLAC (97)-(112)
        lines.append(f"  {sp.index:>4} {f'{sp.start}-{sp.end}':>7} {shape:>5} {sp.N:>4} "
                     f"{sp.n if sp.n is not None else '':>4} {sp.excess:>12.6g} {sp.curvature_start:>11.5g} "
                     f"{sp.curvature_end:>11.5g}")
    jumps = ", ".join(f"{int(j)}: {v:.3g}" for j, v in zip(r.joints, r.joint_curvature_jumps))
    lines.append(f"  joint curvature jumps (1/length): {jumps or 'none'}")
    if any(sp.two_sided for sp in r.spans):
        lines.append("  S2: a two-sided S-dLAC (each side its own kappa and delta, docs/two_sided_s.md), "
                     "taken by the G2 polish")
    lines.append(f"  energy {r.energy:.8g} = fairing {r.fairing:.8g} + joints {r.joint_term:.8g} "
                 f"(L = {r.scale:.5g}); max |jump| / mean |k| = {r.max_relative_jump():.3g}")
    if not spec.closed:
        lines.append(f"  ends: start {spec.ends[0]}, end {spec.ends[1]}")
    lines.append(f"  {r.problems_solved} G1 problems solved in {len(r.levels)} levels on {r.backend}: "
                 f"{r.stop_reason or ('converged' if r.converged else 'not converged')}")
    if baseline is not None:
        lines.append(f"  Bessel tangents: energy {baseline.energy:.8g} = fairing {baseline.fairing:.8g} + joints "
                     f"{baseline.joint_term:.8g}; max |jump| / mean |k| = {baseline.max_relative_jump():.3g}")
    return "\n".join(lines)


def run(args):
    with guarded_outputs(args, [args.out, args.export, args.render], ()):
        return _run(args)


def _run(args):
    from kernels import get_backend

    from ... import splines
    from ...splines.table import spans_table, to_csv, to_json

    spans_out = None
    if args.out:
        _check_out(args.out, (".parquet", ".json", ".csv"), "-o/--output")
        if args.out.lower().endswith(".parquet"):
            spans_out = args.out
        elif args.export:
            raise InputError(f"-o/--output {args.out} and --export {args.export}: give one of them for JSON / CSV")
        else:
            args.export = args.out
    if args.export:
        _check_out(args.export, (".json", ".csv"), "--export")
    if args.render:
        _check_out(args.render, (".png",), "--render")
        parse_size(args.size)
    opts = _options(args)
    ends = _ends(args.ends)
    if ends is not None:
        from ...model.splinespec import end_conditions
        end_conditions(ends, "--ends: ")
    scene = load_scene(args)
    if not scene.splines:
        raise InputError(f"{args.scene}: the scene holds no [[spline]] table")
    backend = get_backend(args.backend, batches="small")      # auto: the host's OpenCL CPU device first
    if args.backend.strip() == "auto" and not args.json:
        print(f"dlac: backend auto -> {backend.name} ({backend.device_name})", file=sys.stderr)
    results, baselines = [], []
    bar = Progress(len(scene.splines), label="spline", unit="splines")   # a terminal only, after a second
    try:
        for spec in scene.splines:
            if ends is not None:
                spec = spec.with_ends(ends, f"--ends {args.ends}: {spec.label()}")
            results.append(splines.solve(spec, backend, opts))
            if args.baseline:
                baselines.append(splines.evaluate(spec, splines.bessel_tangents(spec.points, spec.closed), backend))
            bar.update(len(results))
    finally:
        bar.close()
    if args.json:
        out = []
        for i, r in enumerate(results):
            d = r.to_dict()
            if args.baseline:
                b = baselines[i]
                d["baseline"] = {"tangents": [float(t) for t in b.tangents], "energy": b.energy,
                                 "joint_curvature_jumps": [float(v) for v in b.joint_curvature_jumps]}
            out.append(d)
        from ...model.numbers import json_safe
        json.dump(json_safe(out), sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print("\n\n".join(format_table(r, baselines[i] if args.baseline else None) for i, r in enumerate(results)))
    if spans_out:
        import pyarrow.parquet as pq

        from ...pipeline.sweep import sweep_metadata
        table = spans_table(results)
        meta = sweep_metadata(backend, table="splines", scene_path=str(args.scene), scene_sha256=scene.sha256,
                              problems=sum(r.problems_solved for r in results))
        with atomic_path(spans_out, ".parquet.tmp") as tmp:
            pq.write_table(table.replace_schema_metadata(meta), tmp)
    if args.export:
        text = to_json(results) if args.export.lower().endswith(".json") else to_csv(results)
        write_bytes_atomic(args.export, text.encode())
    if args.render:
        from ...figure.splineplot import render_png
        write_bytes_atomic(args.render, render_png(results, scene.title, parse_size(args.size)))
    return 0
