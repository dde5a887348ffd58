"""The viewer's drag re-solve (explorer.viewer.solver.FrameSolver) against cold solves: every
frame of a drag of the end tangent gives, on every backend, the family a fresh
explorer.solve_problems gives for that problem alone (no state carried between frames may
change a result), and the auto backend is one of the raced ones."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

import explorer
from explorer.model.problem import G1Problem
from explorer.viewer.solver import FrameSolver, race_candidates


def _same(a, b) -> None:
    """Two families equal field by field (arrays bit for bit, NaN equal to NaN)."""
    assert a.choice == b.choice and a.rejected == b.rejected and a.notes == b.notes
    assert len(a.solutions) == len(b.solutions)
    for s, t in zip(a.solutions, b.solutions):
        for f in dataclasses.fields(s):
            u, v = getattr(s, f.name), getattr(t, f.name)
            if isinstance(u, np.ndarray):
                assert np.array_equal(u, v, equal_nan=True), f.name
            elif isinstance(u, float) and math.isnan(u):
                assert isinstance(v, float) and math.isnan(v), f.name
            else:
                assert u == v, f.name


def test_drag_frames_equal_cold_solves(backend):
    """theta1 from 15 to 35 deg (the bench's drag, N = 160 here), then back to a frame seen
    before and a C-shaped and an empty-family problem: each frame as a cold solve."""
    solver = FrameSolver(backend.name)
    frames = [G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(t), -2 / 3, 160)
              for t in (15.0, 19.0, 23.0, 27.0, 31.0, 35.0, 19.0)]
    frames += [G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(-30), -2 / 3, 160),
               G1Problem(0.0, 0.0, math.radians(30), 1.0, 0.0, math.radians(30), -1.0, 40)]
    for pb in frames:
        got = solver.solve(pb)
        cold = explorer.solve_problems([pb], backend=solver.backend)[0]
        _same(got, cold)
    assert frames[-1].N == 40 and got.chosen is not None and got.chosen.two_sided    # the band: (117) takes it


def test_auto_takes_a_raced_backend():
    solver = FrameSolver("auto", probe=G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(20), -2 / 3, 60))
    assert solver.backend in race_candidates() and solver.backend in solver.times
