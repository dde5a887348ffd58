"""The design map: a theta0 x theta1 grid of G1 problems at one alpha, N and pair of ends,
solved as one batch (solve_batch), one cell per problem.

    grid_problems(theta0_deg, theta1_deg, alpha, N, start, end) -> Problems   (theta0 outer)
    map_cells(batch, shape) -> Cells                 count, energy, status, shape per cell
    design_cells(theta0_deg, theta1_deg, alpha, N, start, end, backend, limits) -> Cells

The problems are the rows of a scene [sweep] over theta0 and theta1 (the last axis, theta1,
varying fastest), built as numpy columns; a cell's numbers are those of `dlac sweep`'s rows of
its problem: the ok rows counted, the chosen row's energy (89) (C: of (72)'s root), and for a
problem without a feasible member the status of its problem row (sweep.problem_rows).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kernels.status import STATUS

from ..model.errors import InputError
from ..model.problems import Problems
from .batch import SHAPE_S
from .limits import Limits
from .solve import solve_batch

MAX_RESOLUTION = 1024          # cells an axis at most (1024 x 1024 problems)


@dataclass
class Cells:
    theta0: np.ndarray         # (X,) degrees
    theta1: np.ndarray         # (Y,) degrees
    shape: np.ndarray          # (X, Y) int: SHAPE_S (0) or SHAPE_C (1)
    count: np.ndarray          # (X, Y) feasible (ok) members
    energy: np.ndarray         # (X, Y) the chosen member's energy, NaN where none
    excess: np.ndarray         # (X, Y) its energy - 2N without cancellation, NaN where none
    n: np.ndarray              # (X, Y) its inflection edge n (S), -1 where none or C
    status: np.ndarray         # (X, Y) int STATUS: ok, or why the problem has no feasible member
    alpha: float
    N: int
    start: tuple
    end: tuple


def check_resolution(r, what: str = "--resolution") -> int:
    """An axis's cell count: an integer in 2 .. MAX_RESOLUTION (DLACError otherwise)."""
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or not 2 <= int(r) <= MAX_RESOLUTION:
        raise InputError(f"{what} must be an integer in 2 .. {MAX_RESOLUTION}, got {r!r}")
    return int(r)


def grid_problems(theta0_deg, theta1_deg, alpha: float, N: int, start=(0.0, 0.0), end=(1.0, 0.0)) -> Problems:
    """The X x Y problems of the grid as columns, theta0 outer, theta1 inner (a scene's sweep
    order); angles in degrees, as a scene with angles = "degrees" gives them."""
    t0 = np.radians(np.asarray(theta0_deg, np.float64))
    t1 = np.radians(np.asarray(theta1_deg, np.float64))
    T0, T1 = np.meshgrid(t0, t1, indexing="ij")
    return Problems.of(x0=float(start[0]), y0=float(start[1]), theta0=T0.ravel(), x1=float(end[0]),
                       y1=float(end[1]), theta1=T1.ravel(), alpha=float(alpha), N=int(N))


def map_cells(batch, theta0_deg, theta1_deg, alpha: float, N: int, start, end) -> Cells:
    """The cells of a solved grid (batch of grid_problems), without a Python loop per problem."""
    from .sweep import problem_rows
    P = len(batch.problems)
    rows = batch.rows
    ok = rows["status"] == STATUS["ok"]
    count = np.bincount(rows["problem"][ok], minlength=P)
    energy = np.full(P, np.nan)
    excess = np.full(P, np.nan)
    n = np.full(P, -1, np.int64)
    c = np.flatnonzero(batch.chosen)
    pc = rows["problem"][c]
    energy[pc] = rows["energy"][c]
    excess[pc] = rows["excess"][c]
    n[pc] = np.where(rows["shape"][c] == SHAPE_S, rows["n"][c], -1)
    status = np.full(P, STATUS["ok"], np.int64)
    lost = problem_rows(batch)
    status[lost["problem"]] = lost["status"]
    shape = np.where(batch.frames.is_s, SHAPE_S, 1)
    X, Y = len(theta0_deg), len(theta1_deg)
    r = lambda v: v.reshape(X, Y)  # noqa: E731
    return Cells(np.asarray(theta0_deg, float), np.asarray(theta1_deg, float), r(shape), r(count), r(energy),
                 r(excess), r(n), r(status), float(alpha), int(N), tuple(map(float, start)), tuple(map(float, end)))


def design_cells(theta0_deg, theta1_deg, alpha: float, N: int, start=(0.0, 0.0), end=(1.0, 0.0),
                 backend="numpy", limits: Limits = Limits()) -> Cells:
    """Solve the grid's X x Y problems in one batch on the backend (straight problems, both
    tangents along the chord, get the status straight_segment) and return its cells."""
    problems = grid_problems(theta0_deg, theta1_deg, alpha, N, start, end)
    batch = solve_batch(problems, backend, limits=limits, straight="skip")
    return map_cells(batch, theta0_deg, theta1_deg, alpha, N, start, end)


SPAN = (-90.0, 90.0)           # degrees of either tangent, where the problems do not sweep them


def grid_axes(problems, resolution: int, span=SPAN) -> tuple[np.ndarray, np.ndarray]:
    """The map's theta0 and theta1 axes (degrees, `resolution` cells each): over the range
    the problems sweep each tangent, else over span."""
    r = check_resolution(resolution)
    out = []
    for col in (problems.theta0, problems.theta1):
        d = np.degrees(np.asarray(col, float))
        lo, hi = (float(d.min()), float(d.max())) if len(d) and d.max() > d.min() else span
        out.append(np.linspace(lo, hi, r))
    return out[0], out[1]


def parse_resolution(text, what: str = "--resolution") -> int:
    """A command line's cell count per axis (DLACError, one line, for anything else)."""
    s = str(text).strip()
    if not s.isdigit():
        raise InputError(f"{what} must be an integer in 2 .. {MAX_RESOLUTION}, got {text!r}")
    return check_resolution(int(s), what)
