"""dLAC -> LAC as N grows: the convergence studies (scripts/convergence.py, docs/convergence.md),
measured on families solved by the pipeline; distances and limits in explorer.theory.limits."""
from __future__ import annotations

import math

import numpy as np

from ..model.errors import DLACError
from ..model.problem import G1Problem
from ..pipeline.solve import solve_problems
from ..theory.lacg1 import principal, solve_c
from ..theory.limits import SMOOTH_SAMPLES, equal_radius_biarc, hausdorff, member_distances, smooth_s_in_window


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
