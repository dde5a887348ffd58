"""The closed forms of Sec. 7, once: what explorer computes from a problem or a member without a
root solve.  Every explorer floor takes them from here.

Defined in kernels.reference, because a kernel operation computes them inside it (its oracle
needs them, and kernels lie below the model), and given here under the same names:

    s_candidates        kappa (82), theta_I and the status of (83)/(84) per (problem, n)
    lemma71_ends        the two ends of Lemma 7.1's range (85) on n
    s_candidate_window  the n a solve builds: (85) widened by WINDOW_MARGIN
    s_energy            the closed form (89) of the energy (87); s_energy_excess (89) - 2N
    c_segment_lengths   q_k (74) with q_0 from (71); c_energy (87) of the C-shaped dLAC
    polyline            the vertices (73) from segment lengths and directions
    s_root_extras       q_0 (78), the excess and the collapse check of S roots; choice_key
    row_sum             sums in index order (bit-equal however a row is padded)

Defined here (no kernel computes them): s_unit_lengths (78) on the unit chord, the energies
(87)/(91)/(92) of one member from its segment lengths (energy_direct_from_q,
energy_excess_from_q, riccati_residual_from_q), c_energy_excess, the range (85) and the bound
(86) as the API reports them (lemma71_range, bound86), the count of n inside (85)
(lemma_count), and p_of, the one conversion a = alpha - 1 -> p = 1/a (the S kernels take p,
the C kernels a).
"""
from __future__ import annotations

import math

import numpy as np

from kernels.reference import (CLEAR_ULPS, COLLAPSE_ULPS, EPS, MIN_SEGMENT, P_BIG, WINDOW_MARGIN, _log_rho,
                               _s_log_w, c_clear_of_collapse, c_energy, c_energy_excess, c_grid_step, c_segment_lengths, c_span, choice_key,
                               lemma71_ends, polyline, row_sum, s_candidate_window,
                               s_candidates, s_energy, s_energy_excess, s_root_extras)

__all__ = ["CLEAR_ULPS", "COLLAPSE_ULPS", "EPS", "MIN_SEGMENT", "P_BIG", "WINDOW_MARGIN", "bound86", "c_clear_of_collapse",
           "c_energy", "c_energy_excess", "c_grid_step", "c_segment_lengths", "c_span", "choice_key",
           "energy_direct_from_q", "energy_excess_from_q", "lemma71_ends", "lemma71_range", "lemma_count", "p_of",
           "polyline", "riccati_residual_from_q", "row_sum", "s_candidate_window", "s_candidates", "s_energy",
           "s_energy_excess", "s_root_extras", "s_unit_lengths"]


def p_of(a):
    """p = 1/a (a = alpha - 1), the exponent of (78) the S kernels take (the C kernels take a):
    the one place it is converted.  a = 0 (alpha = 1): +-inf.  A float for a scalar a."""
    with np.errstate(divide="ignore"):
        p = np.divide(1.0, a)
    return float(p) if np.ndim(p) == 0 else p


def lemma71_range(theta0, theta1, N):
    """Bounds of (85) on n (inclusive, real-valued), ordered; scalars or arrays."""
    a, b = lemma71_ends(theta0, theta1, N)
    if np.ndim(a) == 0:
        return (float(min(a, b)), float(max(a, b)))
    return np.minimum(a, b), np.maximum(a, b)


def lemma_count(theta0, theta1, N) -> np.ndarray:
    """Integers n in 1..N-1 inside Lemma 7.1's range (85) (the S candidates solved)."""
    a, b = lemma71_ends(theta0, theta1, N)
    lo = np.maximum(1.0, np.ceil(np.nan_to_num(np.minimum(a, b), nan=1.0, posinf=N, neginf=1.0)))
    hi = np.minimum(N - 1.0, np.floor(np.nan_to_num(np.maximum(a, b), nan=0.0, posinf=N, neginf=0.0)))
    return np.maximum(0.0, hi - lo + 1.0)


def bound86(theta0, theta1):
    """(86): the smallest N for which an index n of inflection satisfying (85) exists."""
    theta0, theta1 = np.asarray(theta0, float), np.asarray(theta1, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = math.pi / 2 * np.abs((theta0 + theta1) * (theta0 + theta1 + math.pi) / (theta0 - theta1))
    v = np.where(theta0 == theta1, np.inf, v)
    return float(v) if np.ndim(v) == 0 else v


def s_unit_lengths(delta, n, N, theta_i, kappa, p, cos_phi=None):
    """q_k / l, k = 0..N, at delta: the scaled terms w_k of (78) over the scaled (79) g (module
    doc), finite for every p where z = l rho^-p / g is not; padded with NaN beyond each N.
    cos_phi: cos(theta_I + |k - n| kappa) (rows, max N + 1) where the caller has it already."""
    delta = np.asarray(delta, float)
    n_, N_ = np.asarray(n, np.int64)[:, None], np.asarray(N, np.int64)[:, None]
    ti, ka, p_, d = (np.asarray(v, float)[:, None] for v in (theta_i, kappa, p, delta))
    k = np.arange(int(np.max(N, initial=0)) + 1)[None, :]
    j = np.abs(k - n_)
    J_ = np.maximum(n_, N_ - n_)
    big = np.abs(p_) > P_BIG
    w = np.exp(_s_log_w(j, d, p_, J_, _log_rho(d, p_, J_), big if big.any() else None))
    active = k <= N_
    c = np.cos(ti + j * ka) if cos_phi is None else cos_phi
    g = row_sum(np.where(active, w * c, 0.0), axis=1, keepdims=True)
    return np.where(active, w / g, np.nan)


def energy_direct_from_q(q, a):
    """Direct sum (87) with lambda = (d^2/(q_0 q_N))^a from (92); d = |q_{k+1}^a - q_k^a|."""
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):   # inf: non_finite
        Q = q ** a                               # q_k^a, linear in k on each side (90)
        u_a = Q[1:] / Q[:-1]                     # (u_k)^a
        d = np.abs(Q[1] - Q[0])
        lam = d * d / (Q[0] * Q[-1])
        return float(np.sum(u_a + 1.0 / u_a + lam * Q[0] * Q[-1] / (Q[:-1] * Q[1:]))), float(lam)


def energy_excess_from_q(q, a):
    """(87) - 2N from the segment lengths without cancellation (energy_direct_from_q is 2N +
    O(a^2) near alpha = 1): (u_k)^a + 1/(u_k)^a - 2 = expm1(x)^2 / e^x with x = a log u_k, and
    the lambda (92) term d^2 / (Q_k Q_(k+1)) with Q_k / Q_0 = e^(a log(q_k / q_0)) and d / Q_0 =
    |expm1(a log(q_1 / q_0))|.  Divided by a^2 it tends to explorer.theory.logspiral's energy - 2N."""
    lq = np.log(np.asarray(q, float) / q[0])
    x = a * np.diff(lq)
    Qn = np.exp(a * lq)
    return float(np.sum(np.expm1(x) ** 2 / np.exp(x) + np.expm1(a * lq[1]) ** 2 / (Qn[:-1] * Qn[1:])))


def riccati_residual_from_q(q, a, n=None):
    """(91) of one member from its segment lengths:  (u_k)^a + 1/(u_{k-1})^a - 2 for k = 1..N-1
    (at k = n the target is 2(1+d)/d)."""
    Q = q ** a
    u_a = Q[1:] / Q[:-1]
    lhs = u_a[1:] + 1.0 / u_a[:-1]
    target = np.full(lhs.shape, 2.0)
    if n is not None:
        with np.errstate(divide="ignore"):       # q_{n+1} = q_n in float64: delta = inf, target 2
            delta = Q[n] / abs(Q[n + 1] - Q[n])   # q_n^a = z^a delta and |q_{n+1}^a - q_n^a| = z^a
        target[n - 1] = 2.0 * (1.0 + delta) / delta if math.isfinite(delta) else 2.0
    return lhs - target
