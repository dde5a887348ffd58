"""Sweeps from a notebook: numpy arrays of theta0, theta1, alpha and N in, an Arrow table out.

    t = explorer.sweep(np.radians(np.arange(10, 81, 10))[:, None], np.radians([-60, -30, 15, 45]),
                       alpha=-2/3, N=24)
    df = t.to_pandas()                                   # where pandas is installed
    ok = t.filter(t["chosen"])                           # the chosen dLAC of each problem

The arguments broadcast together (numpy rules); the problems are their elements in C order
(the last axis varying fastest, as a scene's [sweep]).  Angles in radians, as explorer.solve.
The table is that of `dlac sweep` (explorer.pipeline.sweep.FAMILY_SCHEMA: one row per member,
`chosen` marking the choice of each problem, a row with `reason` for a problem without a
feasible member), made by the same code (explorer.pipeline.sweep.sweep, in the same chunks),
with the same provenance metadata; `problem` numbers the problems from 0.

criterion="energy" is the sweep's own choice (minimum (87)/(89), end of Sec. 7.2);
criterion="limit" moves `chosen` to the member nearest the smooth LAC of the same data
(explorer.pipeline.choose), found on the Family objects of the problems (slower: a smooth LAC
per problem); "two_sided" to the two-sided S-dLAC (docs/two_sided_s.md).  Both keep every
problem's two-sided row (solve_batch two_sided="always"), which "energy" keeps only where it is
chosen.
"""
from __future__ import annotations

import numpy as np
import pyarrow as pa

from kernels import get_backend
from kernels.status import STATUS

from .model.errors import InputError
from .model.problems import Problems
from .pipeline.choose import ALWAYS_TWO_SIDED, CRITERIA
from .pipeline.limits import Limits
from .pipeline.solve import solve_problems
from .pipeline.sweep import FAMILY_SCHEMA, sweep as run_sweep, sweep_estimate, sweep_metadata, sweep_plan


def problems_of(theta0, theta1, alpha, N, start=(0.0, 0.0), end=(1.0, 0.0)) -> Problems:
    """The problems of the broadcast arguments, flattened in C order."""
    try:
        x0, y0 = (np.asarray(v, float) for v in start)
        x1, y1 = (np.asarray(v, float) for v in end)
        cols = np.broadcast_arrays(*(np.asarray(v) for v in (x0, y0, theta0, x1, y1, theta1, alpha, N)))
    except (TypeError, ValueError) as e:
        raise InputError(f"sweep: theta0, theta1, alpha, N, start and end must broadcast together ({e})") from None
    names = ("x0", "y0", "theta0", "x1", "y1", "theta1", "alpha", "N")
    return Problems.of(**{k: np.ravel(v) for k, v in zip(names, cols)})


def sweep(theta0, theta1, alpha, N, start=(0.0, 0.0), end=(1.0, 0.0), backend="auto", criterion: str = "energy",
          *, all_n: bool = False, limits: Limits = Limits()) -> pa.Table:
    """The family table of every problem of the broadcast arguments (module docstring).

    Args:
        theta0, theta1: the tangent angles at the start and the end (radians), arrays that
            broadcast with alpha and N.
        alpha, N: the shape parameter and the interior vertex count, numbers or arrays.
        start, end: the end points (x, y), each broadcasting the same way; (0, 0) and (1, 0).
        backend: a backend id ("auto": the fastest here) or a backend object.
        criterion: "energy" (the sweep's own choice) or "limit" (module docstring).
        all_n: every candidate n of (82), not only those of Lemma 7.1's window.
        limits: explorer.pipeline.limits.Limits, checked before any solve.

    Returns:
        A pyarrow.Table of explorer.pipeline.sweep.FAMILY_SCHEMA: one row per member (or per
        problem without one, with its `reason`), `problem` numbering the problems from 0 in C
        order, `chosen` marking each problem's choice; the sweep's provenance as its metadata.

    Raises:
        InputError: arguments that do not broadcast, an invalid problem, an unknown criterion.
        LimitError: the sweep's memory or work beyond `limits`.
        BackendError: an unknown backend id or a device that does not start.

    Example:
        >>> import numpy as np, explorer
        >>> t = explorer.sweep(np.radians([30, 60]), np.radians(-30), alpha=-2/3, N=24, backend="numpy")
        >>> t.column("problem").to_pylist(), t.filter(t["chosen"]).column("shape").to_pylist()
        ([0, 1], ['C', 'C'])
    """
    if criterion not in CRITERIA:
        raise InputError(f"unknown choice criterion {criterion!r}; known: {', '.join(sorted(CRITERIA))}")
    problems = problems_of(theta0, theta1, alpha, N, start, end)
    be = get_backend(backend) if isinstance(backend, str) else backend
    chunks = sweep_plan(problems, be, all_n=all_n, limits=limits)            # as explorer.io.parquet.write_sweep
    sweep_estimate(problems, be, all_n=all_n, limits=limits, chunks=chunks).check(limits)
    mode = "always" if criterion in ALWAYS_TWO_SIDED else "auto"              # the rows the criterion measures
    parts = [fam for fam, _, _ in run_sweep(problems, be, all_n=all_n, limits=limits, check=False, chunks=chunks,
                                            two_sided=mode)]
    table = pa.concat_tables(parts) if parts else FAMILY_SCHEMA.empty_table()
    if criterion != "energy":
        table = rechoose(table, problems, be, criterion, all_n, limits)
    return table.replace_schema_metadata(sweep_metadata(be, table="family", problems=len(problems), all_n=all_n))


def rechoose(table: pa.Table, problems: Problems, backend, criterion: str, all_n: bool, limits: Limits) -> pa.Table:
    """`chosen` moved to the member `criterion` picks on each problem's Family: the ok row of
    the same problem with the same n (S) and the nearest delta (S) or beta (C)."""
    problem = table.column("problem").to_numpy()
    ok = np.asarray(table.column("status").combine_chunks().indices) == STATUS["ok"]
    n = table.column("n").to_numpy(zero_copy_only=False)
    delta = table.column("delta").to_numpy(zero_copy_only=False)
    beta = table.column("beta").to_numpy(zero_copy_only=False)
    two = table.column("two_sided").to_numpy(zero_copy_only=False)
    chosen = np.zeros(table.num_rows, bool)
    with_ok = np.unique(problem[ok])
    if len(with_ok):
        fams = solve_problems(problems.take(with_ok), backend=backend, all_n=all_n, criterion=criterion, limits=limits)
        for p, fam in zip(with_ok, fams):
            s = fam.chosen
            if s is None:
                continue
            rows = np.flatnonzero((problem == p) & ok & (two == s.two_sided) & ((n == s.n) if s.n is not None else True))
            if not len(rows):
                continue
            value, col = (s.delta, delta) if s.delta is not None else (s.beta, beta) if s.beta is not None else (None, None)
            best = rows[int(np.argmin(np.abs(col[rows] - value)))] if value is not None else rows[0]
            chosen[best] = True
    i = table.schema.get_field_index("chosen")
    return table.set_column(i, "chosen", pa.array(chosen, pa.bool_()))
