"""S-shaped dLAC (Sec. 7.2): one member (n, delta, z) in full: q_k (78), u_k, curvature, vertices."""
from __future__ import annotations

import math

import numpy as np

from kernels import reference as ref

from ..model.family import Solution
from ..model.problem import Frame, G1Problem, polyline


def solution(fr: Frame, pb: G1Problem, n: int, delta: float, z: float, kappa: float, status: str) -> Solution:
    """All derived quantities of one S-shaped dLAC, vertices in the world frame.

    Computed on the unit chord (scale-free quantities stay finite for any l), then scaled."""
    N, a = pb.N, pb.a
    p = 1.0 / a
    k = np.arange(N + 1)
    j = np.abs(k - n)
    q1 = (z / fr.ell) * (j + delta) ** p                         # (78) with l = 1
    phi = (fr.theta0 - n * kappa) + j * kappa                    # theta_I + |k - n| kappa
    pts = polyline(q1, phi)
    endpoint_error = float(np.hypot(pts[-1, 0] - 1.0, pts[-1, 1])) * fr.ell
    e_direct, lam = ref.energy_direct_from_q(q1, a)
    q = q1 * fr.ell
    side = np.sign(k - n).astype(float)                          # -1 left, 0 inflection edge, +1 right
    turning = np.where(k[1:] <= n, -kappa, kappa) * fr.sign
    return Solution(
        shape="S", status=status, n=int(n), delta=float(delta), z=float(z), beta=None,
        kappa=float(kappa), energy=float(ref.s_energy(delta, n, N)), energy_direct=e_direct, lam=lam,
        q=q, u=q[1:] / q[:-1], curvature=side * fr.sign * (2.0 / q) * math.tan(kappa / 2),
        turning=turning, riccati_residual=ref.riccati_residual_from_q(q1, a, n),
        endpoint_error=endpoint_error, vertices=fr.to_world(pts),
    )
