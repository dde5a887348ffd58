"""dLAC -> LAC as N grows: the convergence studies (scripts/convergence.py, docs/convergence.md),
measured on families solved by the pipeline; distances and limits in explorer.theory.limits."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..model.errors import DLACError
from ..model.problem import G1Problem
from ..pipeline.solve import solve_problems
from ..theory.lacg1 import principal, solve_c
from ..theory.limits import (SMOOTH_SAMPLES, equal_radius_biarc, hausdorff, limit_member, member_distances,
                             smooth_s_in_window)


# ------------------------------------------------------------------------------------------
# studies
# ------------------------------------------------------------------------------------------

def _problem(alpha, theta0, theta1, N):
    return G1Problem(0.0, 0.0, theta0, 1.0, 0.0, theta1, float(alpha), int(N))


def c_study(alpha: float, theta0: float, theta1: float, Ns) -> list[dict]:
    """C-shaped: per N, the Hausdorff distance H to the smooth LAC of the same data, H_shift to
    the LAC with end tangents theta0 + kappa/2, theta1 - kappa/2, and the errors of
    b = log(q_N/q_0) and of the length."""
    ref = principal(solve_c(_problem(alpha, theta0, theta1, 10)))
    if ref is None:
        raise DLACError(f"no smooth C-shaped LAC for alpha = {alpha:g} and these tangents")
    R = ref.points(SMOOTH_SAMPLES)
    rows = []
    for N, fam in zip(Ns, solve_problems([_problem(alpha, theta0, theta1, N) for N in Ns])):
        s = fam.chosen
        shifted = principal(solve_c(_problem(alpha, theta0 + s.kappa / 2, theta1 - s.kappa / 2, N)))
        rows.append({"N": N, "H": hausdorff(s.vertices, R),
                     "H_shift": hausdorff(s.vertices, shifted.points(SMOOTH_SAMPLES)),
                     "b": abs(math.log(s.beta) - ref.b), "length": abs(float(np.sum(s.q)) - ref.length)})
    return rows


def s_study(alpha: float, theta0: float, theta1: float, Ns) -> list[dict]:
    """S-shaped: per N, the limit member (nearest the smooth S-LAC), the minimum-energy member,
    their distances to the smooth LAC and the min-energy member's distance to the biarc."""
    pb = _problem(alpha, theta0, theta1, 10)
    try:
        ref = smooth_s_in_window(pb)
    except DLACError:
        ref = None
    R = None if ref is None else ref.points(SMOOTH_SAMPLES)
    B = equal_radius_biarc(pb, SMOOTH_SAMPLES)
    rows = []
    for N, fam in zip(Ns, solve_problems([_problem(alpha, theta0, theta1, N) for N in Ns])):
        e = fam.choice
        row = {"N": N, "members": sum(s.status == "ok" for s in fam.solutions),
               "energy_member": e, "energy_n": fam.chosen.n, "energy_delta": fam.chosen.delta,
               "H_energy_biarc": hausdorff(fam.chosen.vertices, B)}
        if R is not None:
            d = member_distances(fam, R)
            i = int(np.argmin(d))
            s = fam.solutions[i]
            turn = [abs(t.n * t.kappa - ref.turns[0]) if t.status == "ok" else math.inf
                    for t in fam.solutions]
            row.update({"limit_member": i, "turn_nearest": int(np.argmin(turn)), "limit_n": s.n, "limit_delta": s.delta,
                        "turn_error": s.n * s.kappa - ref.turns[0],
                        "H_limit": float(d[i]), "H_energy": float(d[e]),
                        "energy_rank_of_limit": int(np.sum([t.energy < s.energy for t in fam.solutions
                                                            if t.status == "ok"]))})
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------------------
# distance to the continuous LAC by criterion (issue 26 item 3, docs/convergence.md)
# ------------------------------------------------------------------------------------------

CRITERIA = ("energy", "limit_paper", "limit", "two_sided")   # limit_paper: limit over the paper's members


def reference_polyline(pb: G1Problem, samples: int = SMOOTH_SAMPLES) -> tuple[np.ndarray, str]:
    """The continuous LAC of the data as a polyline, and its source: pyclothoids' G1Hermite
    clothoid at alpha = -1 (where installed), else explorer.theory's smooth LAC of the data's
    shape class (C: solve_c; S, or inflecting C data: the S-LAC with theta_I in [-pi/2, 0])."""
    if pb.alpha == -1.0:
        try:
            from pyclothoids import Clothoid
        except ImportError:
            pass
        else:
            c = Clothoid.G1Hermite(pb.x0, pb.y0, pb.theta0, pb.x1, pb.y1, pb.theta1)
            return np.stack(c.SampleXY(samples), 1), "pyclothoids"
    ref = principal(solve_c(pb)) if pb.frame().shape == "C" else None
    if ref is None:
        ref = smooth_s_in_window(pb)
    if ref is None:
        raise DLACError(f"no smooth LAC for alpha = {pb.alpha:g} and these tangents")
    return ref.points(samples), "explorer.theory"


def criteria_study(alpha: float, theta0: float, theta1: float, Ns, criteria=CRITERIA) -> dict:
    """Per criterion, per N: the Hausdorff distance of the chosen member to the continuous LAC
    (reference_polyline) and whether it is two-sided; {"reference": source, criterion: [rows]}."""
    R, source = reference_polyline(_problem(alpha, theta0, theta1, 10))
    out: dict = {"reference": source}
    for crit in criteria:
        paper = crit == "limit_paper"           # the limit criterion over the paper's members only
        fams = solve_problems([_problem(alpha, theta0, theta1, N) for N in Ns], criterion="limit" if paper else crit)
        rows = []
        for N, f in zip(Ns, fams):
            if paper:
                f = dataclasses.replace(f, solutions=[s for s in f.solutions if not s.two_sided], notes=[])
                f.choice = limit_member(f)[0]
            rows.append({"N": N, "H": hausdorff(f.chosen.vertices, R) if f.chosen is not None else math.nan,
                         "two_sided": bool(f.chosen is not None and f.chosen.two_sided),
                         "n": None if f.chosen is None else f.chosen.n})
        out[crit] = rows
    return out


def monotone(rows) -> bool:
    """The distance falls at every step of N."""
    H = [r["H"] for r in rows]
    return all(b < a for a, b in zip(H[:-1], H[1:]))
