"""Sweep every G1 problem of a scene on a kernel backend and write the families as Parquet.

The scene's [sweep] spans theta0 x theta1 x alpha x N; every problem is solved on the backend
(chunked: memory stays bounded), the minimum-energy dLAC of each problem is marked `chosen`.
PATH gets the family table; with --candidates the raw grid of the scene's [candidates] (or the
default delta grid) goes to PATH minus .parquet plus .candidates.parquet.  Both files are
written atomically and carry provenance metadata (explorer/io/parquet.py).  The format follows
PATH's suffix: .parquet (or none) Parquet, .csv CSV (the same columns, no metadata; the
candidates in .candidates.csv); any other suffix is an error.

With --distributed, PATH is a folder: the problems are cut into chunks, each a Dask task on a
`--scheduler` (tcp://HOST:8786) or on a LocalCluster of `--workers` processes, each written as
PATH/family/part-NNNNNN.parquet (and PATH/candidates/...), a partitioned dataset; finished chunks
go to PATH/manifest.json and rerunning the command resumes (explorer/io/distributed.py).
--plan prints the chunk count, candidate count and memory estimate without running.

In one process, --resume makes the sweep resumable: each chunk is first a part file in the
hidden folder .PATH.parts beside PATH (durable before the folder's manifest names it); a killed
run rerun with --resume continues from its finished chunks, and PATH is assembled at the end.
The memory and work of a sweep are estimated before it starts (--max-memory, --max-work).
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace

from ...io.atomic import check_target
from ...io.progress import Progress
from ...model.errors import InputError, OutputError
from ..options import (add_limit_arguments, add_output_arguments, guarded_outputs, limits_from_args, load_scene,
                       output_format)


def add_arguments(p):
    p.add_argument("scene", metavar="SCENE", help="TOML scene file (see explorer/io/scene.py), or a built-in scene by name")
    p.add_argument("-o", "--output", "--out", dest="out", required=True, metavar="PATH",
                   help="the family table: .parquet or .csv, by the suffix (--distributed: a folder)")
    p.add_argument("--backend", default="auto", help="kernel backend (see `dlac backends`; default auto)")
    p.add_argument("--candidates", action="store_true", help="also write the raw candidate grid")
    p.add_argument("--float32", action="store_true", help="compute in float32 (see kernels.FLOAT32_TOLERANCE)")
    p.add_argument("--all-n", action="store_true", help="S-shaped: also solve n outside Lemma 7.1, flagged")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.add_argument("--distributed", action="store_true", help="run as Dask tasks; -o/--output is a folder")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786", help="Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=int, default=2, metavar="K", help="LocalCluster worker processes (default 2)")
    p.add_argument("--chunk-segments", type=float, default=None, metavar="S",
                   help="candidate-segments per chunk (default: 2e7 distributed; in one process the backend's, "
                        "at most 2^25): smaller chunks resume with less lost work")
    p.add_argument("--plan", action="store_true", help="print the chunk plan and exit")
    p.add_argument("--timeout", type=float, default=10.0, metavar="SECONDS",
                   help="how long to wait for --scheduler (default 10)")
    p.add_argument("--resume", action="store_true",
                   help="one process: keep finished chunks on disk and continue a killed sweep from them")
    p.add_argument("--two-sided", choices=("never", "auto", "always"), default="never",
                   help="the two-sided S-dLAC rows (docs/two_sided_s.md, beyond the paper): never (default: the "
                        "paper's rows), auto (where it is the least energy member, also in the paper's band without "
                        "members; the API's choice), always (every S problem's); solved on the host, about 2 ms a "
                        "problem")
    add_limit_arguments(p)
    add_output_arguments(p)


def run(args):
    with guarded_outputs(args, sweep_outputs(args), sweep_folders(args)):
        return _run(args)


def _run(args):
    from kernels import get_backend

    from dataclasses import replace       # (dataclasses imports inspect: not at `dlac --help`)

    from ...io.parquet import candidates_path, check_writable, sweep_scene

    limits = limits_from_args(args)
    check_distributed_args(args)
    if args.chunk_segments is not None:
        limits = replace(limits, chunk_segments=int(args.chunk_segments))
    if args.two_sided != "never" and args.distributed:
        raise InputError("--two-sided is for a sweep in one process (a --distributed sweep has the paper's rows)")
    if args.resume and (args.distributed or args.plan):
        raise InputError("--resume is for a sweep in one process (a --distributed sweep always resumes)")
    if not (args.distributed or args.plan):
        output_format(args.out, {".parquet": "parquet", ".csv": "csv"}, default="parquet")   # before any work
    scene = load_scene(args)
    if args.distributed or args.plan:
        return run_distributed(args, scene, limits)
    check_writable(args.out)
    if args.candidates:
        check_writable(candidates_path(args.out))
    backend = get_backend(args.backend, float32=args.float32)
    if args.backend.strip() == "auto" and not args.quiet:
        print(f"dlac: backend auto -> {backend.name} ({backend.device_name})", file=sys.stderr)
    bars = []

    def progress(done, total):
        if not bars:
            bars.append(Progress(total, enabled=not args.quiet))
        bars[0].update(done)

    try:
        summary = sweep_scene(scene, args.out, backend, candidates=args.candidates, all_n=args.all_n,
                              progress=progress, limits=limits, resume=args.resume, two_sided=args.two_sided)
    finally:
        for bar in bars:
            bar.close()
    if summary.get("discarded") and not args.quiet:
        print(f"dlac: note: removed the parts of an interrupted --resume sweep ({summary['discarded']})",
              file=sys.stderr)
    if not args.quiet:
        extra = f", {summary['candidate_rows']} candidate rows -> {summary['candidates']}" if summary["candidates"] else ""
        extra += f", {summary['resumed']} of {summary['chunks']} chunks resumed" if summary.get("resumed") else ""
        print(f"wrote {summary['family']}: {summary['rows']} rows ({summary['ok']} ok), {summary['problems']} problems, "
              f"{summary['chosen']} with a chosen dLAC{extra}; {backend.name} ({backend.device_name}), "
              f"{backend.float_type}, {summary['total_s']:.2f} s")
    return 0


def sweep_outputs(args) -> list:
    """The files a sweep in one process writes (--plan and --distributed: none but the folder)."""
    from ...io.parquet import candidates_path
    if args.plan or args.distributed:
        return []
    return [args.out] + ([str(candidates_path(args.out))] if args.candidates else [])


def sweep_folders(args) -> list:
    return [(args.out, r"manifest\.json|part-\d+\.parquet")] if args.distributed and not args.plan else []


def check_distributed_args(args) -> None:
    """The flags of --distributed / --plan, checked before the scene is read or anything made."""
    if args.distributed:
        from ...io.distributed import require_dask
        require_dask()                                # the [dask] extra, named with its pip command
    if args.scheduler and not args.distributed:
        raise InputError("--scheduler needs --distributed")
    if args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    if args.chunk_segments is not None and not (math.isfinite(args.chunk_segments) and args.chunk_segments >= 1):
        raise InputError(f"--chunk-segments must be a finite number >= 1, got {args.chunk_segments:g}")
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise InputError(f"--timeout must be a finite number of seconds > 0, got {args.timeout:g}")
    if args.distributed:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise OutputError(f"--output {args.out} exists and is not a folder")
        check_target(args.out, folder_ok=True)


def run_distributed(args, scene, limits):

    from kernels import auto_choice

    from ...io.distributed import make_plan, sweep_distributed
    from ...pipeline.limits import estimate_chunks, format_bytes, process_bytes
    grid = len(scene.candidates["delta"]) if args.candidates else 0
    segments = 2e7 if args.chunk_segments is None else args.chunk_segments
    plan = make_plan(scene.problems, segments, grid)
    # what one worker holds: a chunk of the plan on the backend named (auto: as it resolves here)
    name = auto_choice(args.float32) if args.backend.strip() == "auto" else args.backend.strip()
    if name == "numpy":                 # its kernel calls' sizes (the device backends': KernelBackend's)
        from kernels import NumpyBackend as kind
    else:
        from kernels.host import KernelBackend as kind
    worker = SimpleNamespace(name=name, slice_candidates=kind.slice_candidates, slice_segments=kind.slice_segments)
    est = estimate_chunks(scene.problems, scene.problems.frames(), worker, [range(c.start, c.stop) for c in plan.chunks],
                          all_n=args.all_n, grid_size=grid, limits=limits)
    est.check(limits)
    if args.plan:
        base = process_bytes(worker.name)
        print(f"{args.scene}: {plan.describe()}; estimated peak {format_bytes(est.memory + base)} a worker on "
              f"{worker.name} ({format_bytes(est.memory)} for its chunks, {format_bytes(base)} this process "
              f"holds now), {est.work:.3g} term evaluations in all")
        return 0
    options = {"all_n": args.all_n, "float32": args.float32,
               "candidates": scene.candidates if args.candidates else None}
    t0 = time.monotonic()
    res = sweep_distributed(scene.problems, args.out, scene_sha256=scene.sha256, backend=args.backend,
                            scheduler=args.scheduler, workers=args.workers,
                            target_segments=segments, options=options,
                            meta={"dlac.scene": str(args.scene)}, progress=not args.quiet,
                            timeout=args.timeout)
    if not args.quiet:
        print(f"wrote {args.out}: {res['rows']} family rows in {res['chunks']} chunks "
              f"({res['skipped']} resumed), {time.monotonic() - t0:.2f} s")
    return 0
