"""The live viewer's solver: one problem at a time through the pipeline
(explorer.pipeline.solve.solve_problems), on the fastest usable backend.  With "auto",
FrameSolver times one solve of a probe problem on kernels.auto_choice(), on Warp's CPU device
and on the numpy reference, and keeps the fastest (a backend that does not start is skipped)."""
from __future__ import annotations

import math
import time
import warnings

from kernels import auto_choice, available_backends, get_backend

from ..model.errors import DLACError
from ..model.problem import G1Problem
from ..pipeline.solve import solve_problems

RACE_REPEATS = 3


def _solve_on(backend: str, problem):
    return solve_problems([problem], backend=backend)[0]


def race_candidates() -> list[str]:
    """The backends worth timing for one problem at a time: the automatic choice, Warp's CPU
    device (launches cheap for small batches) and the numpy reference, each once."""
    names = available_backends()
    out = [auto_choice()] + (["warp:cpu"] if "warp:cpu" in names else []) + ["numpy"]
    return list(dict.fromkeys(out))


def fastest_backend(problem, candidates=None, repeats: int = RACE_REPEATS) -> tuple[str, dict]:
    """(name, {name: seconds}) of the backend that solves `problem` fastest (the best of
    `repeats` solves after a first one that compiles and warms up).  A backend that fails
    is left out; numpy always works."""
    times = {}
    for name in candidates or race_candidates():
        try:
            with warnings.catch_warnings():            # e.g. an OpenCL compiler's notes on first use
                warnings.simplefilter("ignore")
                _solve_on(name, problem)
            best = math.inf
            for _ in range(repeats):
                t = time.perf_counter()
                _solve_on(name, problem)
                best = min(best, time.perf_counter() - t)
            times[name] = best
        except DLACError:
            raise                                   # bad data: the same on every backend
        except Exception:  # noqa: BLE001 - a backend that does not start here is no candidate
            continue
    if not times:
        return "numpy", times
    return min(times, key=times.get), times


class FrameSolver:
    """Solves the viewer's one problem on a backend ("auto": the fastest usable, timed on a
    probe problem) through explorer.pipeline.solve.solve_problems."""

    def __init__(self, backend: str = "auto", probe=None):
        self.requested = backend
        self.times: dict = {}
        if backend == "auto":
            if probe is None:
                probe = G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15), -2 / 3, 39)
            try:
                backend, self.times = fastest_backend(probe)
            except DLACError:
                backend, self.times = fastest_backend(
                    G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15), -2 / 3, 39))
        else:
            get_backend(backend)                    # an unknown backend: one line, at once
        self.backend = backend

    def solve(self, problem):
        return _solve_on(self.backend, problem)
