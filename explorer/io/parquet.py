"""Sweep output: Parquet files written atomically, with provenance in the file metadata.

    PATH                              the family table (explorer.pipeline.sweep.FAMILY_SCHEMA)
    PATH minus .parquet + .candidates.parquet   the raw grid (CANDIDATE_SCHEMA), on request

Both are plain Parquet files, one row group per chunk.  Key-value metadata of each file (and of
the Arrow schema read back): dlac.table, dlac.version, dlac.backend, dlac.device, dlac.float,
dlac.scene, dlac.scene_sha256, dlac.created (UTC, ISO 8601), dlac.problems, dlac.all_n,
dlac.command (the command line, where the CLI wrote it), dlac.git_commit (of the checkout the
package runs from, "+dirty" with local changes; empty for an installed package), dlac.driver (the
framework's and the device driver's versions), dlac.libraries (JSON: numpy, pyarrow, warp-lang,
pyopencl versions).
"""
from __future__ import annotations

import contextlib
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from kernels.status import STATUS

from .atomic import atomic_path
from .scene import Scene, load_scene
from ..model.errors import DLACError
from ..pipeline.sweep import CANDIDATE_SCHEMA, FAMILY_SCHEMA, Limits, sweep, sweep_metadata

META_KEYS = ("dlac.table", "dlac.version", "dlac.backend", "dlac.device", "dlac.float", "dlac.scene",
             "dlac.scene_sha256", "dlac.created", "dlac.problems", "dlac.all_n", "dlac.command",
             "dlac.git_commit", "dlac.driver", "dlac.libraries")


def candidates_path(path) -> Path:
    """out.parquet -> out.candidates.parquet (any other name gets .candidates.parquet appended)."""
    p = Path(path)
    stem = p.name[: -len(".parquet")] if p.name.endswith(".parquet") else p.name
    return p.with_name(stem + ".candidates.parquet")


def read_metadata(path) -> dict[str, str]:
    md = pq.read_schema(path).metadata or {}
    return {k.decode(): v.decode() for k, v in md.items() if k.decode().startswith("dlac.")}


def check_writable(path) -> None:
    """Fail early, in one line, for an output that cannot be written."""
    p = Path(path)
    if p.is_dir():
        raise DLACError(f"cannot write {path}: it is a folder")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise DLACError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise DLACError(f"cannot write {path}: folder {folder} is not writable")


def write_sweep(problems, backend, out, *, candidates: dict | None = None, all_n: bool = False,
                scene_path: str = "", scene_sha256: str = "", limits: Limits = Limits(),
                progress=None) -> dict:
    """Run the sweep and write PATH (and the candidates file); nothing is left on failure.
    Each chunk's row group is written by a second thread while the next chunk is solved (at
    most one chunk waits: memory stays bounded).  Returns a summary: rows, ok rows, chosen,
    chunks, paths."""
    check_writable(out)
    cpath = candidates_path(out) if candidates else None
    if cpath:
        check_writable(cpath)
    meta = dict(scene_path=scene_path, scene_sha256=scene_sha256, problems=len(problems), all_n=all_n)
    fam_schema = FAMILY_SCHEMA.with_metadata(sweep_metadata(backend, table="family", **meta))
    cand_schema = CANDIDATE_SCHEMA.with_metadata(sweep_metadata(backend, table="candidates", **meta))
    summary = {"rows": 0, "ok": 0, "chosen": 0, "chunks": 0, "candidate_rows": 0,
               "family": str(out), "candidates": str(cpath) if cpath else None}

    def write(fw, cw, fam, cand):
        fw.write_table(fam.replace_schema_metadata(fam_schema.metadata))
        if cw is not None:
            cw.write_table(cand.replace_schema_metadata(cand_schema.metadata))

    with contextlib.ExitStack() as stack:
        ftmp = stack.enter_context(atomic_path(out, ".parquet.tmp"))
        ctmp = stack.enter_context(atomic_path(cpath, ".parquet.tmp")) if cpath else None
        fw = stack.enter_context(pq.ParquetWriter(ftmp, fam_schema))
        cw = stack.enter_context(pq.ParquetWriter(ctmp, cand_schema)) if ctmp else None
        pool = stack.enter_context(ThreadPoolExecutor(1))        # shut down before the writers close
        pending = None
        for fam, cand, _ in sweep(problems, backend, all_n=all_n, candidates=candidates, limits=limits,
                                  progress=progress):
            if pending is not None:
                pending.result()
            pending = pool.submit(write, fw, cw, fam, cand)
            summary["rows"] += fam.num_rows
            summary["ok"] += _count_ok(fam)
            summary["chosen"] += int(pc.sum(fam.column("chosen")).as_py() or 0)
            summary["chunks"] += 1
            summary["candidate_rows"] += cand.num_rows if cand is not None else 0
        if pending is not None:
            pending.result()
    return summary


def sweep_scene(scene, out, backend, *, candidates: bool = False, all_n: bool = False,
                limits: Limits = Limits(), progress=None, max_problems: int | None = None) -> dict:
    """What `dlac sweep SCENE -o OUT` does: the scene (a path, or a loaded Scene) expanded to
    problem columns, swept on the backend, written to OUT (and the candidates file).  The
    summary of write_sweep, with the seconds of the scene's expansion (scene_s) and in all
    (total_s)."""
    t0 = time.perf_counter()
    if not isinstance(scene, Scene):
        scene = load_scene(scene) if max_problems is None else load_scene(scene, max_problems)
    t1 = time.perf_counter()
    summary = write_sweep(scene.problems, backend, out, candidates=scene.candidates if candidates else None,
                          all_n=all_n, scene_path=scene.path, scene_sha256=scene.sha256, limits=limits,
                          progress=progress)
    summary.update(scene_s=t1 - t0, total_s=time.perf_counter() - t0, problems=len(scene.problems))
    return summary


def _count_ok(table: pa.Table) -> int:
    status = table.column("status").combine_chunks()
    return int(pc.sum(pc.equal(status.indices, STATUS["ok"])).as_py() or 0)
