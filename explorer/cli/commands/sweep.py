"""Sweep every G1 problem of a scene on a kernel backend and write the families as Parquet.

The scene's [sweep] spans theta0 x theta1 x alpha x N; every problem is solved on the backend
(chunked: memory stays bounded), the minimum-energy dLAC of each problem is marked `chosen`.
PATH gets the family table; with --candidates the raw grid of the scene's [candidates] (or the
default delta grid) goes to PATH minus .parquet plus .candidates.parquet.  Both files are
written atomically and carry provenance metadata (explorer/io/parquet.py).

With --distributed, PATH is a folder: the problems are cut into chunks, each a Dask task on a
`--scheduler` (tcp://HOST:8786) or on a LocalCluster of `--workers` processes, each written as
PATH/family/part-NNNNNN.parquet (and PATH/candidates/...), a partitioned dataset; finished chunks
go to PATH/manifest.json and rerunning the command resumes (explorer/io/distributed.py).
--plan prints the chunk count, candidate count and memory estimate without running.
"""
from __future__ import annotations

import sys
import time

from ...model.errors import DLACError


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene file (see explorer/io/scene.py), or a built-in scene by name")
    p.add_argument("-o", "--output", "--out", dest="out", required=True, metavar="PATH",
                   help="Parquet file for the family table (--distributed: a folder)")
    p.add_argument("--backend", default="auto", help="kernel backend (see `dlac backends`; default auto)")
    p.add_argument("--candidates", action="store_true", help="also write the raw candidate grid")
    p.add_argument("--float32", action="store_true", help="compute in float32 (see kernels.FLOAT32_TOLERANCE)")
    p.add_argument("--all-n", action="store_true", help="S-shaped: also solve n outside Lemma 7.1, flagged")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.add_argument("--distributed", action="store_true", help="run as Dask tasks; -o/--output is a folder")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786", help="Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=2, metavar="K", help="LocalCluster worker processes (default 2)")
    p.add_argument("--chunk-segments", type=float, default=2e7, metavar="S",
                   help="candidate-segments per distributed chunk (default 2e7)")
    p.add_argument("--plan", action="store_true", help="print the chunk plan and exit")
    p.add_argument("--timeout", type=float, default=10.0, metavar="SECONDS",
                   help="how long to wait for --scheduler (default 10)")


def run(args):
    from kernels import BackendError, get_backend

    from ...io.parquet import candidates_path, check_writable, sweep_scene
    from ...io.progress import Progress
    from ...io.scene import load_scene

    scene = load_scene(args.scene)
    if args.distributed or args.plan:
        return run_distributed(args, scene)
    check_writable(args.out)
    if args.candidates:
        check_writable(candidates_path(args.out))
    try:
        backend = get_backend(args.backend, float32=args.float32)
    except BackendError as e:
        raise DLACError(str(e)) from None
    if args.backend.strip() == "auto" and not args.quiet:
        print(f"dlac: backend auto -> {backend.name} ({backend.device_name})", file=sys.stderr)
    bars = []

    def progress(done, total):
        if not bars:
            bars.append(Progress(total, enabled=not args.quiet))
        bars[0].update(done)

    try:
        summary = sweep_scene(scene, args.out, backend, candidates=args.candidates, all_n=args.all_n,
                              progress=progress)
    finally:
        for bar in bars:
            bar.close()
    if not args.quiet:
        extra = f", {summary['candidate_rows']} candidate rows -> {summary['candidates']}" if summary["candidates"] else ""
        print(f"wrote {summary['family']}: {summary['rows']} rows ({summary['ok']} ok), {summary['problems']} problems, "
              f"{summary['chosen']} with a chosen dLAC{extra}; {backend.name} ({backend.device_name}), "
              f"{backend.float_type}, {summary['total_s']:.2f} s")
    return 0


def run_distributed(args, scene):
    from ...io.distributed import make_plan, require_dask, sweep_distributed
    if args.distributed:
        require_dask()                                # the [dask] extra, named with its pip command
    if args.scheduler and not args.distributed:
        raise DLACError("--scheduler needs --distributed")
    if args.workers < 1:
        raise DLACError(f"--workers must be >= 1, got {args.workers}")
    if not args.chunk_segments >= 1:
        raise DLACError(f"--chunk-segments must be >= 1, got {args.chunk_segments:g}")
    grid = len(scene.candidates["delta"]) if args.candidates else 0
    plan = make_plan(scene.problems, args.chunk_segments, grid)
    if args.plan:
        print(f"{args.scene}: {plan.describe()}")
        return 0
    options = {"all_n": args.all_n, "float32": args.float32,
               "candidates": scene.candidates if args.candidates else None}
    t0 = time.monotonic()
    res = sweep_distributed(scene.problems, args.out, scene_sha256=scene.sha256, backend=args.backend,
                            scheduler=args.scheduler, workers=args.workers,
                            target_segments=args.chunk_segments, options=options,
                            meta={"dlac.scene": str(args.scene)}, progress=not args.quiet,
                            timeout=args.timeout)
    if not args.quiet:
        print(f"wrote {args.out}: {res['rows']} family rows in {res['chunks']} chunks "
              f"({res['skipped']} resumed), {time.monotonic() - t0:.2f} s")
    return 0
