"""Helpers shared by several test modules: a `dlac` process killed after its n-th durable part,
the distance of two polylines at their vertices, and the backends whose devices build programs."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np


def usable_backends() -> list[str]:
    """The backends listed here whose devices build programs (kernels.backend_problem: an OpenCL
    device whose compiler fails a trivial build is listed but runs nothing)."""
    from kernels import available_backends, backend_problem
    return [n for n in available_backends() if backend_problem(n) is None]


def killed_after_parts(n: int) -> list[str]:
    """The command line of a `dlac` process whose resumable sweep dies (exit 17) after its n-th
    durable part: explorer.io.parquet.after_part, the testing hook, replaced before main runs."""
    code = ("import os, sys; import explorer.io.parquet as P; "
            f"P.after_part = lambda written: os._exit(17) if written == {n} else None; "
            "from explorer.cli import main; sys.exit(main(sys.argv[1:]))")
    return [sys.executable, "-c", code]


def seg_dist(P, V):
    """Distance of every point of P to the polyline V."""
    A, d = V[:-1], np.diff(V, axis=0)
    t = np.clip(((P[:, None, :] - A[None]) * d[None]).sum(-1) / (d * d).sum(-1)[None], 0.0, 1.0)
    return np.linalg.norm(P[:, None] - (A[None] + t[..., None] * d[None]), axis=-1).min(1)


def hausdorff(V, W):
    """The larger of the two polylines' vertex-to-polyline distances (the vertices of each
    against the other)."""
    return max(seg_dist(V, W).max(), seg_dist(W, V).max())


def run_shared_dir(tmp_path_factory) -> Path:
    """A folder of this test run that its xdist workers share (the run's temp folder above the
    workers' own), for what a run builds once: each worker's base temp folder outside xdist, so
    that nothing outlives its run."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
