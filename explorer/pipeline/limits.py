"""How much work goes into one chunk of a sweep and into one kernel call.

A candidate (or C curve) of N has N + 1 segments, the terms of (79)/(80) ((72)); its work and
its device memory scale with them.  Host memory per chunk is bounded by the chunk limits
(candidates and rows: about 100 bytes each) and, for the numpy backend, by the slice limits
(its temporaries are (C, 384) and (C, N + 1) arrays); a device backend holds a slice's angle
tables (16 bytes per segment) on the device.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterator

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
