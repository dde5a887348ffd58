"""The live viewer's solver: one problem at a time through the pipeline
(explorer.pipeline.solve.solve_problems), on the fastest usable backend.  With "auto",
FrameSolver times solves of a probe problem and of its neighbours (what a drag solves next)
on kernels.auto_choice() and its choice for small batches, on Warp's CPU device and on the
numpy reference, and keeps the
fastest on average (a backend that does not start is skipped).  The neighbours are solved
cold, so that a backend that compiles code per batch size (an OpenCL driver may specialise a
kernel for each launch size) pays for it in the race as it would in the drag."""
from __future__ import annotations

import math
import time
import warnings

from kernels import auto_choice, available_backends, get_backend

from ..model.errors import BackendError, DLACError
from ..model.problem import Frame, G1Problem
from ..pipeline.solve import solve_problems

RACE_REPEATS = 3
NEIGHBOURS = (0.7, -0.7, 2.3, -2.3)        # degrees added to the probe's theta1


def _solve_on(backend: str, problem):
    return solve_problems([problem], backend=backend)[0]


def race_candidates() -> list[str]:
    """The backends worth timing for one problem at a time: the automatic choice, the one for
    small batches (the host's OpenCL CPU device where a GPU is the automatic choice), Warp's CPU
    device (launches cheap for small batches) and the numpy reference, each once."""
    names = available_backends()
    out = [auto_choice(), auto_choice(batches="small")] + (["warp:cpu"] if "warp:cpu" in names else []) + ["numpy"]
    return list(dict.fromkeys(out))


def neighbours(problem) -> list:
    """Problems a drag of the probe's end tangent solves next (theta1 moved by NEIGHBOURS)."""
    out = []
    for d in NEIGHBOURS:
        try:
            out.append(G1Problem(problem.x0, problem.y0, problem.theta0, problem.x1, problem.y1,
                                 problem.theta1 + math.radians(d), problem.alpha, problem.N))
        except DLACError:
            continue
    return out


def fastest_backend(problem, candidates=None, repeats: int = RACE_REPEATS) -> tuple[str, dict]:
    """(name, {name: seconds}) of the backend that solves `problem` fastest: the mean time of
    `repeats` solves of it (after a first one that compiles and warms up) and of one cold
    solve of each of its neighbours.  A backend that fails is left out; numpy always works."""
    times = {}
    near = neighbours(problem)
    for name in candidates or race_candidates():
        try:
            with warnings.catch_warnings():            # e.g. an OpenCL compiler's notes on first use
                warnings.simplefilter("ignore")
                _solve_on(name, problem)
                spent = []
                for pb in [problem] * repeats + near:
                    t = time.perf_counter()
                    try:
                        _solve_on(name, pb)
                    except DLACError:
                        if pb is problem:
                            raise
                    spent.append(time.perf_counter() - t)
            times[name] = sum(spent) / len(spent)
        except BackendError:                        # (a DLACError too) a backend that does not start here
            continue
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
        Frame.of(problem)                           # the straight segment: DLACError, the last family kept
        return _solve_on(self.backend, problem)
