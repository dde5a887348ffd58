"""C-shaped dLAC (Sec. 7.1): one member at a root s = a log(beta) of (72) in full: (q_k)^a linear
in k (74), q_0 from (71), u_k, curvature, vertices."""
from __future__ import annotations

import math

import numpy as np

from ..model import forms
from ..model.family import Rejected, Solution
from ..model.problem import Frame, G1Problem, representable
from .candidates import c_kappa

MIN_SEGMENT = forms.MIN_SEGMENT   # a shorter segment (chord 1) is non_finite


def solution(fr: Frame, pb: G1Problem, s: float) -> Solution | Rejected:
    N, a = pb.N, pb.a
    kappa = c_kappa(fr.theta0, fr.theta1, N)
    q1, q0 = forms.c_segment_lengths(np.array([s]), np.array([1.0]), np.array([N]),
                                  np.array([fr.theta0]), np.array([kappa]), np.array([a]))
    q1, q0 = q1[0], float(q0[0])                                  # unit chord, then scaled
    q = q1 * fr.ell
    beta = math.exp(s / a) if abs(s / a) < 700 else math.inf
    if not q0 > 0:
        return Rejected("q0_nonpositive", None, None)
    if not (np.all(np.isfinite(q)) and np.min(q1) >= MIN_SEGMENT and math.isfinite(beta)):
        return Rejected("non_finite", None, None)
    phi = fr.theta0 - np.arange(N + 1) * kappa
    pts = forms.polyline(q1, phi)
    vertices = fr.to_world(pts)
    if not representable(q, vertices):                          # a segment collapses in the world frame
        return Rejected("non_finite", None, None)
    e_direct, lam = forms.energy_direct_from_q(q1, a)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):   # inf: non_finite (families)
        return Solution(
            shape="C", status="ok", n=None, delta=None, z=None, beta=beta, kappa=float(kappa),
            energy=float(forms.c_energy(s, N)), energy_direct=e_direct, lam=lam,
            q=q, u=q[1:] / q[:-1], curvature=-fr.sign * (2.0 / q) * math.tan(kappa / 2),
            turning=np.full(N, -kappa * fr.sign), riccati_residual=forms.riccati_residual_from_q(q1, a),
            endpoint_error=float(np.hypot(pts[-1, 0] - 1.0, pts[-1, 1])) * fr.ell, vertices=vertices,
        )
