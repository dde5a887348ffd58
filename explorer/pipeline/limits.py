"""How much work goes into one chunk of a sweep and into one kernel call.

A candidate (or C curve) of N has N + 1 segments, the terms of (79)/(80) ((72)); its work and
its device memory scale with them.  Host memory per chunk is bounded by the chunk limits
(candidates and rows: about 100 bytes each) and, for the numpy backend, by the slice limits
(its temporaries are (C, 384) and (C, N + 1) arrays); a device backend holds a slice's angle
tables (16 bytes per segment) on the device.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, replace
from typing import Iterator

import numpy as np

from ..model import forms
from ..model.errors import LimitError

CHUNK_SLICES = 4                        # kernel slices a chunk holds at least (sweep: for_sweep)
MIN_CHUNK_CANDIDATES = 1 << 16


@dataclass(frozen=True)
class Limits:
    """Work per chunk (whole problems) and per kernel call (a slice of candidates).
    None: the backend's own slice_candidates / slice_segments (kernels.host.KernelBackend)."""
    chunk_segments: int = 1 << 25       # candidate-segments per chunk
    chunk_candidates: int = 1 << 18     # candidates per chunk
    chunk_rows: int = 1 << 21           # raw-grid rows per chunk (--candidates)
    slice_segments: int | None = None   # candidate-segments per kernel call (padded to max N)
    slice_candidates: int | None = None  # candidates per kernel call
    max_memory: float | None = None     # bytes a request may hold (None: default_max_memory(), --max-memory)
    max_work: float | None = None       # term evaluations a request may take (None: MAX_WORK, --max-work)

    def slice_count(self, backend) -> int:
        return self.slice_candidates or getattr(backend, "slice_candidates", 1 << 14)

    def slice_segments_of(self, backend) -> int:
        return self.slice_segments or getattr(backend, "slice_segments", 1 << 22)

    def for_sweep(self, backend) -> "Limits":
        """The chunks of a sweep on this backend: a few kernel slices each (CHUNK_SLICES, at least
        MIN_CHUNK_CANDIDATES candidates), within chunk_candidates, so that a chunk's Parquet row
        group is written while the next chunk is solved (explorer.io.parquet.write_sweep)."""
        want = max(MIN_CHUNK_CANDIDATES, CHUNK_SLICES * self.slice_count(backend))
        return replace(self, chunk_candidates=min(self.chunk_candidates, want))


def fixed_slices(count: int, width: int, max_count: int, max_segments: int) -> Iterator[slice]:
    """Consecutive slices of `count` items, each at most max_count items and, padded to
    `width` segments an item, at most max_segments segments (at least one item a slice)."""
    step = max(1, min(max_count, max_segments // max(1, width)))
    for start in range(0, count, step):
        yield slice(start, min(count, start + step))


def weighted_slices(count, segments, max_count: int, max_segments: int) -> Iterator[np.ndarray]:
    """Consecutive runs of items (index arrays) whose summed count and segments stay within
    max_count and max_segments (an item's own: at least one item a run)."""
    count, segments = np.asarray(count, float), np.asarray(segments, float)
    if not len(count):
        return
    c, g = np.cumsum(count), np.cumsum(segments)
    start = 0
    while start < len(count):
        base_c, base_g = (c[start - 1], g[start - 1]) if start else (0.0, 0.0)
        stop = int(min(np.searchsorted(c, base_c + max_count, "right"),
                       np.searchsorted(g, base_g + max_segments, "right")))
        stop = max(stop, start + 1)
        yield np.arange(start, stop)
        start = stop


# ---------------------------------------------------------------------------------------------
# the resource model: what a request costs, estimated before anything of that size is allocated
# ---------------------------------------------------------------------------------------------
#
# Work is counted in term evaluations: one term of the sums (80) or (72) at one point (a
# candidate of N has N + 1 terms).  Per solved S candidate the kernels evaluate (80) at about
# S_EVALS points (the bracketing grid of 384, the root refinement; counted on random problems
# of N = 10..300: 230-460), per C curve (72) at about C_EVALS points without the grid (13-14)
# and at the M points of the bracketing grid (kernels.reference.c_bracket_roots) where the
# coefficients' signs do not decide (counted for every curve: an upper bound).  The numpy
# reference does about 1e7 term evaluations a second on one core.
#
# Memory is the peak of the host's resident columns (candidates, rows, with families the
# Solution arrays of every member) plus the largest kernel call's temporaries: the numpy
# reference holds (C, 384) and (C, N + 1) arrays for S and the whole bracketing grid of (72),
# (B, M, N + 1) arrays, for C (device kernels loop over it); numpy C calls are sliced so that
# a call's grid stays within GRID_TERMS terms, one curve at least.

S_EVALS = 450                 # (80) evaluations per solved S candidate (the grid of 384, refinement)
C_EVALS = 16                  # (72) evaluations per C curve besides the grid (ends, refinement)
GRID_TERMS = 1 << 23          # grid terms per numpy c_solve call (five float64 arrays of that size)
MAX_WORK = 1e12               # term evaluations a request may take (Limits.max_work, --max-work)
MEMORY_FRACTION = 0.5         # of the machine's memory (or of an address-space / cgroup limit)
CANDIDATE_BYTES = 200         # an S candidate's columns (SCandidates, masks, copies)
ROW_BYTES = 500               # a root's row columns (kernel outputs, concatenation, the merge)
TABLE_ROW_BYTES = 400         # a family table row (numpy columns and Arrow, one chunk waiting)
CHUNKS_IN_FLIGHT = 3          # a sweep's chunks at once: written, tabled, solved (explorer.pipeline.sweep.sweep)
GRID_ROW_BYTES = 300          # a raw-grid row (--candidates: s_evaluate's outputs, Arrow)
MEMBER_BYTES = 2000           # a Solution or Rejected object besides its arrays
MEMBER_ARRAY_BYTES = 72       # per vertex of a Solution: q, u, curvature, turning, (91), vertices


def holds_grid(backend) -> bool:
    """Whether the backend holds the bracketing grid of (72) in memory: the numpy reference's
    c_bracket_roots evaluates it as (B, M, N + 1) arrays; the device kernels loop over it."""
    return getattr(backend, "name", "numpy") == "numpy"


def c_grid_points(N, a) -> np.ndarray:
    """M, the points of the bracketing grid of (72) of kernels.reference.c_bracket_roots,
    ceil(2 S / step) + 1 with S = c_span(N, a) and step = c_grid_step(a); inf where it
    overflows (|alpha| beyond ~1e300)."""
    with np.errstate(over="ignore", invalid="ignore"):
        m = np.ceil(2.0 * forms.c_span(N, a) / forms.c_grid_step(a)) + 1.0
    return np.where(np.isfinite(m), m, np.inf)


def c_slice_curves(N, M, backend, limits: Limits = Limits()) -> np.ndarray:
    """Curves per c_solve call of a group of (N, a) (c_kernel_calls): the slice limits and, on
    a backend that holds the grid, GRID_TERMS grid terms (one curve at least)."""
    N, M = np.asarray(N, float), np.asarray(M, float)
    count = np.minimum(float(limits.slice_count(backend)), np.maximum(1.0, limits.slice_segments_of(backend) // (N + 1)))
    if holds_grid(backend):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            count = np.minimum(count, np.maximum(1.0, np.floor(GRID_TERMS / np.maximum(M * (N + 1), 1.0))))
    return count


@functools.lru_cache(maxsize=1)
def default_max_memory() -> float:
    """MEMORY_FRACTION of the memory this process may use: the machine's physical memory, or
    less where an address-space limit (ulimit -v) or a cgroup memory limit is set."""
    total = []
    try:
        total.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        pass
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft not in (resource.RLIM_INFINITY, -1) and soft > 0:
            total.append(soft)
    except (ImportError, OSError, ValueError):
        pass
    for f in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(f) as fh:
                v = fh.read().strip()
        except OSError:
            continue
        if v.isdigit() and 0 < int(v) < 1 << 60:
            total.append(int(v))
    return MEMORY_FRACTION * float(min(total)) if total else float(8 << 30)


def process_bytes(backend_name: str = "") -> float:
    """The process's own memory besides its chunks: this process's peak RSS so far (the
    interpreter, its libraries and the scene's columns).  Measured against whole `dlac sweep`
    runs of 10^5 and 10^6 S problems (2-core CPU, H100 host): own RSS + the chunks' estimate came
    to 1.09-1.36x the measured peak on OpenCL (GPU and PoCL); a backend's driver (a CUDA
    context, PoCL's LLVM) fits in what the chunks' estimate leaves over, so none is added."""
    try:
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    except (ImportError, OSError):
        return 125.0 * (1 << 20)


def format_bytes(b: float) -> str:
    if not math.isfinite(b):
        return "inf B"
    for unit, k in (("TiB", 40), ("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if b >= 1 << k:
            return f"{b / (1 << k):.3g} {unit}"
    return f"{b:.0f} B"


@dataclass(frozen=True)
class Estimate:
    """What a request costs: peak host memory (bytes) and work (term evaluations), each with
    the part that dominates it in words."""
    memory: float
    work: float
    memory_what: str = ""
    work_what: str = ""

    def check(self, limits: Limits = Limits()) -> None:
        """DLACError (one line, naming the estimate and the override) where it does not fit."""
        max_memory = limits.max_memory if limits.max_memory is not None else default_max_memory()
        max_work = limits.max_work if limits.max_work is not None else MAX_WORK
        if not self.memory <= max_memory:
            default = "" if limits.max_memory is not None else f" ({MEMORY_FRACTION:.0%} of this machine's)"
            amount = f"about {format_bytes(self.memory)} of" if math.isfinite(self.memory) else "unbounded"
            raise LimitError(f"this request needs {amount} memory ({self.memory_what}), "
                             f"more than --max-memory {format_bytes(max_memory)}{default}")
        if not self.work <= max_work:
            amount = f"about {self.work:.3g}" if math.isfinite(self.work) else "an unbounded number of"
            raise LimitError(f"this request needs {amount} term evaluations of (80)/(72) ({self.work_what}), "
                             f"more than --max-work {max_work:.3g}")


def problem_costs(problems, frames, backend, *, every_n: bool, all_n: bool, families: bool = False,
                  grid_size: int = 0, limits: Limits = Limits(), weights=None) -> dict:
    """Per problem, float arrays: resident bytes, the bytes of its kernel calls, work, and the
    sizes the messages name (N, M, members).  grid_size: delta values of the raw grid
    (--candidates), 0 without it.  weights: how many problems of the batch each one stands for
    (a design map's cost classes, explorer.pipeline.design), None: one each."""
    w = 1.0 if weights is None else np.asarray(weights, float)
    N = problems.N.astype(float)
    a = np.asarray(problems.a, float)
    live = ~frames.straight
    spiral = live & (a == 0.0)              # alpha = 1: explorer.theory.logspiral, no grid (as C_EVALS)
    is_s = frames.is_s & live
    is_c = ~frames.is_s & live & ~spiral
    # S: candidates built (every n, or those near (85)) and solved (inside (85), or all with all_n)
    inside = None if all_n else forms.lemma_count(frames.theta0, frames.theta1, N)
    built = np.where(is_s, np.maximum(N - 1.0, 0.0) if every_n or all_n or grid_size
                     else np.minimum(np.maximum(N - 1.0, 0.0), inside + 5), 0.0)
    solved = np.where(is_s, np.maximum(N - 1.0, 0.0) if all_n else inside, 0.0)
    members = solved + is_c
    members = members + (spiral & ~frames.is_s)
    M = np.where(is_c, c_grid_points(N, a), 0.0)
    with np.errstate(over="ignore", invalid="ignore"):
        # S candidates live only inside a kernel call (s_family_solve builds a slice's own): the
        # call's bytes count them; the API's families build every n (its rejected list)
        resident = members * ROW_BYTES + (built * CANDIDATE_BYTES if families else 0.0)
        if families:
            resident = resident + members * (MEMBER_BYTES + (N + 2) * MEMBER_ARRAY_BYTES) + (built - solved) * 300
        evals = np.where(spiral, C_EVALS * members, solved * S_EVALS + is_c * (C_EVALS + M))
        work = evals * (N + 1)
        rows = np.where(is_s, np.maximum(N - 1.0, 0.0) * grid_size, 0.0)
        work = work + rows * (N + 1)
        # the kernel calls: S slices padded to the batch's largest N (s_family_calls)
        width = float(np.max(np.where(is_s, N, 0.0), initial=0.0)) + 1.0
        cs = min(float(limits.slice_count(backend)), max(1.0, limits.slice_segments_of(backend) // width),
                 max(1.0, float(np.sum(solved * w))))          # a slice holds at most the batch's candidates
        # numpy: a few (C, 384) float64 grids live at once (measured: 161 MiB peak for a 10^5-problem
        # sweep, 100 MiB of it the process)
        s_call = cs * CANDIDATE_BYTES * 3 + (cs * (384 * 8 * 6 + width * 8 * 12) if holds_grid(backend)
                                              else cs * (width * 16 + 8 * 8 * 8))
        if grid_size:                   # candidates_chunk: s_evaluate on (C, grid_size) points
            per_call = max(1.0, limits.slice_count(backend) * 384 // grid_size)
            s_call = max(s_call, per_call * grid_size * 8 * 10 + per_call * width * 16)
        bc = np.minimum(c_slice_curves(N, M, backend, limits), max(1.0, float(np.sum(is_c * w))))
        c_call = bc * ((N + 1) * 8 * 12 + (N + 2) * 16 * 2)
        if holds_grid(backend):
            c_call = c_call + bc * M * (N + 1) * 8 * 5
        call = np.where(is_c, c_call, np.where(is_s & ~spiral & (solved > 0), s_call, 0.0))
    return dict(resident=resident, call=call, work=work, N=N, M=M, members=members, solved=solved, is_c=is_c,
                rows=rows, a=a)


def describe_memory(costs: dict, i: int, call: bool, backend) -> str:
    """The part of problem i's memory that dominates, in words."""
    N, a = costs["N"][i], costs["a"][i]
    if call and costs["is_c"][i] and holds_grid(backend):
        return (f"{getattr(backend, 'name', 'numpy')}'s bracketing grid of (72) for alpha = {a + 1:.3g}, N = {N:.0f}: "
                f"{costs['M'][i]:.3g} points x {N + 1:.0f} terms; device backends loop over it")
    if call:
        return f"a kernel call of N = {N:.0f}"
    if costs["rows"][i] > 0:
        return f"the raw grid: {costs['rows'][i]:.3g} rows for N = {N:.0f}"
    return f"{costs['members'][i]:.3g} members of {N + 2:.0f} vertices each for N = {N:.0f}"


def describe_work(costs: dict, i: int) -> str:
    N = costs["N"][i]
    if costs["is_c"][i]:
        return f"alpha = {costs['a'][i] + 1:.3g}, N = {N:.0f}: a bracketing grid of {costs['M'][i]:.3g} points"
    if costs["rows"][i] > 0:
        return f"the raw grid of N = {N:.0f}: {costs['rows'][i]:.3g} rows"
    return f"N = {N:.0f}: {costs['solved'][i]:.3g} candidates of {N + 1:.0f} terms"


def estimate_batch(problems, frames, backend, *, every_n: bool, all_n: bool, families: bool = False,
                   limits: Limits = Limits(), weights=None) -> Estimate:
    """The cost of explorer.pipeline.solve.solve_batch on these problems (families: the
    Solution objects of solve_problems too): every problem's resident columns at once plus the
    largest kernel call.  weights: as problem_costs' (the problems stand for sum(weights))."""
    c = problem_costs(problems, frames, backend, every_n=every_n, all_n=all_n, families=families, limits=limits,
                      weights=weights)
    w = np.ones(len(problems)) if weights is None else np.asarray(weights, float)
    return _estimate(c, np.sum(c["resident"] * w), backend, int(np.sum(w)), weights=w)


def estimate_chunks(problems, frames, backend, chunks, *, all_n: bool, grid_size: int = 0,
                    limits: Limits = Limits()) -> Estimate:
    """The cost of a sweep in chunks (ranges of problems): three chunks at once (one being
    written and the next one's table built, with their tables, and the one after it being solved,
    its rows: explorer.pipeline.sweep.sweep), the largest kernel call, the work of all."""
    c = problem_costs(problems, frames, backend, every_n=False, all_n=all_n, grid_size=grid_size, limits=limits)
    with np.errstate(over="ignore", invalid="ignore"):
        per = c["resident"] + c["members"] * TABLE_ROW_BYTES + c["rows"] * GRID_ROW_BYTES
        starts = np.asarray([r.start for r in chunks], np.int64)
        chunk = np.add.reduceat(per, starts) if len(starts) else np.zeros(1)
        solving = np.add.reduceat(c["resident"], starts) if len(starts) else np.zeros(1)
        # two chunks with their tables (written, built) and the one being solved (rows only)
        flight = (CHUNKS_IN_FLIGHT - 1) * chunk + np.concatenate([solving[1:], [0.0]])
    k = int(np.argmax(flight)) if len(flight) else 0
    return _estimate(c, float(flight[k]) if len(flight) else 0.0, backend, len(problems), per)


def _estimate(c: dict, resident: float, backend, count: int, per=None, weights=None) -> Estimate:
    per = c["resident"] if per is None else per
    if not count:
        return Estimate(0.0, 0.0)
    j = int(np.argmax(np.where(np.isfinite(c["call"]), c["call"], np.inf)))
    call = float(c["call"][j])
    with np.errstate(over="ignore", invalid="ignore"):
        memory = resident + call
        work = float(np.sum(c["work"] if weights is None else c["work"] * weights))
    i = int(np.argmax(np.where(np.isfinite(per), per, np.inf)))
    what = (describe_memory(c, j, True, backend) if call >= resident else
            describe_memory(c, i, False, backend) + (f", {count} problems" if count > 1 else ""))
    w = int(np.argmax(np.where(np.isfinite(c["work"]), c["work"], np.inf)))
    return Estimate(memory, work, what, describe_work(c, w) + (f", {count} problems" if count > 1 else ""))
