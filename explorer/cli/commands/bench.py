"""Benchmark every kernel backend side by side: throughput, S family solve, C solve, peer.

Runs the same seeded workloads on every available backend in one process (explorer/bench/run.py
describes them): s_evaluate throughput in segment-evaluations/s for N = 39, 300, 3000 and
1e4..1e7 points, S family solve time per problem (N = 39), C solve time per curve (N = 300,
vertices included), and pyclothoids' Clothoid.G1Hermite as a peer row.  Medians of 5 timed
calls after a warm-up; ratios against the numpy float64 reference of the same run.  Sizes
too slow for a backend are skipped (the output says so).
"""
from __future__ import annotations

import json
import sys

from ...model.errors import InputError


def add_arguments(p):
    size = p.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="a small subset (tests, CI)")
    size.add_argument("--gpu", action="store_true",
                      help="GPU-sized workloads (10^6-10^7 points, 10^5-10^6 S problems, 10^4-10^5 C curves; "
                           "the numpy reference at small sizes only)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    p.add_argument("--backends", metavar="B,...", help="comma-separated backend ids (default: all available)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--float32", action="store_true", help="device backends in float32 (numpy stays float64)")
    g.add_argument("--both-floats", action="store_true", help="device backends in float64 and float32")
    p.add_argument("--budget", type=float, metavar="S", help="seconds allowed per measurement (default 10: the S solve of 10^5 problems fits; quick 0.5)")
    p.add_argument("--workloads", metavar="W,...", help="comma-separated subset of throughput, s_solve, s_family, c_solve, end_to_end, memory, spline, viewer, "
                        "design_map (default: all)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def run(args):
    from kernels import available_backends

    from ...bench.run import WORKLOADS, format_text, run_bench
    names = None
    if args.backends is not None:
        names = [b.strip() for b in args.backends.split(",") if b.strip()]
        if not names:
            raise InputError(f"--backends needs at least one backend id, got {args.backends!r}; "
                             f"available: {', '.join(available_backends())}")
        known = available_backends()
        bad = [b for b in names if b not in known]
        if bad:
            raise InputError(f"unknown backend {', '.join(bad)}; available: {', '.join(known)}")
    if args.budget is not None and not (args.budget > 0 and args.budget < float("inf")):
        raise InputError(f"--budget must be a positive finite number of seconds, got {args.budget:g}")
    workloads = WORKLOADS
    if args.workloads:
        workloads = tuple(w.strip() for w in args.workloads.split(",") if w.strip())
        bad = [w for w in workloads if w not in WORKLOADS]
        if bad or not workloads:
            raise InputError(f"unknown workload {', '.join(bad) or repr(args.workloads)}; known: {', '.join(WORKLOADS)}")
    floats = ("float64", "float32") if args.both_floats else (("float32",) if args.float32 else ("float64",))
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    res = run_bench(names, quick=args.quick, floats=floats, budget_s=args.budget, log=log, gpu=args.gpu, workloads=workloads)
    if args.json:
        json.dump(res, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(format_text(res))
    return 0
