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

from dataclasses import dataclass, replace

import numpy as np

from kernels import get_backend
from kernels.reference import SCells
from kernels.status import STATUS

from ..model import forms
from ..model.errors import InputError
from ..model.problems import Problems
from .batch import SHAPE_S
from .candidates import c_inputs
from .limits import Limits, estimate_batch, weighted_slices
from .solve import (SHAPE_C, SLOTS, _choose, c_call_slices, c_clear_of_collapse, collapsed_rows, is_spiral, s_host_checks, s_inputs,
                    solve_batch, solve_c, solve_s)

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


KEPT_GRIDS = 2                 # grids whose alpha-free columns are kept (the live map's, _grid)
KEPT_PROBLEMS = 1 << 18        # ... of at most this many problems each (512 x 512)
_kept: dict = {}


@dataclass
class _Grid:
    """A grid's problems at a placeholder alpha (0), checked, with their frames made; and, once
    asked for, its cost classes (cost_classes)."""
    problems: Problems
    classes: tuple | None = None


def _grid(theta0_deg, theta1_deg, N: int, start, end) -> _Grid:
    """What alpha does not change of a grid's problems: made once for each of the last
    KEPT_GRIDS grids (the live map's: an alpha key re-solves the same grid)."""
    t0 = np.radians(np.asarray(theta0_deg, np.float64))
    t1 = np.radians(np.asarray(theta1_deg, np.float64))
    ends = (float(start[0]), float(start[1]), float(end[0]), float(end[1]))
    key = (t0.shape, t0.tobytes(), t1.shape, t1.tobytes(), int(N), ends)
    g = _kept.pop(key, None)
    if g is None:
        T0, T1 = np.meshgrid(t0, t1, indexing="ij")
        g = _Grid(Problems.of(x0=ends[0], y0=ends[1], theta0=T0.ravel(), x1=ends[2], y1=ends[3], theta1=T1.ravel(),
                              alpha=0.0, N=int(N)))
        g.problems.frames()
    if len(g.problems) <= KEPT_PROBLEMS:
        _kept[key] = g
        while len(_kept) > KEPT_GRIDS:
            _kept.pop(next(iter(_kept)))
    return g


def _at_alpha(base: Problems, alpha) -> Problems:
    """The grid's problems with this alpha (checked as Problems.of checks it: one row), sharing
    the base's columns and frames; a and p computed afresh."""
    if len(base):
        Problems.of(**{k: getattr(base, k)[:1] for k in ("x0", "y0", "theta0", "x1", "y1", "theta1")},
                    alpha=alpha, N=base.N[:1])
    out = replace(base, alpha=np.full(len(base), float(alpha)))
    object.__setattr__(out, "_frames", base.frames())        # the frames do not depend on alpha
    return out


def grid_problems(theta0_deg, theta1_deg, alpha: float, N: int, start=(0.0, 0.0), end=(1.0, 0.0)) -> Problems:
    """The X x Y problems of the grid as columns, theta0 outer, theta1 inner (a scene's sweep
    order); angles in degrees, as a scene with angles = "degrees" gives them.  The columns alpha
    does not change, their checks and the frames (Problems.frames) are kept for the last
    KEPT_GRIDS grids (_grid)."""
    return _at_alpha(_grid(theta0_deg, theta1_deg, N, start, end).problems, alpha)


def cost_classes(problems: Problems) -> tuple[np.ndarray, np.ndarray]:
    """(rows, counts): one problem of each class of equal costs in limits.problem_costs and the
    number of problems it stands for, for problems of one alpha, N and pair of ends (a grid):
    there a problem's costs depend only on its shape class and, S, the candidates inside (85)."""
    f = problems.frames()
    inside = forms.lemma_count(f.theta0, f.theta1, problems.N)                       # (85)
    code = np.where(f.straight, -1.0, np.where(f.is_s, inside, -2.0))
    _, rows, counts = np.unique(code, return_index=True, return_counts=True)
    return rows, counts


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
    tangents along the chord, get the status straight_segment) and return its cells
    (cell_columns: solve_batch's kernel stages and host checks, without the table it sorts
    for its callers; alpha = 1 through solve_batch itself)."""
    g = _grid(theta0_deg, theta1_deg, N, start, end)
    problems = _at_alpha(g.problems, alpha)
    if g.classes is None:
        g.classes = cost_classes(problems)
    X, Y = len(theta0_deg), len(theta1_deg)
    cols = cell_columns(problems, backend, limits, g.classes)
    if cols is None:                                     # alpha = 1: the log spiral's host rows
        batch = solve_batch(problems, backend, limits=limits, straight="skip")
        return map_cells(batch, theta0_deg, theta1_deg, alpha, N, start, end)
    r = lambda v: v.reshape(X, Y)  # noqa: E731
    return Cells(np.asarray(theta0_deg, float), np.asarray(theta1_deg, float),
                 *(r(cols[k]) for k in ("shape", "count", "energy", "excess", "n", "status")),
                 float(alpha), int(N), tuple(map(float, start)), tuple(map(float, end)))


def s_cells(problems: Problems, frames, rows: np.ndarray, backend, limits: Limits = Limits()):
    """The S problems `rows` by backend.s_family_cells (reference.SCells: a summary per problem
    and the roots of those flagged for the host's checks; a GPU backend copies back only
    these), sliced as solve.s_family_calls slices s_family_solve.  Returns (SCells of rows
    without its roots, checked, again): `checked` the rows (solve_s's columns, s_host_checks
    done) of the flagged problems, whose cells are taken from them as solve_batch takes them;
    `again` marks the problems whose ok q_0 (78) leaves the float range in the world frame
    (q_0 l, solve_batch's _to_world), solved again by solve_s (rows of them, ends near 1e300)."""
    theta0, theta1, N, p, origin = s_inputs(problems, frames, rows)
    R = len(rows)
    out = [np.zeros(R, np.int64), np.full(R, np.nan), np.full(R, np.nan), np.full(R, -1, np.int64),
           np.full(R, -1, np.int64), np.zeros(R), np.zeros(R, np.int8), np.zeros(R, np.int64)]
    parts = []
    weight = np.maximum(forms.lemma_count(theta0, theta1, N), 1.0)
    for idx in weighted_slices(weight, weight * (N + 1.0), limits.slice_count(backend),
                               limits.slice_segments_of(backend)):
        got = backend.s_family_cells(theta0[idx], theta1[idx], N[idx], p[idx], np.ones(len(idx)),
                                     origin=origin[idx])
        for dst, v in zip(out, got[:8]):
            dst[idx] = v
        fam = got.roots                                   # solve.solve_s's rows of the flagged problems
        pr = rows[idx][np.asarray(fam.problem, np.int64)]
        n = np.asarray(fam.n, np.int64)
        kappa, _, _ = forms.s_candidates(frames.theta0[pr], frames.theta1[pr], problems.N[pr], n)    # (82)
        chosen = np.zeros(len(n), bool)
        chosen[fam.choice[fam.choice >= 0]] = True
        f64 = lambda v: np.array(v, np.float64)  # noqa: E731
        parts.append(dict(problem=pr, order=n * SLOTS + np.asarray(fam.slot, np.int64), n=n, delta=f64(fam.delta),
                          z=f64(fam.z), q0=f64(fam.q0), kappa=kappa, energy=f64(fam.energy),
                          energy_direct=f64(fam.energy_direct), residual_91=f64(fam.residual91),
                          residual_80=f64(fam.residual80), status=np.array(fam.status, np.int64),
                          excess=f64(fam.excess), chosen=chosen, check=np.array(fam.check, np.int8)))
    keys = ("problem", "order", "n", "delta", "z", "q0", "kappa", "energy", "energy_direct", "residual_91",
            "residual_80", "status", "excess", "chosen", "check")
    checked = {k: np.concatenate([pt[k] for pt in parts]) if parts else np.zeros(0) for k in keys}
    if not parts:
        checked.update(problem=np.zeros(0, np.int64), n=np.zeros(0, np.int64), status=np.zeros(0, np.int64),
                       chosen=np.zeros(0, bool))
    s_host_checks(checked, problems, frames)
    sc = SCells(*out, None)
    with np.errstate(over="ignore", invalid="ignore"):
        world = sc.q0_max * frames.ell[rows]
    again = (sc.check == 0) & ~np.isfinite(world)
    return sc, checked, again


def c_cells(curves, problems: Problems, frames, backend, limits: Limits = Limits()):
    """The C curves' cells by backend.c_solve_cells (reference.CCells: a summary per curve; a
    GPU backend copies back only these, no rows, no vertices), grouped and sliced as
    solve.c_kernel_calls groups and slices c_solve (a curve's roots are the same whatever its
    call).  Returns (indices into curves, CCells) per call; the curves with check = 1 the
    caller solves again by solve_c, whose rows the host checks for collapse."""
    for idx, c in c_call_slices(curves, backend, limits):
        pr = c.problem
        origin = np.maximum(np.abs(frames.ox[pr]), np.abs(frames.oy[pr]))
        yield idx, backend.c_solve_cells(c.N, c.theta0, c.kappa, c.a, c.ell, frames.ell[pr], origin)


def cell_columns(problems: Problems, backend, limits: Limits = Limits(), classes=None) -> dict | None:
    """A cell per problem (shape, count, energy, excess, n, status: map_cells of solve_batch's
    Batch, two_sided="never", straight="skip"), from the same stages: the estimate, the S
    problems' summaries (s_cells: backend.s_family_cells, with the roots of the problems the
    host must check, given s_host_checks and collapsed rows as solve_s gives them), solve_c
    and C's collapse check, the overflow of q0 into the world frame, the choice (_choose).
    What the cells do not need is left out: the roots of the S problems the host need not
    check (their count, choice and first status come from the device, which copies back
    only those: s_family.cl's s_family_cells on GPUs), the rows' merge into one table sorted by
    (problem, order) (each problem's rows are already in their order within its block, S or
    C, and the choice and the first row of a problem are taken per block), z into the world
    frame (it flags nothing).  None where a problem has alpha = 1 (solve_batch's log-spiral
    rows): the caller solves the batch.  classes: cost_classes of a grid's problems (the estimate
    then on one problem a class, weighted: the same Estimate, design_cells)."""
    be = backend if hasattr(backend, "s_solve") else get_backend(backend)
    frames = problems.frames()
    if np.any(is_spiral(problems.a) & ~frames.straight):
        return None
    if classes is None:
        estimate_batch(problems, frames, be, every_n=False, all_n=False, families=False, limits=limits).check(limits)
    else:                                                    # a grid: one problem a cost class (cost_classes)
        rows, counts = classes
        sub = problems.take(rows)
        estimate_batch(sub, sub.frames(), be, every_n=False, all_n=False, families=False, limits=limits,
                       weights=counts).check(limits)
    P = len(problems)
    s_rows = np.flatnonzero(frames.is_s & ~frames.straight)
    c_rows = np.flatnonzero(~frames.is_s & ~frames.straight)
    count = np.zeros(P, np.int64)
    energy, excess = np.full(P, np.nan), np.full(P, np.nan)
    n = np.full(P, -1, np.int64)
    status = np.full(P, STATUS["ok"], np.int64)
    first_status = np.full(P, -1, np.int64)                 # the status of each problem's first row
    s_solved = np.zeros(P, np.int64)
    S_checked = None
    if hasattr(be, "s_family_cells"):
        sc, S_checked, again = s_cells(problems, frames, s_rows, be, limits)
        d = (sc.check == 0) & ~again                         # the cells the device summarised
        r = s_rows[d]
        count[r], energy[r], excess[r], n[r] = sc.count[d], sc.energy[d], sc.excess[d], sc.n[d]
        first_status[r] = sc.first_status[d]
        s_solved[s_rows] = sc.solved
        s_rows = s_rows[again]
    S, solved = solve_s(problems, frames, s_rows, be, limits)
    s_solved[s_rows] = solved
    curves = c_inputs(problems, frames, c_rows)
    if hasattr(be, "c_solve_cells"):                         # the C problems' summaries (c_cells)
        again_c = [np.zeros(0, np.int64)]
        for idx, cc in c_cells(curves, problems, frames, be, limits):
            d = cc.check == 0
            r = curves.problem[idx[d]]
            count[r], first_status[r] = cc.count[d], cc.first_status[d]
            has = cc.choice[d] >= 0
            rc = r[has]
            energy[rc] = cc.energy[d][has]
            excess[rc] = forms.c_energy_excess(cc.s[d][has], curves.N[idx[d]][has])      # as solve_c's rows
            again_c.append(idx[~d])
        curves = curves.take(np.sort(np.concatenate(again_c)))
    C, _ = solve_c(curves, be, limits)
    ok = np.flatnonzero(C["status"] == STATUS["ok"])
    pc = C["problem"][ok]
    clear = c_clear_of_collapse(C["q0"][ok], C["beta"][ok], problems.N[pc], frames.ell[pc],
                                np.maximum(np.abs(frames.ox[pc]), np.abs(frames.oy[pc])))
    collapsed_rows(C, problems, frames, ok[~clear], np.full(int(np.sum(~clear)), SHAPE_C))
    blocks, kinds = [], ([(S_checked, True)] if S_checked is not None else []) + [(S, True), (C, False)]
    for rows, on_device in kinds:
        with np.errstate(over="ignore", invalid="ignore"):         # q0 into the world frame (_to_world)
            q0 = rows["q0"] * frames.ell[rows["problem"]]
        bad = (rows["status"] == STATUS["ok"]) & ~np.isfinite(q0) & np.isfinite(rows["q0"])
        st = np.where(bad, STATUS["non_finite"], rows["status"])
        cols = dict(problem=rows["problem"], status=st, excess=rows["excess"], energy=rows["energy"],
                    n=rows["n"], chosen=rows["chosen"] if on_device else np.zeros(len(st), bool))
        cols["chosen"] = _choose(cols, P, np.full(len(st), on_device))
        blocks.append(cols)
    for b, (_, is_s) in zip(blocks, kinds):
        pr = b["problem"]
        ok = b["status"] == STATUS["ok"]
        count += np.bincount(pr[ok], minlength=P)
        c = np.flatnonzero(b["chosen"])
        energy[pr[c]], excess[pr[c]] = b["energy"][c], b["excess"][c]
        if is_s:
            n[pr[c]] = b["n"][c]
        if len(pr):
            first = np.r_[True, pr[1:] != pr[:-1]]
            first_status[pr[first]] = b["status"][first]
    lost = count == 0                                        # sweep.problem_rows
    status[lost] = np.where(first_status[lost] >= 0, first_status[lost], STATUS["no_root"])
    status[lost & frames.is_s & (s_solved == 0) & (first_status < 0)] = STATUS["no_candidate"]
    status[lost & frames.straight] = STATUS["straight_segment"]
    return dict(shape=np.where(frames.is_s, SHAPE_S, 1), count=count, energy=energy, excess=excess, n=n,
                status=status)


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
