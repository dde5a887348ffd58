"""The live design map solved on a worker thread while the frame goes on.

On a GPU the map's solve (explorer.pipeline.design: 65 536 problems a frame) mostly waits on the
device, and the host would idle through it.  With a job started as soon as alpha, N or an end
changes, the frame's other work runs meanwhile: the curve panel's own solve where it runs on
another device (ViewerState.resolve), and the drawing of the problem card
(explorer.viewer.interactive.Painter, explorer.figure.figure.prebuild_cards).  One worker: the
maps are solved one at a time, in order, on one backend object (the backends' buffers and
pools are not shared between threads); a job not yet begun when a newer one is asked for is
dropped, one under way finishes and its map is kept (a key back shows it at once).

The window's own loop goes one step further (ViewerState.live_map): its frames do not wait for
the map at all.  A frame draws the map it has until the new one is ready, and the worker wakes
the loop when it is (on_done), so a key held on alpha moves the curve panel at the frame's pace
and the map follows at its own.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import CancelledError, ThreadPoolExecutor

from ..model.errors import InputError

# The default where the map backend is a GPU (overlap_default): off until it is measured on one.
# The mechanism is for GPUs (the map's solve there mostly waits on the device, and the waits let
# the frame's thread run), but no GPU host has run it yet: DLAC_MAP_OVERLAP=1 turns it on, and
# `scripts/exploration_rows.py TAG warp:cuda:0,opencl:nvidia:0 overlap` measures it.
OVERLAP_ON_GPU = False


def backend_kind(name: str) -> str:
    """"gpu" or "cpu" (`dlac backends`' kind column); "cpu" for numpy and for a name it does not
    list (asking imports Warp and PyOpenCL: the devices are found once a process)."""
    if name == "numpy":
        return "cpu"
    from kernels import backend_infos
    try:
        return next((b.kind for b in backend_infos() if b.name == name), "cpu")
    except Exception:  # noqa: BLE001 - a device that does not start: not a GPU to overlap with
        return "cpu"


def overlap_default(map_backend: str, environ=os.environ, kind=backend_kind) -> bool:
    """Whether the live map is solved beside the frame: DLAC_MAP_OVERLAP = 1 or 0 where set, else
    OVERLAP_ON_GPU where the map backend is a GPU (kind(map_backend), asked only then) and never
    on a CPU (the map's solve takes the cores the frame would use); another value: InputError."""
    v = _switch(environ)
    if v:
        return v == "1"
    return OVERLAP_ON_GPU and kind(map_backend) == "gpu"


def _switch(environ) -> str:
    """DLAC_MAP_OVERLAP: "0", "1" or "" (not set); another value: InputError."""
    v = environ.get("DLAC_MAP_OVERLAP", "").strip()
    if v not in ("", "0", "1"):
        raise InputError(f"DLAC_MAP_OVERLAP={v!r}: expected 0 or 1")
    return v


def live_default(environ=os.environ) -> bool:
    """Whether the window's own loop solves the map beside frames that do not wait for it
    (ViewerState.live_map): yes unless DLAC_MAP_OVERLAP = 0 (every frame then solves its map
    first, as scripts and screenshots always do); another value: InputError, as overlap_default."""
    return _switch(environ) != "0"


def apart(a: str, b: str) -> bool:
    """Backends two threads may use at once: of different libraries (numpy, Warp, PyOpenCL), the
    numpy reference, or two OpenCL devices (each backend its own context, queue and programs;
    OpenCL's calls are thread-safe).  Not one backend twice, nor Warp's CPU and CUDA devices:
    they share Warp's runtime, whose module builds and caches are not made for two threads."""
    fa, fb = a.split(":")[0], b.split(":")[0]
    return fa != fb or fa == "numpy" or (fa == "opencl" and a != b)


class MapJobs:
    """Maps by key (ViewerState.map_key), solved by solve(key) on one worker thread."""

    def __init__(self, solve, on_done=None):
        """solve(key) -> grid, on the worker; on_done(): called there once each job has finished,
        solved, failed or dropped (the window's loop wakes on it)."""
        self._solve, self._on_done = solve, on_done
        self._pool: ThreadPoolExecutor | None = None
        self._jobs: dict = {}                   # key -> Future of (grid, seconds)

    def start(self, key) -> None:
        """Solve the map of key on the worker (nothing where it is under way or queued); the
        queued jobs of other keys that have not begun are dropped."""
        if key in self._jobs:
            return
        for k in [k for k, f in self._jobs.items() if f.cancel()]:
            del self._jobs[k]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="dlac-map")
        job = self._jobs[key] = self._pool.submit(self._timed, key)
        if self._on_done is not None:           # after the job's result is set (ready() is then true)
            job.add_done_callback(lambda _: self._on_done())

    def _timed(self, key):
        t = time.perf_counter()
        grid = self._solve(key)
        return grid, time.perf_counter() - t

    def pending(self, key) -> bool:
        return key in self._jobs

    def wait(self, key, seconds: float) -> bool:
        """Wait at most `seconds` for key's job; whether it has finished."""
        job = self._jobs.get(key)
        if job is None:
            return False
        try:
            job.exception(timeout=seconds)
        except (TimeoutError, CancelledError):
            pass
        return job.done()

    def ready(self, key) -> bool:
        """key's job has finished (take gives its map, or its error, at once)."""
        job = self._jobs.get(key)
        return job is not None and job.done()

    def take(self, key):
        """(grid, seconds of its solve) of key's job, waited for; None where none was started.
        The solve's own error (a DLACError) is raised here."""
        job = self._jobs.pop(key, None)
        return None if job is None else job.result()

    def finished(self) -> bool:
        """Some job has finished and is not yet taken."""
        return any(f.done() for f in self._jobs.values())

    def done(self, other_than) -> list:
        """(key, grid, seconds of its solve) of the jobs of keys other than other_than finished
        by now, taken (their errors dropped: those maps are solved again if they are asked for)."""
        out = []
        for k in [k for k, f in self._jobs.items() if k != other_than and f.done()]:
            f = self._jobs.pop(k)
            if not f.cancelled() and f.exception() is None:
                out.append((k, *f.result()))
        return out

    def close(self) -> None:
        """Wait for the job under way, drop the rest, stop the worker."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool, self._jobs = None, {}
