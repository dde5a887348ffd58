"""Distributed, resumable sweeps on Dask into a partitioned Parquet dataset.

The problems of a scene are cut into chunks of consecutive problems.  Each chunk is one Dask
task: it runs the sweep kernels on its worker's best backend and writes `family/part-NNNNNN.parquet`
atomically (temp file + rename; files starting with '.' are ignored by pyarrow.dataset and
dask.dataframe).  The driver records finished chunks in `manifest.json` (rewritten atomically).
Rerunning the same command skips finished chunks; a part file whose metadata names this scene,
this plan and this chunk also counts as finished (the driver may have died before noting it).
One file per chunk, written whole or not at all, so no row is lost or doubled.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os
import shutil
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from kernels.extras import missing

from ..model.errors import DLACError, InputError, OutputError
from ..model.problems import as_problems
from ..pipeline.sweep import sweep_tables
from .atomic import atomic_path, check_target, write_bytes_atomic
from .parquet import writer_options
from .progress import Progress

MANIFEST = "manifest.json"
TABLES = ("family", "candidates")


@dataclass(frozen=True)
class Chunk:
    index: int
    start: int            # first problem (global index)
    stop: int             # one past the last


@dataclass(frozen=True)
class Plan:
    chunks: tuple[Chunk, ...]
    problems: int
    candidates: int       # S candidates (problem, n) and C problems
    segments: int         # candidate-segments: terms of (79)/(80) per candidate, summed
                          # (a chunk's memory: explorer.pipeline.limits.estimate_chunks)

    def describe(self) -> str:
        return (f"{len(self.chunks)} chunks, {self.problems} problems, {self.candidates} candidates, "
                f"{self.segments:.3g} candidate-segments")

    @property
    def key(self) -> str:
        return f"{self.problems}:{len(self.chunks)}:" + ",".join(str(c.stop) for c in self.chunks)


def candidates_of(problems, grid_points: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(candidates, candidate-segments) per problem: N - 1 inflection edges of N + 1 terms for
    S-shaped data (and N - 1 edges x grid_points delta values of the raw grid), one candidate
    of N + 1 terms for C-shaped data."""
    problems = as_problems(problems)
    N = problems.N.astype(np.int64)                   # (N - 1)(N + 1) beyond int32 for N near 2^31
    is_s = problems.frames().is_s
    c = np.where(is_s, (N - 1) * (1 + grid_points), 1)
    return c, np.where(is_s, c * (N + 1.0), N + 1.0)      # float64: beyond int64 for N near 2^31


def make_plan(problems, target_segments: float = 2e7, grid_points: int = 0) -> Plan:
    """Chunks of consecutive problems holding about `target_segments` candidate-segments each
    (a chunk ends at the first problem that brings it to the target); grid_points: delta
    values per S candidate of the raw grid (--candidates), 0 without it."""
    cands, segs = candidates_of(problems, grid_points)
    csum = np.cumsum(segs)
    chunks, start = [], 0
    while start < len(segs):
        base = csum[start - 1] if start else 0
        stop = min(int(np.searchsorted(csum, base + target_segments, "left")) + 1, len(segs))
        chunks.append(Chunk(len(chunks), start, stop))
        start = stop
    total = int(csum[-1]) if len(csum) else 0
    return Plan(tuple(chunks), len(segs), int(np.sum(cands)), total)


def _part_name(chunk: Chunk) -> str:
    return f"part-{chunk.index:06d}.parquet"


# Testing hook: None, or a callable(chunk, out_dir) that each task calls first on its worker
# (it travels with the task, pickled); the tests set it to kill a worker or fail a chunk.
CHUNK_FAULT = None


def run_chunk(problems, chunk: Chunk, out_dir: str, backend: str, meta: dict,
              options: dict, fault=None) -> dict:
    """One task: sweep the chunk's problems on this worker's backend, write its part files
    (fault: CHUNK_FAULT of the client, called first)."""
    if fault is not None:
        fault(chunk, out_dir)
    tables = sweep_tables(problems, backend=backend, problem_offset=chunk.start,
                          scene_sha256=meta["dlac.scene_sha256"], **options)
    rows = {}
    for name, table in tables.items():
        if table is None:
            continue
        folder = Path(out_dir) / name
        folder.mkdir(parents=True, exist_ok=True)
        md = dict(table.schema.metadata or {})
        md.update({k.encode(): str(v).encode() for k, v in meta.items()})
        md.update({b"dlac.chunk": str(chunk.index).encode(), b"dlac.rows": str(table.num_rows).encode()})
        with atomic_path(folder / _part_name(chunk), suffix=".tmp", durable=True) as tmp:
            pq.write_table(table.replace_schema_metadata(md), tmp, **writer_options(table.schema))
        rows[name] = table.num_rows
    return {"index": chunk.index, "rows": rows}


def _finished_part(out_dir: Path, chunk: Chunk, meta: dict) -> dict | None:
    """The rows of a chunk whose part file is complete and belongs to this sweep, else None."""
    f = out_dir / "family" / _part_name(chunk)
    if not f.exists():
        return None
    try:
        md = pq.read_schema(f).metadata or {}
    except Exception:  # noqa: BLE001 - an unreadable part is simply redone
        return None
    if md.get(b"dlac.scene_sha256", b"").decode() != meta["dlac.scene_sha256"] or \
       md.get(b"dlac.plan", b"").decode() != meta["dlac.plan"] or \
       md.get(b"dlac.chunk", b"").decode() != str(chunk.index):
        return None
    rows = {"family": int(md[b"dlac.rows"])}
    if meta.get("dlac.tables", "family") != "family":
        c = out_dir / "candidates" / _part_name(chunk)
        if not c.exists():
            return None
        try:
            rows["candidates"] = int((pq.read_schema(c).metadata or {})[b"dlac.rows"])
        except Exception:  # noqa: BLE001
            return None
    return rows


def load_manifest(out_dir: Path, meta: dict) -> dict:
    f = out_dir / MANIFEST
    if not f.exists():
        return {"scene_sha256": meta["dlac.scene_sha256"], "plan": meta["dlac.plan"], "done": {}}
    try:
        man = json.loads(f.read_text())
    except (OSError, ValueError) as e:
        raise OutputError(f"{f}: unreadable manifest ({e}); remove it or use another --output") from None
    if man.get("scene_sha256") != meta["dlac.scene_sha256"] or man.get("plan") != meta["dlac.plan"]:
        raise OutputError(f"{out_dir} holds a sweep of another scene or plan; use another --output")
    return man


def save_manifest(out_dir: Path, man: dict) -> None:
    """The manifest, durable (its parts are: run_chunk writes them with fsync before the rename)."""
    write_bytes_atomic(out_dir / MANIFEST, json.dumps(man, indent=1, sort_keys=True).encode(), durable=True)


def require_dask() -> None:
    """A one-line DLACError naming the pip command where Dask (the [dask] extra) is missing."""
    try:
        import dask  # noqa: F401
        import distributed  # noqa: F401
    except ImportError as e:
        raise missing(e.name if e.name in ("dask", "distributed") else "dask", "--distributed") from None


def connect(scheduler: str | None, workers: int, timeout: float = 10.0):
    """A Dask client: to `scheduler`, or to a fresh LocalCluster of `workers` processes."""
    require_dask()
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            return Client(scheduler, timeout=f"{timeout}s"), None
        except (OSError, TimeoutError) as e:
            raise InputError(f"no Dask scheduler answers at {scheduler} within {timeout:g} s ({type(e).__name__})") from None
        except ValueError as e:
            raise InputError(f"bad scheduler address {scheduler!r}: {e}") from None
    with warnings.catch_warnings():                 # "port 8787 in use": no dashboard is asked for
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


@contextlib.contextmanager
def quiet_dask():
    """Dask's own loggers (scheduler, workers, client, nanny) silenced in this process while
    the sweep runs: a failure is reported once, as a DLACError, not as their log records."""
    loggers = [logging.getLogger(n) for n in ("distributed", "dask", "tornado", "asyncio")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, lv in zip(loggers, levels):
            lg.setLevel(lv)


def _task_error(chunk: Chunk, e: BaseException) -> DLACError:
    """A chunk's failure on its worker as one line."""
    if isinstance(e, DLACError):
        return type(e)(f"chunk {chunk.index} (problems {chunk.start + 1}..{chunk.stop}): {e}")
    text = str(e).strip().splitlines()[0] if str(e).strip() else ""
    return DLACError(f"chunk {chunk.index} (problems {chunk.start + 1}..{chunk.stop}) failed on its worker: "
                     f"{type(e).__name__}{': ' + text if text else ''}; finished chunks are kept, rerun to resume")


def sweep_distributed(problems, out_dir, *, scene_sha256: str, backend: str = "auto",
                      scheduler: str | None = None, workers: int = 2, target_segments: float = 2e7,
                      options: dict | None = None, meta: dict | None = None, progress: bool = True,
                      timeout: float = 10.0) -> dict:
    """Run (or resume) a distributed sweep; returns {"chunks", "skipped", "rows"}.  The folder
    is made (its parent must exist) only once the scheduler answers: a bad scheduler leaves
    nothing; a failing chunk is a DLACError naming it (the finished chunks stay, to resume)."""
    require_dask()

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--output {out_dir} exists and is not a folder")
    check_target(out_dir, folder_ok=True)
    if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
        raise InputError(f"timeout must be a finite number of seconds > 0, got {timeout!r}")
    problems = as_problems(problems)
    options = dict(options or {})
    grid = options.get("candidates") or {}
    plan = make_plan(problems, target_segments, len(grid.get("delta", ())))
    plan_id = hashlib.sha256((plan.key + json.dumps(options, sort_keys=True, default=str)).encode()).hexdigest()[:16]
    meta = {**(meta or {}), "dlac.scene_sha256": scene_sha256, "dlac.plan": plan_id,
            "dlac.chunks": len(plan.chunks),
            "dlac.tables": "family,candidates" if options.get("candidates") else "family"}
    existed = out.is_dir()
    man = load_manifest(out, meta)
    adopted = 0
    for c in plan.chunks if existed else ():     # parts written before the driver could note them
        if str(c.index) not in man["done"]:
            rows = _finished_part(out, c, meta)
            if rows is not None:
                man["done"][str(c.index)] = rows
                adopted += 1
    todo = [c for c in plan.chunks if str(c.index) not in man["done"]]
    skipped = len(plan.chunks) - len(todo)
    if adopted:
        save_manifest(out, man)
    if todo:
        with quiet_dask():
            client, cluster = connect(scheduler, workers, timeout)
            try:
                _run_chunks(client, problems, todo, out, existed, man, backend, meta, options, scene_sha256,
                            progress, skipped, Progress)
            finally:
                with contextlib.suppress(Exception):
                    client.close()
                if cluster is not None:
                    with contextlib.suppress(Exception):
                        cluster.close()
    rows = sum(r.get("family", 0) for r in man["done"].values())
    return {"chunks": len(plan.chunks), "skipped": skipped, "rows": rows}


def _run_chunks(client, problems, todo, out: Path, existed: bool, man: dict, backend, meta, options,
                scene_sha256, progress, skipped, Progress) -> None:
    from distributed import as_completed
    try:
        out.mkdir(exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot create {out}: {e.strerror or e}") from None
    try:
        save_manifest(out, man)
        futures = {client.submit(run_chunk, problems[c.start:c.stop], c, str(out.resolve()), backend,
                                 meta, options, CHUNK_FAULT, key=f"dlac-chunk-{scene_sha256[:12]}-{c.index}",
                                 retries=3, pure=False): c for c in todo}
        bar = Progress(len(todo), label=f"sweep ({skipped} resumed)" if skipped else "sweep", unit="chunks",
                       enabled=progress, delay=0.0)
        done = 0
        try:
            for fut in as_completed(list(futures)):
                try:
                    res = fut.result()
                except Exception as e:  # noqa: BLE001 - a task's failure on its worker: one line
                    for f in futures:
                        f.cancel()
                    raise _task_error(futures[fut], e) from None
                man["done"][str(res["index"])] = res["rows"]
                save_manifest(out, man)
                done += 1
                bar.update(done)
        finally:
            bar.close()
    except BaseException:
        if not existed and not man["done"]:         # nothing finished: leave no folder behind
            shutil.rmtree(out, ignore_errors=True)
        raise


def read_dataset(out_dir, table: str = "family"):
    """The swept table as one pyarrow Table (pyarrow.dataset over the part files)."""
    import pyarrow.dataset as ds
    return ds.dataset(os.path.join(out_dir, table), format="parquet").to_table()
