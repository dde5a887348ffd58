"""dLAC -> LAC as N grows: distances and the limit-consistent member.

Distances are Hausdorff distances between polylines (the dLAC's, and the smooth curve sampled
at SMOOTH_SAMPLES points uniform in arc length: chords within h^2 k / 8 ~ 1e-8 of the curve),
exact point-to-segment distances on the segments next to the nearest sample points.

Limits of the S family (Sec. 7.2).  Member (n, delta) turns n kappa before the inflection
edge, and its curvature radius is q_k = z (|k - n| + delta)^(1/a): in the continuum the offset
eps = delta kappa separates the two branches' singular points.
  * The smooth LAC with an inflection (76)/(77) is eps = 0 with no straight piece; the member
    whose n kappa is nearest its psi_L = theta0 - theta_I converges to it (`limit_member`).
  * Members of large delta tend to two LAC arcs with a curvature jump at the joint; delta -> inf
    is the equal-radius biarc (q constant on both sides; `equal_radius_biarc`), whose energy
    (89) is the least, 2N.  The minimum-energy member of Sec. 7.2 approaches it.
  * Members of small delta (alpha < 1) keep a long straight inflection edge.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..model.errors import DLACError, InputError
from .lacg1 import SmoothLAC, principal, solve_c, solve_s

SMOOTH_SAMPLES = 8001
HAUSDORFF_SAMPLES = 4000


def densify(V: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along a polyline at most `spacing` apart, and the segment each lies on."""
    V = np.asarray(V, float)
    seg = np.diff(V, axis=0)
    m = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing).astype(int))
    owner = np.repeat(np.arange(len(seg)), m)
    start = np.repeat(np.cumsum(m) - m, m)
    frac = (np.arange(len(owner)) - start) / np.repeat(m, m)
    pts = V[owner] + frac[:, None] * seg[owner]
    return np.vstack([pts, V[-1:]]), np.concatenate([owner, [len(seg) - 1]])


def distance_to_polyline(P: np.ndarray, V: np.ndarray, spacing: float, k: int = 3) -> np.ndarray:
    """Distance from each point of P to the polyline V: exact on the segments owning the k
    nearest densified points and their predecessors."""
    pts, owner = densify(V, spacing)
    _, idx = cKDTree(pts).query(P, k=min(k, len(pts)))
    idx = idx.reshape(len(P), -1)
    best = np.full(len(P), np.inf)
    for j in range(idx.shape[1]):
        for s in (owner[idx[:, j]], np.maximum(owner[idx[:, j]] - 1, 0)):
            A, B = V[s], V[s + 1]
            AB = B - A
            t = np.clip(np.sum((P - A) * AB, 1) / np.maximum(np.sum(AB * AB, 1), 1e-300), 0.0, 1.0)
            best = np.minimum(best, np.hypot(*(P - (A + t[:, None] * AB)).T))
    return best


def hausdorff(V: np.ndarray, W: np.ndarray, samples: int = HAUSDORFF_SAMPLES) -> float:
    """Hausdorff distance between two polylines, each sampled every h = (shorter length) /
    samples; the maximum of the distance along a sampled segment is found to O(h^2 k)."""
    V, W = np.asarray(V, float), np.asarray(W, float)
    # on the scale of the curves (chords of 1e300 or 1e-300: no overflow, no spacing floor)
    origin = V[0]
    scale = float(max(np.max(np.abs(V - origin)), np.max(np.abs(W - origin))))
    if scale > 0 and np.isfinite(scale) and scale != 1.0:
        return scale * hausdorff((V - origin) / scale, (W - origin) / scale, samples)
    length = min(np.sum(np.hypot(*np.diff(X, axis=0).T)) for X in (V, W))
    spacing = max(1e-15, length / samples)
    Vd, _ = densify(V, spacing)
    Wd, _ = densify(W, spacing)
    return float(max(distance_to_polyline(Vd, W, spacing).max(), distance_to_polyline(Wd, V, spacing).max()))


def fit_rate(N, err) -> float:
    """Least-squares slope p of log err = c - p log N."""
    return float(-np.polyfit(np.log(np.asarray(N, float)), np.log(np.asarray(err, float)), 1)[0])


# ------------------------------------------------------------------------------------------
# smooth references
# ------------------------------------------------------------------------------------------

def smooth_s_in_window(problem) -> SmoothLAC | None:
    """The smooth S-LAC (clockwise first) with theta_I in [-pi/2, 0], the smooth (83)/(84);
    None where none exists (DLACError for 0 <= alpha <= 1)."""
    sols = [s for s in solve_s(problem) if -math.pi / 2 - 1e-12 <= s.theta_i <= 1e-12]
    return max(sols, key=lambda s: s.theta_i) if sols else None


def smooth_reference(problem) -> SmoothLAC | None:
    """The smooth LAC a family of `problem`'s shape class converges to (None if none)."""
    if problem.frame().shape == "C":
        return principal(solve_c(problem))
    return smooth_s_in_window(problem)


def equal_radius_biarc(problem, count: int = 2001) -> np.ndarray:
    """The delta -> inf limit of the S family: two circular arcs of one radius R, turning
    -psi_L then +psi_R; closure gives cos(theta_I) = (cos theta0 + cos theta1)/2."""
    fr = problem.frame()
    if fr.shape != "S":
        raise InputError("the equal-radius biarc is the limit of S-shaped families only")
    ti = -math.acos(0.5 * (math.cos(fr.theta0) + math.cos(fr.theta1)))
    PL, PR = fr.theta0 - ti, fr.theta1 - ti
    arc = lambda P: (np.exp(1j * P) - 1.0) / 1j                        # int_0^P e^{i psi}  # noqa: E731
    R = fr.ell / (np.exp(1j * ti) * (arc(PL) + arc(PR))).real
    L = R * (PL + PR)
    s = np.linspace(0.0, L, count)
    psi = np.where(s <= R * PL, PL - s / R, s / R - PL)
    w = R * np.exp(1j * ti) * np.where(s <= R * PL, arc(PL) - arc(psi), arc(PL) + arc(psi))
    return fr.to_world(np.stack([w.real, w.imag], -1) / fr.ell)


# ------------------------------------------------------------------------------------------
# the limit-consistent member
# ------------------------------------------------------------------------------------------

def member_distances(family, reference: np.ndarray, feasible_only: bool = True) -> np.ndarray:
    """Hausdorff distance of every member to a reference polyline (inf for skipped members)."""
    return np.array([hausdorff(s.vertices, reference) if (s.status == "ok" or not feasible_only)
                     else math.inf for s in family.solutions])


def limit_member(family, candidates: int = 3) -> tuple[int | None, str | None]:
    """(index of the feasible member nearest (Hausdorff) the smooth LAC of the same G1 problem,
    or None; why not).  S: only the `candidates` members whose turning n kappa before the
    inflection edge is nearest the smooth psi_L are measured (the nearest one was the limit
    member in every case of the convergence study with N >= 40)."""
    ok = [i for i, s in enumerate(family.solutions) if s.status == "ok"]
    if not ok:
        return None, None
    try:
        ref = smooth_reference(family.problem)
    except DLACError as e:
        return None, f"no limit-consistent member: {e}"
    if ref is None:
        kind = ("C-shaped LAC" if family.shape == "C"
                else "S-shaped LAC with theta_I in [-pi/2, 0] (the smooth (83)/(84))")
        return None, f"no limit-consistent member: no smooth {kind} solves this G1 problem"
    if family.shape == "S":
        psi = ref.turns[0]
        ok = sorted(ok, key=lambda i: abs(family.solutions[i].n * family.solutions[i].kappa - psi))[:candidates]
    R = ref.points(SMOOTH_SAMPLES)
    d = [hausdorff(family.solutions[i].vertices, R) for i in ok]
    return ok[int(np.argmin(d))], None
