"""Typed results: one Solution per dLAC, a Family per G1 problem."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .problem import Frame, G1Problem, alpha_text


@dataclass(frozen=True)
class Solution:
    shape: str                      # "C" or "S"
    status: str                     # "ok", or the violated constraint for flagged S members
    n: int | None                   # inflection edge (S)
    delta: float | None             # (78), S
    z: float | None                 # (78)-(79), S, paper frame with l = |end - start|
    beta: float | None              # q_N / q_0, C
    kappa: float                    # turning angle, > 0 (82) or theta2/N
    energy: float                   # closed form: (89) for S, its C analogue for C
    energy_direct: float            # direct sum (87) with lambda from (92)
    lam: float                      # lambda of (88)
    q: np.ndarray                   # segment lengths q_0..q_N
    u: np.ndarray                   # u_k = q_{k+1}/q_k, k = 0..N-1
    curvature: np.ndarray           # signed (2/q_k) tan(kappa/2) (Remark 5.1), 0 on the inflection edge
    turning: np.ndarray             # signed turning angle at vertices 1..N, world orientation
    riccati_residual: np.ndarray    # (91)/(53) residual at k = 1..N-1 (target 2(1+d)/d at k = n)
    endpoint_error: float           # |gamma_{N+1} - end|
    vertices: np.ndarray            # (N + 2, 2), world frame
    ratio: float | None = None      # alpha = 1, S: q_{k+1}/q_k right of the inflection edge
    log_z: float | None = None      # S: log z; z is inf or 0 where it lies outside the float range

    def is_finite(self) -> bool:
        scalars = [self.kappa, self.energy, self.energy_direct, self.lam, self.endpoint_error]
        arrays = [self.q, self.u, self.curvature, self.turning, self.riccati_residual, self.vertices]
        return all(np.isfinite(v) for v in scalars) and all(np.all(np.isfinite(a)) for a in arrays)

    def to_dict(self) -> dict:
        return {
            "n": self.n, "delta": self.delta, "z": self.z if self.z is None or 0 < self.z < math.inf else None,
            "log_z": self.log_z, "beta": self.beta,
            "ratio": self.ratio, "kappa": self.kappa, "energy": self.energy, "energy_direct": self.energy_direct,
            "status": self.status, "vertices": self.vertices.tolist(),
        }


@dataclass(frozen=True)
class Rejected:
    """A candidate that gave no curve: n (S) or a root (C) and the named reason."""
    status: str
    n: int | None = None
    delta: float | None = None


@dataclass
class Family:
    problem: G1Problem
    frame: Frame
    solutions: list[Solution]
    rejected: list[Rejected]
    choice: int | None = None
    criterion: str = "energy"
    n_range: tuple[float, float] | None = None      # Lemma 7.1 (85), S
    bound_86: float | None = None                    # (86), S
    notes: list[str] = field(default_factory=list)

    @property
    def shape(self) -> str:
        return self.frame.shape

    @property
    def chosen(self) -> Solution | None:
        return None if self.choice is None else self.solutions[self.choice]

    def status_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for s in self.solutions:
            counts[s.status] = counts.get(s.status, 0) + 1
        for r in self.rejected:
            counts[r.status] = counts.get(r.status, 0) + 1
        return counts

    def reason(self) -> str | None:
        """Why the family has no feasible member (None when it has one)."""
        if any(s.status == "ok" for s in self.solutions):
            return None
        counts = ", ".join(f"{v} {k}" for k, v in sorted(self.status_counts().items()))
        pb = self.problem
        if self.shape == "S":
            lo, hi = self.n_range
            msg = (f"no feasible S-shaped dLAC for N = {pb.N}, alpha = {alpha_text(pb.alpha)}: "
                   f"Lemma 7.1 (85) allows {lo:.3f} <= n <= {hi:.3f}")
            if self.frame.theta0 == self.frame.theta1:
                msg += "; theta0 = theta1 makes kappa (82) vanish for every n != N/2"
            elif self.bound_86 is not None and pb.N < self.bound_86:
                msg += f"; (86) needs N >= {self.bound_86:.2f}"
            return msg + (f" (candidates: {counts})" if counts else "")
        msg = f"no C-shaped dLAC for N = {pb.N}, alpha = {alpha_text(pb.alpha)} ({counts or 'no root of (72)'})"
        if self.frame.theta0 == 0.0 or self.frame.theta1 == 0.0:
            msg += ("; a tangent lies along the chord: a curve without inflection cannot start or end "
                    "that way, and an S-shaped one needs both tangents on one side of the chord")
        return msg

    def to_dict(self) -> dict:
        return {
            "shape": self.shape, "alpha": self.problem.alpha, "N": self.problem.N,
            "name": self.problem.name or None,
            "solutions": [s.to_dict() for s in self.solutions],
            "choice": self.choice,
            "criterion": self.criterion,
            "rejected": [{"n": r.n, "delta": r.delta, "status": r.status} for r in self.rejected],
            "reason": self.reason(),
            "lemma71_range": list(self.n_range) if self.n_range else None,
            "bound_86": self.bound_86 if self.bound_86 is None or self.bound_86 < float("inf") else None,
            "notes": self.notes,
        }
