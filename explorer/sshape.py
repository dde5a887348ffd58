"""S-shaped dLAC (Sec. 7.2): candidates (problem, n) -> roots delta of (80) -> z (79) -> family."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kernels import reference as ref
from kernels.reference import STATUS, STATUS_NAMES

from .family import Rejected, Solution
from .problem import Frame, G1Problem, polyline


@dataclass
class SCandidates:
    """Structure of arrays over (problem, n); `problem` indexes the batch."""
    problem: np.ndarray
    n: np.ndarray
    N: np.ndarray
    theta0: np.ndarray
    theta1: np.ndarray
    kappa: np.ndarray
    theta_i: np.ndarray
    p: np.ndarray
    ell: np.ndarray
    status: np.ndarray

    def take(self, idx) -> "SCandidates":
        return SCandidates(**{k: getattr(self, k)[idx] for k in self.__dataclass_fields__})

    def __len__(self):
        return len(self.n)


def lemma71_range(theta0: float, theta1: float, N: int) -> tuple[float, float]:
    """Bounds of (85) on n (inclusive, real-valued)."""
    a = (theta0 + math.pi / 2) / (theta0 + theta1 + math.pi) * N
    b = theta0 / (theta0 + theta1) * N
    return (min(a, b), max(a, b))


def bound86(theta0: float, theta1: float) -> float:
    """(86): the smallest N for which an index n of inflection satisfying (85) exists."""
    if theta0 == theta1:
        return math.inf
    return math.pi / 2 * abs((theta0 + theta1) * (theta0 + theta1 + math.pi) / (theta0 - theta1))


def build_candidates(frames: list[Frame], problems: list[G1Problem]) -> SCandidates:
    """Every n in 1..N-1 of every S-shaped problem, with the constraint status of (82)-(84)."""
    cols = {k: [] for k in ("problem", "n", "N", "theta0", "theta1", "p", "ell")}
    for i, (fr, pb) in enumerate(zip(frames, problems)):
        n = np.arange(1, pb.N)
        cols["problem"].append(np.full(len(n), i))
        cols["n"].append(n)
        for key, v in (("N", pb.N), ("theta0", fr.theta0), ("theta1", fr.theta1),
                       ("p", 1.0 / pb.a), ("ell", fr.ell)):
            cols[key].append(np.full(len(n), v))
    cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in cols.items()}
    for k in ("problem", "n", "N"):
        cat[k] = cat[k].astype(np.int64)
    kappa, theta_i, status = ref.s_candidates(cat["theta0"], cat["theta1"], cat["N"], cat["n"])
    return SCandidates(kappa=kappa, theta_i=theta_i, status=status, **cat)


@dataclass
class SRoots:
    """Flat list of roots: candidate index, delta, z, energy (89), status."""
    cand: np.ndarray
    delta: np.ndarray
    z: np.ndarray
    energy: np.ndarray
    status: np.ndarray
    residual: np.ndarray


def find_roots(cands: SCandidates, backend, solve_all: bool) -> tuple[SRoots, np.ndarray]:
    """Every root delta in (0, inf) of (80) for the candidates that admit kappa > 0.

    solve_all=False solves only candidates inside (85); True also those violating (83)/(84).
    Returns the roots and, per candidate, the number of roots (-1: not solved).
    """
    solvable = (cands.status == STATUS["ok"])
    if solve_all:
        solvable |= np.isin(cands.status, (STATUS["violates_83"], STATUS["violates_84"]))
    idx = np.nonzero(solvable)[0]
    nroots = np.full(len(cands), -1)
    if len(idx) == 0:
        e = np.zeros(0)
        return SRoots(np.zeros(0, np.int64), e, e, e, np.zeros(0, np.int32), e), nroots
    c = cands.take(idx)
    args = (c.n, c.N, c.theta_i, c.kappa, c.p)
    t_lo, t_hi, certified = backend.s_tail_bounds(*args)
    lo, hi, count = backend.s_bracket_roots(*args, t_lo, t_hi)
    delta = backend.s_refine_roots(*args, lo, hi)
    nroots[idx] = count
    ci, ri = np.nonzero(np.isfinite(delta))
    d = delta[ci, ri]
    sel = c.take(ci)
    res, z, energy, st = backend.s_evaluate(d, sel.n, sel.N, sel.theta_i, sel.kappa, sel.p, sel.ell, sel.status)
    return SRoots(idx[ci], d, z, energy, st, res), nroots


MIN_SEGMENT = 1e-300       # a segment shorter than this (chord 1) is not representable: non_finite


def unit_q0_and_min(delta, n, N, theta_i, kappa, p, z):
    """q_0 and the shortest segment of S roots on the unit chord (z from (79) with l = 1): from
    z (|k - n| + delta)^p in logs where z is finite and |p| <= P_BIG (the shortest segment is
    k = 0 or N, j = max(n, N - n), for p < 0 and the inflection edge for p > 0), else from the
    scaled sums (reference.s_unit_lengths: z may be inf or 0 there)."""
    delta, p, z = (np.asarray(v, np.float64) for v in (delta, p, z))
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    J = np.maximum(n, N - n)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lz = np.log(z)
        q0 = np.exp(lz + p * np.log(n + delta))
        qmin = np.exp(lz + p * np.log(np.where(p < 0, J + delta, delta)))
    exact = np.isfinite(q0) & np.isfinite(qmin) & (q0 > 0) & (np.abs(p) <= ref.P_BIG)
    i = np.nonzero(~exact)[0]
    if len(i):
        q = ref.s_unit_lengths(delta[i], n[i], N[i], np.asarray(theta_i, np.float64)[i],
                               np.asarray(kappa, np.float64)[i], p[i])
        q0[i], qmin[i] = q[:, 0], np.nanmin(q, axis=1)
    return q0, qmin


def solution(fr: Frame, pb: G1Problem, n: int, delta: float, z: float, kappa: float,
             status: str) -> Solution | Rejected:
    """All derived quantities of one S-shaped dLAC, vertices in the world frame.

    Computed on the unit chord (scale-free quantities stay finite for any l), then scaled.
    q_k / l = w_k / g from the scaled sums (reference.s_unit_lengths): z itself may lie outside
    the float range near alpha = 1 (then inf or 0; log_z holds its log).  A curve with a
    segment below MIN_SEGMENT of the chord (or a non-finite one) cannot be represented: it is
    Rejected as non_finite (e.g. near alpha = 1 a root with delta ~ 1, whose inflection edge
    is (1 + 1/delta)^|p| times longer than its neighbours)."""
    N, a = pb.N, pb.a
    p = 1.0 / a
    k = np.arange(N + 1)
    j = np.abs(k - n)
    theta_i = fr.theta0 - n * kappa
    q1 = ref.s_unit_lengths(np.array([delta]), np.array([n]), np.array([N]), np.array([theta_i]),
                            np.array([kappa]), np.array([p]))[0]    # (78) with l = 1
    phi = theta_i + j * kappa                                    # theta_I + |k - n| kappa
    if not np.min(q1) >= MIN_SEGMENT:
        return Rejected("non_finite", int(n), float(delta))
    pts = polyline(q1, phi)
    endpoint_error = float(np.hypot(pts[-1, 0] - 1.0, pts[-1, 1])) * fr.ell
    e_direct, lam = ref.energy_direct_from_q(q1, a)
    q = q1 * fr.ell
    side = np.sign(k - n).astype(float)                          # -1 left, 0 inflection edge, +1 right
    turning = np.where(k[1:] <= n, -kappa, kappa) * fr.sign
    return Solution(
        shape="S", status=status, n=int(n), delta=float(delta), z=float(z), beta=None,
        log_z=math.log(q[n]) - p * math.log(delta) if q[n] > 0 else None,     # q_n = z delta^p (78)
        kappa=float(kappa), energy=float(ref.s_energy(delta, n, N)), energy_direct=e_direct, lam=lam,
        q=q, u=q[1:] / q[:-1], curvature=side * fr.sign * (2.0 / q) * math.tan(kappa / 2),
        turning=turning, riccati_residual=ref.riccati_residual_from_q(q1, a, n),
        endpoint_error=endpoint_error, vertices=fr.to_world(pts),
    )


def assemble(fr: Frame, pb: G1Problem, cands: SCandidates, roots: SRoots, nroots: np.ndarray, rows):
    """Solutions and rejected candidates of one problem; rows: its candidate indices."""
    sols, rejected = [], []
    by_cand: dict[int, list[int]] = {}
    for r, ci in enumerate(roots.cand):
        by_cand.setdefault(int(ci), []).append(r)
    for ci in rows:
        n = int(cands.n[ci])
        st = int(cands.status[ci])
        if nroots[ci] < 0:
            rejected.append(Rejected(STATUS_NAMES[st], n))
            continue
        if nroots[ci] == 0:
            rejected.append(Rejected("no_root", n))
            continue
        for r in by_cand.get(int(ci), []):
            rs = STATUS_NAMES[int(roots.status[r])]
            if rs in ("z_nonpositive", "non_finite"):
                rejected.append(Rejected(rs, n, float(roots.delta[r])))
                continue
            sol = solution(fr, pb, n, float(roots.delta[r]), float(roots.z[r]), float(cands.kappa[ci]), rs)
            (rejected if isinstance(sol, Rejected) else sols).append(sol)
    return sols, rejected
