"""S-shaped dLAC (Sec. 7.2): one member (n, delta, z) in full: q_k (78), u_k, curvature, vertices."""
from __future__ import annotations

import math

import numpy as np

from ..model import forms
from ..model.family import Rejected, Solution, z_value
from ..model.problem import Frame, G1Problem, representable


MIN_SEGMENT = forms.MIN_SEGMENT   # a segment shorter than this (chord 1) is not representable: non_finite


def s_log_z(q0, n, delta, p):
    """log z from q_0 = z (n + delta)^p (78), in logs (z itself may over- or underflow near
    alpha = 1 while q_0 is exact); NaN where q_0 is not positive.  Arrays or scalars."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log(q0) - p * np.log(n + np.asarray(delta, float))


def solution(fr: Frame, pb: G1Problem, n: int, delta: float, z: float, kappa: float,
             status: str) -> Solution | Rejected:
    """All derived quantities of one S-shaped dLAC, vertices in the world frame.

    Computed on the unit chord (scale-free quantities stay finite for any l), then scaled.
    q_k / l = w_k / g from the scaled sums (reference.s_unit_lengths): z itself may lie outside
    the float range near alpha = 1 (then z is None, z_note says why and log_z holds its log).  A curve with a
    segment below MIN_SEGMENT of the chord (or a non-finite one) cannot be represented: it is
    Rejected as non_finite (e.g. near alpha = 1 a root with delta ~ 1, whose inflection edge
    is (1 + 1/delta)^|p| times longer than its neighbours), and so is one whose consecutive
    world vertices round to one point (explorer.model.problem.representable; the rows flag
    those first, explorer.pipeline.solve.collapsed_rows)."""
    N, a, p = pb.N, pb.a, pb.p
    k = np.arange(N + 1)
    j = np.abs(k - n)
    theta_i = fr.theta0 - n * kappa
    q1 = forms.s_unit_lengths(np.array([delta]), np.array([n]), np.array([N]), np.array([theta_i]),
                            np.array([kappa]), np.array([p]))[0]    # (78) with l = 1
    phi = theta_i + j * kappa                                    # theta_I + |k - n| kappa
    if not np.min(q1) >= MIN_SEGMENT:
        return Rejected("non_finite", int(n), float(delta))
    pts = forms.polyline(q1, phi)
    q = q1 * fr.ell
    vertices = fr.to_world(pts)
    if not representable(q, vertices):                          # a segment collapses in the world frame
        return Rejected("non_finite", int(n), float(delta))
    endpoint_error = float(np.hypot(pts[-1, 0] - 1.0, pts[-1, 1])) * fr.ell
    e_direct, lam = forms.energy_direct_from_q(q1, a)
    log_z = float(s_log_z(q[0], n, delta, p))                  # q_0 = z (n + delta)^p (78)
    zv, note = z_value(float(z), log_z)
    side = np.sign(k - n).astype(float)                          # -1 left, 0 inflection edge, +1 right
    turning = np.where(k[1:] <= n, -kappa, kappa) * fr.sign
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):   # inf: non_finite (families)
        return Solution(
            shape="S", status=status, n=int(n), delta=float(delta), z=zv, z_note=note, beta=None, log_z=log_z,
            kappa=float(kappa), energy=float(forms.s_energy(delta, n, N)), energy_direct=e_direct, lam=lam,
            q=q, u=q[1:] / q[:-1], curvature=side * fr.sign * (2.0 / q) * math.tan(kappa / 2),
            turning=turning, riccati_residual=forms.riccati_residual_from_q(q1, a, n),
            endpoint_error=endpoint_error, vertices=vertices,
        )
