"""C-shaped dLAC (Sec. 7.1): (q_k)^a linear in k (74), beta from (72), q_0 from (71)."""
from __future__ import annotations

import math

import numpy as np

from kernels import reference as ref

from .family import Rejected, Solution
from .problem import Frame, G1Problem, polyline

MIN_SEGMENT = 1e-300       # explorer.sshape.MIN_SEGMENT: a shorter segment (chord 1) is non_finite


def c_kappa(fr: Frame, N: int) -> float:
    """Turning angle theta2/N with theta2 = theta0 - theta1 (segment k at theta0 - k kappa)."""
    return (fr.theta0 - fr.theta1) / N


def find_roots(frames: list[Frame], problems: list[G1Problem], backend):
    """All roots s = a log(beta) of (72) per problem; returns s (B, R) and counts (B,)."""
    N = np.array([pb.N for pb in problems], np.int64)
    a = np.array([pb.a for pb in problems])
    theta0 = np.array([fr.theta0 for fr in frames])
    kappa = np.array([c_kappa(fr, pb.N) for fr, pb in zip(frames, problems)])
    lo, hi, count = backend.c_bracket_roots(N, theta0, kappa, a)
    return backend.c_refine_roots(N, theta0, kappa, a, lo, hi), count


def solution(fr: Frame, pb: G1Problem, s: float) -> Solution | Rejected:
    N, a = pb.N, pb.a
    kappa = c_kappa(fr, N)
    q1, q0 = ref.c_segment_lengths(np.array([s]), np.array([1.0]), np.array([N]),
                                  np.array([fr.theta0]), np.array([kappa]), np.array([a]))
    q1, q0 = q1[0], float(q0[0])                                  # unit chord, then scaled
    q = q1 * fr.ell
    beta = math.exp(s / a) if abs(s / a) < 700 else math.inf
    if not q0 > 0:
        return Rejected("q0_nonpositive", None, None)
    if not (np.all(np.isfinite(q)) and np.min(q1) >= MIN_SEGMENT and math.isfinite(beta)):
        return Rejected("non_finite", None, None)
    phi = fr.theta0 - np.arange(N + 1) * kappa
    pts = polyline(q1, phi)
    e_direct, lam = ref.energy_direct_from_q(q1, a)
    return Solution(
        shape="C", status="ok", n=None, delta=None, z=None, beta=beta, kappa=float(kappa),
        energy=float(ref.c_energy(s, N)), energy_direct=e_direct, lam=lam,
        q=q, u=q[1:] / q[:-1], curvature=-fr.sign * (2.0 / q) * math.tan(kappa / 2),
        turning=np.full(N, -kappa * fr.sign), riccati_residual=ref.riccati_residual_from_q(q1, a),
        endpoint_error=float(np.hypot(pts[-1, 0] - 1.0, pts[-1, 1])) * fr.ell, vertices=fr.to_world(pts),
    )
