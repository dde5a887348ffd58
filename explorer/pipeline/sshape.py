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


def solutions(fr: Frame, pb: G1Problem, n, delta, z, kappa, status, finite_out: list | None = None) -> list:
    """solution() of every root of one problem at once (arrays n, delta, z, kappa, status names
    of its M roots): the same Solution / Rejected objects, bit for bit, with the (M, N + 1)
    arrays of (78), (73), (87) and (91) built in one pass instead of one member at a time (the
    viewer re-solves a family of tens of members every frame).  Every operation is elementwise
    or runs along a row in index order (reference.row_sum, cumsum), so a row's bits do not
    depend on the others.  finite_out: a list that gets Solution.is_finite() of each Solution
    made, in order (computed on the arrays at once; families() need not ask each member)."""
    n = np.asarray(n, np.int64)
    M = len(n)
    if M == 0:
        return []
    N, a = pb.N, pb.a
    p = 1.0 / a
    delta, z, kappa = (np.asarray(v, float) for v in (delta, z, kappa))
    k = np.arange(N + 1)[None, :]
    j = np.abs(k - n[:, None])
    theta_i = fr.theta0 - n * kappa
    phi = theta_i[:, None] + j * kappa[:, None]
    cos_phi = np.cos(phi)
    q1 = forms.s_unit_lengths(delta, n, np.full(M, N), theta_i, kappa, np.full(M, p), cos_phi=cos_phi)   # (78), l = 1
    fine = np.min(q1, axis=1) >= MIN_SEGMENT
    pts = np.zeros((M, N + 2, 2))                                                 # polyline (73), per row:
    np.cumsum(q1 * cos_phi, axis=1, out=pts[:, 1:, 0])                            # the running sums in index
    np.cumsum(q1 * np.sin(phi), axis=1, out=pts[:, 1:, 1])                        # order, as forms.polyline
    q = q1 * fr.ell
    vertices = fr.to_world(pts)                 # (M, K, 2) at once
    d = np.diff(vertices, axis=1)
    with np.errstate(invalid="ignore"):
        keep = fine & np.all(np.isfinite(q), axis=1) & np.all(q > 0, axis=1) & \
            np.all(np.isfinite(vertices), axis=(1, 2)) & np.all((d[..., 0] != 0) | (d[..., 1] != 0), axis=1)
    endpoint_error = np.hypot(pts[:, -1, 0] - 1.0, pts[:, -1, 1]) * fr.ell
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):   # energy_direct_from_q
        Q = q1 ** a
        u_a = Q[:, 1:] / Q[:, :-1]
        dq = np.abs(Q[:, 1] - Q[:, 0])
        lam = dq * dq / (Q[:, 0] * Q[:, -1])
        terms = u_a + 1.0 / u_a + lam[:, None] * Q[:, :1] * Q[:, -1:] / (Q[:, :-1] * Q[:, 1:])
    log_z = s_log_z(q[:, 0], n, delta, p)                                           # (78)
    side = np.sign(k - n[:, None]).astype(float)
    tan = np.array([math.tan(km / 2) for km in kappa.tolist()])                     # math.tan, as solution()
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):   # inf: non_finite (families)
        # the per-member arrays of solution(), every row at once: elementwise, the same
        # operations in the same order (a row's bits as one member's)
        energy = forms.s_energy(delta, n, N)                                        # (89)
        energy_direct = np.sum(terms, axis=1)                                       # (87), each row pairwise
        u = q[:, 1:] / q[:, :-1]
        curvature = side * fr.sign * (2.0 / q) * tan[:, None]                      # Remark 5.1
        turning = np.where(k[:, 1:] <= n[:, None], -kappa[:, None], kappa[:, None]) * fr.sign
        riccati = _riccati_rows(Q, u_a, n)                                          # (91)
    finite = np.isfinite(kappa) & np.isfinite(energy) & np.isfinite(energy_direct) & np.isfinite(lam) & \
        np.isfinite(endpoint_error)
    for arr in (q, u, curvature, turning, riccati):
        finite &= np.all(np.isfinite(arr), axis=1)
    finite &= np.all(np.isfinite(vertices), axis=(1, 2))
    out = []
    scalars = zip(n.tolist(), delta.tolist(), z.tolist(), log_z.tolist(), kappa.tolist(), energy.tolist(),
                  energy_direct.tolist(), lam.tolist(), endpoint_error.tolist(), keep.tolist())
    for m, (nm, dm, zm, lzm, km, em, edm, lm, eem, kept) in enumerate(scalars):
        if not kept:
            out.append(Rejected("non_finite", nm, dm))
            continue
        zv, note = z_value(zm, lzm)
        out.append(Solution(
            shape="S", status=status[m], n=nm, delta=dm, z=zv, z_note=note, beta=None, log_z=lzm,
            kappa=km, energy=em, energy_direct=edm, lam=lm, q=q[m], u=u[m], curvature=curvature[m],
            turning=turning[m], riccati_residual=riccati[m], endpoint_error=eem, vertices=vertices[m],
        ))
    if finite_out is not None:
        finite_out.extend(bool(f) for f, kept in zip(finite.tolist(), keep.tolist()) if kept)
    return out


def _riccati_rows(Q: np.ndarray, u_a: np.ndarray, n: np.ndarray) -> np.ndarray:
    """forms.riccati_residual_from_q (91) of every row of Q = q^a (M, N + 1) at once, u_a = Q[:, 1:] / Q[:, :-1] (the same
    quotients), row m's target at its own n[m]."""
    lhs = u_a[:, 1:] + 1.0 / u_a[:, :-1]
    target = np.full(lhs.shape, 2.0)
    rows = np.arange(len(n))
    with np.errstate(divide="ignore", invalid="ignore"):
        d = Q[rows, n] / np.abs(Q[rows, n + 1] - Q[rows, n])
        target[rows, n - 1] = np.where(np.isfinite(d), 2.0 * (1.0 + d) / d, 2.0)
    return lhs - target
