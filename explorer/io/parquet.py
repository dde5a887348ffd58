"""Sweep output: Parquet files written atomically, with provenance in the file metadata.

    PATH                              the family table (explorer.pipeline.sweep.FAMILY_SCHEMA)
    PATH minus .parquet + .candidates.parquet   the raw grid (CANDIDATE_SCHEMA), on request

Both are plain Parquet files, one row group per chunk.  A PATH ending in .csv gets the same
tables as CSV (sweep_scene: written as Parquet beside it first, then converted chunk by chunk;
dictionary columns as text; CSV holds no metadata), the candidates in PATH minus .csv plus
.candidates.csv.  Key-value metadata of each file (and of
the Arrow schema read back): dlac.table, dlac.version, dlac.backend, dlac.device, dlac.float,
dlac.scene, dlac.scene_sha256, dlac.created (UTC, ISO 8601), dlac.problems, dlac.all_n,
dlac.command (the command line, where the CLI wrote it), dlac.git_commit (of the checkout the
package runs from, "+dirty" with local changes; an installed package's as setup.py recorded it at
build time, else "dlac-explorer VERSION"), dlac.driver (the
framework's and the device driver's versions), dlac.libraries (JSON: numpy, pyarrow, warp-lang,
pyopencl versions).
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from kernels.status import STATUS

from .atomic import atomic_path, check_target, write_bytes_atomic
from .scene import Scene, load_scene
from ..model.errors import OutputError
from ..model.problems import COLUMNS, as_problems
from ..pipeline import arrow
from ..pipeline.sweep import (CANDIDATE_SCHEMA, FAMILY_SCHEMA, Limits, sweep, sweep_estimate, sweep_metadata,
                              sweep_plan)

META_KEYS = ("dlac.table", "dlac.version", "dlac.backend", "dlac.device", "dlac.float", "dlac.scene",
             "dlac.scene_sha256", "dlac.created", "dlac.problems", "dlac.all_n", "dlac.command",
             "dlac.git_commit", "dlac.driver", "dlac.libraries")


def candidates_path(path) -> Path:
    """out.parquet -> out.candidates.parquet, out.csv -> out.candidates.csv (any other name gets
    .candidates.parquet appended)."""
    p = Path(path)
    for suffix in (".parquet", ".csv"):
        if p.name.endswith(suffix):
            return p.with_name(p.name[: -len(suffix)] + ".candidates" + suffix)
    return p.with_name(p.name + ".candidates.parquet")


def is_csv(path) -> bool:
    return str(path).lower().endswith(".csv")


def parquet_to_csv(src, dst) -> None:
    """A Parquet file as CSV, written atomically, one record batch at a time (bounded memory);
    dictionary columns are written as their text."""
    import pyarrow.csv as pacsv
    f = pq.ParquetFile(src)
    schema = pa.schema([pa.field(fl.name, fl.type.value_type if pa.types.is_dictionary(fl.type) else fl.type)
                        for fl in f.schema_arrow])
    with atomic_path(dst, ".csv.tmp") as tmp, pacsv.CSVWriter(tmp, schema) as w:
        for batch in f.iter_batches():
            w.write_table(pa.Table.from_batches([batch]).cast(schema))


def read_metadata(path) -> dict[str, str]:
    md = pq.read_schema(path).metadata or {}
    return {k.decode(): v.decode() for k, v in md.items() if k.decode().startswith("dlac.")}


def check_writable(path) -> None:
    """Fail early, in one line, for an output that cannot be written."""
    check_target(path, writable=True)


# Dictionary pages only where values repeat (the categorical columns and a problem's own values on
# each of its rows): the roots' floats are all distinct, and dictionary-encoding them first made
# the writer 1.8x slower (0.54 s against 0.30 s for 2.9e5 rows) for a larger file.
DICTIONARY_COLUMNS = ("name", "shape", "status", "reason", "alpha", "N", "x0", "y0", "x1", "y1")


# Min/max statistics where a reader filters on them (the problem's own values, n, status, ...):
# the roots' floats are spread over every row group, and their statistics cost the writer 25 %
# (measured with version 1 data pages, 2.9e5 rows: 90 ms against 120 ms of CPU).
STATISTICS_FLOATS = ("theta0", "theta1")


def writer_options(schema) -> dict:
    """pyarrow.parquet writer options for a sweep table: snappy (the default, read everywhere),
    dictionary encoding for DICTIONARY_COLUMNS, version 1 data pages (the most widely read, and
    the faster to write here), statistics on every column but the roots' floats."""
    stats = [f.name for f in schema if not pa.types.is_floating(f.type) or f.name in DICTIONARY_COLUMNS
             or f.name in STATISTICS_FLOATS]
    return dict(use_dictionary=[c for c in DICTIONARY_COLUMNS if c in schema.names], data_page_version="1.0",
                write_statistics=stats)


def write_sweep(problems, backend, out, *, candidates: dict | None = None, all_n: bool = False,
                scene_path: str = "", scene_sha256: str = "", limits: Limits = Limits(),
                progress=None, resume: bool = False, two_sided: str = "never") -> dict:
    """Run the sweep and write PATH (and the candidates file); nothing is left on failure.
    The sweep's memory and work are checked first (explorer.pipeline.sweep.sweep_estimate).
    Each chunk's row group is written by a second thread while the next chunk is solved (at
    most one chunk waits: memory stays bounded).  resume: each chunk is first written as a part
    file of the folder .PATH.parts beside PATH (durable: fsync, then rename, then the folder's
    manifest.json), so that a killed run continues from its finished chunks when rerun with
    resume; the parts become PATH's row groups at the end and the folder is removed.  Returns
    a summary: rows, ok rows, chosen, chunks, resumed chunks, paths.  two_sided: the two-sided
    S-dLAC rows (explorer.pipeline.sweep.sweep_chunk; "never" by default)."""
    check_writable(out)
    cpath = candidates_path(out) if candidates else None
    if cpath:
        check_writable(cpath)
    chunks = sweep_plan(problems, backend, all_n=all_n, candidates=candidates, limits=limits)
    sweep_estimate(problems, backend, all_n=all_n, candidates=candidates, limits=limits, chunks=chunks).check(limits)
    meta = dict(scene_path=scene_path, scene_sha256=scene_sha256, problems=len(problems), all_n=all_n)
    fam_schema = FAMILY_SCHEMA.with_metadata(sweep_metadata(backend, table="family", **meta))
    cand_schema = CANDIDATE_SCHEMA.with_metadata(sweep_metadata(backend, table="candidates", **meta))
    summary = {"rows": 0, "ok": 0, "chosen": 0, "chunks": 0, "resumed": 0, "candidate_rows": 0,
               "family": str(out), "candidates": str(cpath) if cpath else None}
    stage = staging_folder(out)
    if resume:
        return _write_resumable(problems, backend, out, cpath, chunks, candidates, all_n, limits, progress,
                                fam_schema, cand_schema, summary, scene_sha256, two_sided)
    if stage.exists():                               # an interrupted resumable sweep, not resumed
        shutil.rmtree(stage, ignore_errors=True)
        summary["discarded"] = str(stage)

    def write(fw, cw, fam, cand):
        fw.write_table(fam.replace_schema_metadata(fam_schema.metadata))
        if cw is not None:
            cw.write_table(cand.replace_schema_metadata(cand_schema.metadata))

    with contextlib.ExitStack() as stack:
        ftmp = stack.enter_context(atomic_path(out, ".parquet.tmp"))
        ctmp = stack.enter_context(atomic_path(cpath, ".parquet.tmp")) if cpath else None
        fw = stack.enter_context(pq.ParquetWriter(ftmp, fam_schema, **writer_options(fam_schema)))
        cw = stack.enter_context(pq.ParquetWriter(ctmp, cand_schema, **writer_options(cand_schema))) if ctmp else None
        pool = stack.enter_context(ThreadPoolExecutor(1))        # shut down before the writers close
        pending = None
        for fam, cand, _ in sweep(problems, backend, all_n=all_n, candidates=candidates, limits=limits, two_sided=two_sided,
                                  progress=progress, check=False, chunks=chunks):
            if pending is not None:
                pending.result()
            pending = pool.submit(write, fw, cw, fam, cand)
            _count(summary, _part_counts(fam, cand))
        if pending is not None:
            pending.result()
    return summary


STAGE_MANIFEST = "manifest.json"


def staging_folder(out) -> Path:
    """Where a resumable sweep of PATH keeps its parts: .NAME.parts beside it (hidden)."""
    p = Path(out)
    return p.with_name(f".{p.name}.parts")


def _part_counts(fam: pa.Table, cand) -> dict:
    return {"rows": fam.num_rows, "ok": _count_ok(fam), "chosen": _count_true(fam.column("chosen")),
            "candidate_rows": cand.num_rows if cand is not None else 0}


def _count(summary: dict, counts: dict) -> None:
    for k in ("rows", "ok", "chosen", "candidate_rows"):
        summary[k] += counts[k]
    summary["chunks"] += 1


def after_part(written: int) -> None:
    """Testing hook, called after each durable part of a resumable sweep with the count this run
    has written: nothing here; the tests replace it to kill the process between parts."""


def _write_resumable(problems, backend, out, cpath, chunks, candidates, all_n, limits, progress, fam_schema,
                     cand_schema, summary, scene_sha256, two_sided="never"):
    problems = as_problems(problems)
    stage = staging_folder(out)
    digest = hashlib.sha256()                         # the problems themselves, not only their scene's name
    for k in COLUMNS:
        digest.update(np.ascontiguousarray(getattr(problems, k)).tobytes())
    ident = {"scene_sha256": scene_sha256, "problems": len(problems), "problems_sha256": digest.hexdigest(),
             "all_n": bool(all_n), "two_sided": two_sided,
             "backend": backend.name, "float": backend.float_type,
             "candidates": json.dumps({"delta": [float(d) for d in candidates["delta"]], "n": candidates.get("n", "all")})
             if candidates else "",
             "chunks": hashlib.sha256(",".join(str(r.stop) for r in chunks).encode()).hexdigest()[:16]}
    man = None
    if (stage / STAGE_MANIFEST).exists():
        try:
            man = json.loads((stage / STAGE_MANIFEST).read_text())
        except (OSError, ValueError):
            man = None
    if man is None or man.get("sweep") != ident:     # another sweep's parts (or none): start afresh
        shutil.rmtree(stage, ignore_errors=True)
        man = {"sweep": ident, "done": {}}
    try:
        stage.mkdir(exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot write {out}: cannot create {stage}: {e.strerror or e}") from None
    done = {int(k): v for k, v in man["done"].items()
            if (stage / _part(int(k), "family")).exists() and (cpath is None or (stage / _part(int(k), "candidates")).exists())}
    summary["resumed"] = len(done)
    for k in sorted(done):
        _count(summary, done[k])
    index = {(r.start, r.stop): i for i, r in enumerate(chunks)}
    for fam, cand, rg in sweep(problems, backend, all_n=all_n, candidates=candidates, limits=limits, two_sided=two_sided,
                               progress=progress, skip=set(done), check=False, chunks=chunks):
        k = index[(rg.start, rg.stop)]
        for table, name, schema in ((fam, "family", fam_schema), (cand, "candidates", cand_schema)):
            if table is not None:
                with atomic_path(stage / _part(k, name), ".tmp", durable=True) as tmp:
                    pq.write_table(table.replace_schema_metadata(schema.metadata), tmp, **writer_options(schema))
        done[k] = _part_counts(fam, cand)
        _count(summary, done[k])
        man["done"] = {str(i): v for i, v in sorted(done.items())}
        write_bytes_atomic(stage / STAGE_MANIFEST, json.dumps(man, indent=1, sort_keys=True).encode(), durable=True)
        after_part(len(done) - summary["resumed"])
    with contextlib.ExitStack() as stack:              # the parts in order, one row group each
        targets = [(out, "family", fam_schema)] + ([(cpath, "candidates", cand_schema)] if cpath else [])
        for path, name, schema in targets:
            tmp = stack.enter_context(atomic_path(path, ".parquet.tmp"))
            with pq.ParquetWriter(tmp, schema, **writer_options(schema)) as w:
                for k in range(len(chunks)):
                    w.write_table(pq.read_table(stage / _part(k, name)).replace_schema_metadata(schema.metadata))
    shutil.rmtree(stage, ignore_errors=True)
    return summary


def _part(k: int, name: str) -> str:
    return f"{name}-{k:06d}.parquet"


def sweep_scene(scene, out, backend, *, candidates: bool = False, all_n: bool = False,
                limits: Limits = Limits(), progress=None, max_problems: int | None = None,
                resume: bool = False, two_sided: str = "never") -> dict:
    """What `dlac sweep SCENE -o OUT` does: the scene (a path, or a loaded Scene) expanded to
    problem columns, swept on the backend, written to OUT (and the candidates file).  The
    summary of write_sweep, with the seconds of the scene's expansion (scene_s) and in all
    (total_s)."""
    t0 = time.perf_counter()
    if not isinstance(scene, Scene):
        scene = load_scene(scene) if max_problems is None else load_scene(scene, max_problems)
    t1 = time.perf_counter()
    target = Path(out).with_name(f".{Path(out).name}.parquet") if is_csv(out) else out     # CSV: from Parquet
    if is_csv(out):
        check_writable(out)
        if candidates:
            check_writable(candidates_path(out))
    summary = write_sweep(scene.problems, backend, target, candidates=scene.candidates if candidates else None,
                          all_n=all_n, scene_path=scene.path, scene_sha256=scene.sha256, limits=limits,
                          progress=progress, resume=resume, two_sided=two_sided)
    if is_csv(out):
        for key, dst in (("family", out), ("candidates", candidates_path(out) if candidates else None)):
            if dst is not None:
                try:
                    parquet_to_csv(summary[key], dst)
                finally:
                    Path(summary[key]).unlink(missing_ok=True)
                summary[key] = str(dst)
    summary.update(scene_s=t1 - t0, total_s=time.perf_counter() - t0, problems=len(scene.problems))
    return summary


def _count_ok(table: pa.Table) -> int:
    """ok rows, counted on the dictionary indices' buffer (pyarrow.compute with a Python scalar
    and to_numpy import pandas where it is installed: explorer.pipeline.arrow)."""
    return sum(int(np.count_nonzero(arrow.values(c) == STATUS["ok"])) for c in table.column("status").chunks)


def _count_true(column) -> int:
    return sum(int(np.count_nonzero(arrow.values(c))) for c in column.chunks)
