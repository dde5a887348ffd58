"""The band of the paper's S family around theta1 = theta0, filled by the two-sided S-dLAC: the
numbers of docs/two_sided_s.md ("In the pipeline").

    python scripts/two_sided_band.py [--sweep 2000]

alpha = -1, theta0 = 30 deg, theta1 = 20..40 deg by 0.1 deg, N = 20, 39, 40, 80: how many steps
have a chosen member, how many lie in the old band (no paper member), the largest move of the
chosen member (Hausdorff) and of its energy between steps, in the window 29.5..30.5 deg, around
the old band's edges (3 steps each side) and over the whole range, for the energy and the
two_sided criteria; then the time of one sweep chunk of band problems with and without the
two-sided rows.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from explorer.model.problem import G1Problem
from explorer.pipeline import twosided
from explorer.pipeline.solve import solve_problems
from explorer.pipeline.sweep import sweep_chunk
from explorer.theory.limits import hausdorff

STEP = math.radians(0.1)


def study(N: int, criterion: str) -> str:
    deg = np.round(np.arange(20.0, 40.05, 0.1), 6)
    fams = solve_problems([G1Problem(0, 0, math.radians(30), 1, 0, math.radians(t), -1.0, N) for t in deg],
                          criterion=criterion)
    ch = [f.chosen for f in fams]
    if any(c is None for c in ch):
        return f"N = {N}: {sum(c is None for c in ch)} steps without a chosen member"
    empty = np.array([not any(s.status == "ok" and not s.two_sided for s in f.solutions) for f in fams])
    dV = np.array([hausdorff(a.vertices, b.vertices) for a, b in zip(ch[:-1], ch[1:])]) / STEP
    dE = np.abs(np.diff([c.energy for c in ch]))
    sym = (deg[:-1] >= 29.5) & (deg[1:] <= 30.5)
    near = np.zeros(len(dV), bool)
    for i in np.flatnonzero(empty[1:] != empty[:-1]):
        near[max(0, i - 3):i + 4] = True
    switch = np.array([a.n != b.n or a.two_sided != b.two_sided for a, b in zip(ch[:-1], ch[1:])])
    worst = int(np.argmax(dV))
    return (f"N = {N:>3} {criterion:>9}: {len(ch)} chosen, old band {empty.sum():>3} steps "
            f"({deg[empty].min() if empty.any() else '-'}..{deg[empty].max() if empty.any() else '-'} deg), "
            f"two-sided chosen {sum(c.two_sided for c in ch):>3}; dV/step, dE: window 29.5..30.5 "
            f"{dV[sym].max():.3f}, {dE[sym].max():.2g}; band edges {dV[near].max() if near.any() else 0:.3f}, "
            f"{dE[near].max() if near.any() else 0:.2g}; without a switch {dV[~switch].max():.3f}; "
            f"largest {dV[worst]:.2f} ({dV[worst] * STEP * N * N:.2f}/N^2) at {deg[worst]:g}..{deg[worst + 1]:g}, "
            f"dE {dE.max():.3g}")


def sweep_time(count: int) -> str:
    rng = np.random.default_rng(0)
    pbs = [G1Problem(0, 0, math.radians(30), 1, 0, math.radians(t), -1.0, int(N))
           for t, N in zip(rng.uniform(25, 36, count), rng.choice([20, 40, 80], count))]
    t = time.perf_counter()
    sweep_chunk(pbs, "numpy")
    with_rows = time.perf_counter() - t
    keep = twosided.has_smooth_s
    twosided.has_smooth_s = lambda a: np.zeros(np.shape(a), bool)
    try:
        t = time.perf_counter()
        sweep_chunk(pbs, "numpy")
        without = time.perf_counter() - t
    finally:
        twosided.has_smooth_s = keep
    return f"sweep_chunk of {count} band problems (N in 20, 40, 80): {with_rows:.2f} s, {without:.2f} s without the two-sided rows"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sweep", type=int, default=2000, help="band problems in the timed sweep (0: none)")
    args = ap.parse_args(argv)
    for criterion in ("energy", "two_sided"):
        for N in (20, 39, 40, 80):
            print(study(N, criterion), flush=True)
    if args.sweep:
        print(sweep_time(args.sweep))


if __name__ == "__main__":
    main()
