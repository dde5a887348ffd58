"""numpy reference of every kernel operation (float64, vectorised over candidates): the oracle
every backend is tested against, each function named as the operation it checks (the backends'
methods, kernels.host).  The closed forms these operations compute inside them (s_candidates
(82)-(84), lemma71_ends and s_candidate_window (85), s_energy/s_energy_excess (89),
c_segment_lengths (74), c_energy, polyline (73), s_root_extras, choice_key) are defined here,
once; explorer takes them, with the closed forms no kernel computes, from explorer.model.forms.

Equation numbers refer to Inoguchi et al., "Log-Aesthetic Curves: Similarity Geometry,
Integrable Discretization and Variational Principles", Sections 5-7.

S-shaped dLAC (Sec. 7.2).  A *candidate* is one (problem, alpha, n): the inflection edge n,
the segment count N + 1, the inflection-edge direction theta_I = theta0 - n*kappa, the turning
angle kappa (82) and p = 1/a, a = alpha - 1.  Segment k has length q_k = z (j_k + delta)^p with
j_k = |k - n| (78) and direction theta_I + j_k*kappa, so that (80) and (79) divided by z read

    f(delta) = sum_k (j_k + delta)^p sin(theta_I + j_k kappa) = 0,
    g(delta) = sum_k (j_k + delta)^p cos(theta_I + j_k kappa) = l / z.

All sums are returned *scaled* by rho^-p with rho = delta (p < 0) or 1 + delta (p > 0), which
keeps every term in (0, 1] near the ends of (0, inf) and leaves signs and Newton steps unchanged.

Near alpha = 1 (|p| > P_BIG, a -> 0) the roots have delta ~ |p| / |log u| (u = q_{k+1}/q_k, the
a -> 0 limit of (78) being q_k = z u^|k - n|, explorer.theory.logspiral) and the terms must stay
finite and accurate for any |p|: they are scaled by their largest one, rho = delta (p < 0, the
j = 0 term) or J + delta (p > 0, J = max(n, N - n), the j = J term), and taken as
((j + delta)/rho)^p = exp(p log1p(j / delta)) or exp(p log1p((j - J)/(J + delta))), accurate
where j / delta is small (the difference of two logs of ~delta would carry an error
|p| * 1e-16 * log(delta) into the exponent).  Every term is then in (0, 1]; in the limit they
are u^j and u^(j - J).  z = l rho^-p / g itself lies outside the float range there (rho^-p ~
e^(|p| log delta)): it is returned as inf or 0, while the curve (q_k / l = w_k / g, the scaled
terms over the scaled (79)) and the energies stay finite; the statuses test the scaled z = l / g.

C-shaped dLAC (Sec. 7.1).  (q_k)^a is linear in k (74); with q_N = beta q_0 and
s = a log(beta) the segment ratios are w_k = q_k/q_0 = ((N - k + k e^s)/N)^(1/a), and (72)
reads F(s) = sum_k w_k sin(theta0 - k kappa) = 0.  F is scaled by max_k w_k.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .status import STATUS, STATUS_NAMES  # noqa: F401 - the codes, defined once

ANGLE_TOL = 1e-12          # tolerance on (83) and (84), radians
P_BIG = 32.0               # |p| = 1/|alpha - 1| beyond this: the sums in the form of the module doc
T_LIMIT = 690.0            # |log delta| beyond this is outside float64
REFINE_TOL = 1e-14         # stop when the Newton/bisection step in log(delta) is below this
REFINE_MAXITER = 200
DIP_TOL = 1e-12            # a local minimum of |f| on the grid must dip by this much (relative)


def row_sum(x, axis=-1, keepdims=False):
    """The sum over `axis` in index order, term after term (np.add.accumulate): a row padded
    with zeros to a batch's width sums to the same bits as alone.  np.sum sums pairwise in
    blocks whose bounds depend on the axis' length, so a row's sum would change in its last
    bits with the longest row of its batch (its max N or max(n, N - n))."""
    x = np.asarray(x)
    if x.shape[axis] == 0:
        return np.sum(x, axis=axis, keepdims=keepdims)
    last = np.take(np.add.accumulate(x, axis=axis), [-1], axis=axis)
    return last if keepdims else np.squeeze(last, axis=axis)


def row_power(x, e):
    """x ** e with x (B, K) and e (B, 1) (an exponent a row): the exponent spelled out to x's
    shape, so that a batch of one row takes numpy's general power loop as a batch of many does.
    With a broadcast exponent a one-row batch's loop sees a scalar exponent, and numpy then takes
    sqrt, a square or a reciprocal for the exponents 0.5, 2 and -1 (1 ulp from pow): a row's bits
    would depend on its batch's size."""
    x = np.asarray(x, float)
    return np.power(x, np.broadcast_to(np.asarray(e, float), x.shape).copy())


# --------------------------------------------------------------------------------------------
# S-shaped: candidates and constraints
# --------------------------------------------------------------------------------------------

def s_candidates(theta0, theta1, N, n):
    """kappa (82) and theta_I for each (theta0, theta_N, N, n); the status of the constraints.

    Returns (kappa, theta_i, status) with status one of ok, violates_83, violates_84,
    kappa_nonpositive, n_equals_N_over_2 (the first that applies, in that order reversed).
    """
    theta0, theta1 = np.asarray(theta0, float), np.asarray(theta1, float)
    N, n = np.asarray(N, np.int64), np.asarray(n, np.int64)
    denom = (N - 2 * n).astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(denom != 0, (theta1 - theta0) / np.where(denom != 0, denom, 1.0), 0.0)
    theta_i = theta0 - n * kappa
    status = np.full(np.broadcast(theta0, N, n).shape, STATUS["ok"], np.int32)
    status[theta_i > ANGLE_TOL] = STATUS["violates_84"]
    status[theta_i < -np.pi / 2 - ANGLE_TOL] = STATUS["violates_83"]
    status[kappa <= 0] = STATUS["kappa_nonpositive"]
    status[denom == 0] = STATUS["n_equals_N_over_2"]
    return kappa, theta_i, status


def _term_index(k, n):
    return np.abs(k - n)


def _log_rho(delta, p, J=None):
    """log rho: log delta (p < 0), log(1 + delta) (p > 0), log(J + delta) (p > P_BIG)."""
    out = np.where(p < 0, np.log(delta), np.log1p(delta))
    if J is not None and np.any(p > P_BIG):
        out = np.where(p > P_BIG, np.log(J + delta), out)
    return out


def _s_log_w(j, d, p, J, log_rho, big=None):
    """log of the scaled term ((j + delta)/rho)^p (78), broadcast over j, d, p, J; where
    |p| > P_BIG (big, if given: |p| > P_BIG, None where no p is) through log1p (module doc),
    p log1p(j / delta) or p log1p((j - J)/(J + delta))."""
    lw = p * (np.log(j + d) - log_rho)
    if big is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(p < 0, j / d, (np.minimum(j, J) - J) / (J + d))   # (j > J: padding)
            lw = np.where(big, p * np.log1p(x), lw)
    return lw


def s_residual(delta, n, N, theta_i, kappa, p):
    """Scaled (80), (79) and d(80)/d(log delta) at delta.

    delta: shape (C,) or (C, M); n, N, theta_i, kappa, p: shape (C,).
    Returns (f, g, dfdt), each shaped like delta and multiplied by rho^-p (see module doc).
    Where |p| > P_BIG, dfdt is the t-derivative of the scaled f itself, p sum_j c_j w_j sin(phi_j)
    with c_j = d log(w_j)/dt / p = -j / (j + delta) (p < 0) or delta (J - j)/((j + delta)(J + delta))
    (p > 0): the scale rho^-p changes by |p| a unit of t there, so that Newton on the unscaled
    sum would creep by 1/|p| a step, and the sum of p delta / (j + delta) w_j sin(phi_j) would
    cancel to it with |p| times the rounding of f.
    """
    delta = np.asarray(delta, float)
    if delta.size == 0:
        return delta.copy(), delta.copy(), delta.copy()
    # The rows in order of descending N: term k is added to the first rows (those with N >= k)
    # alone, a slice, where the other rows' padding terms (k > N, sin = cos = 0) would add +0.0
    # to them, which changes no bit of a sum that starts at +0.0; a batch of mixed N costs the
    # sum of its N, not its max N times its rows.
    order = np.argsort(-np.asarray(N, np.int64), kind="stable")
    n_, N_ = np.asarray(n)[order][:, None], np.asarray(N)[order][:, None]
    d = delta.reshape(len(n), -1)[order]
    ti, ka, p_ = (np.asarray(v, float)[order][:, None] for v in (theta_i, kappa, p))
    J_ = np.maximum(n_, N_ - n_)
    log_rho = _log_rho(d, p_, J_)
    f = np.zeros_like(d)
    g = np.zeros_like(d)
    dfdt = np.zeros_like(d)
    big = np.abs(p_) > P_BIG
    big = big if big.any() else None
    s2 = None if big is None else np.zeros_like(d)
    terms = int(np.max(N)) + 1
    if d.size * terms <= SMALL_SUMS:            # few lanes: every term in one array
        f, g, dfdt, s2 = _s_sums_at_once(d, n_, N_, ti, ka, p_, J_, log_rho, big)
    else:
        live = np.searchsorted(-N_[:, 0], -np.arange(terms), side="right")     # the rows with N >= k
        for k in range(terms):
            r = slice(0, int(live[k]))
            j = _term_index(k, n_[r])
            dr, pr, Jr = d[r], p_[r], J_[r]
            w = np.exp(_s_log_w(j, dr, pr, Jr, log_rho[r], None if big is None else big[r]))   # ((j + delta)/rho)^p
            s = np.sin(ti[r] + j * ka[r])
            f[r] += w * s
            g[r] += w * np.cos(ti[r] + j * ka[r])
            dfdt[r] += (pr * dr / (j + dr)) * w * s
            if s2 is not None:
                jc = np.minimum(j, Jr)
                s2[r] += np.where(pr < 0, -jc / (jc + dr), dr * (Jr - jc) / ((jc + dr) * (Jr + dr))) * w * s
    if s2 is not None:
        dfdt = np.where(big, p_ * s2, dfdt)
    back = np.empty_like(order)
    back[order] = np.arange(len(order))
    return tuple(v[back].reshape(delta.shape) for v in (f, g, dfdt))


SMALL_SUMS = 1 << 16       # s_residual's terms (lanes x terms) summed in one pass at most


def _s_sums_at_once(d, n_, N_, ti, ka, p_, J_, log_rho, big):
    """s_residual's sums (f, g, dfdt, s2) with every term in one array (lanes, M, k), for few
    lanes (a root refinement's last iterations: the loop over k would cost a dozen numpy calls a
    term): the same operations on each term as the loop, the terms beyond a row's N set to +0.0,
    the sums taken in k's order (np.add.accumulate), + 0.0 (the loop's start): the same bits."""
    k = np.arange(int(np.max(N_)) + 1)[None, None, :]
    act = k <= N_[:, :, None]
    j = np.where(act, np.abs(k - n_[:, :, None]), 0)              # (a term past N: a finite stand-in)
    dd, pp, JJ = d[:, :, None], p_[:, :, None], J_[:, :, None]
    w = np.exp(_s_log_w(j, dd, pp, JJ, log_rho[:, :, None], None if big is None else big[:, :, None]))
    phi = ti[:, :, None] + j * ka[:, :, None]
    s = np.where(act, np.sin(phi), 0.0)
    c = np.where(act, np.cos(phi), 0.0)
    total = lambda t: np.add.accumulate(t, axis=2)[:, :, -1] + 0.0  # noqa: E731
    f, g = total(w * s), total(w * c)
    dfdt = total((pp * dd / (j + dd)) * w * s)
    s2 = None
    if big is not None:
        jc = np.minimum(j, JJ)
        s2 = total(np.where(pp < 0, -jc / (jc + dd), dd * (JJ - jc) / ((jc + dd) * (JJ + dd))) * w * s)
    return f, g, dfdt, s2


def s_energy(delta, n, N):
    """Closed form (89) of the discrete fairing energy (87)."""
    return 2.0 * N + 2.0 * (2.0 / delta - 1.0 / (n + delta) - 1.0 / (N - n + delta))


def s_energy_excess(delta, n, N):
    """(89) - 2N without cancellation: 2 (n / (delta (n + delta)) + (N - n)/(delta (N - n + delta))).
    Near alpha = 1 (delta ~ 1/(a log u)) it is ~2 N a^2 (log u)^2, below the rounding of 2N:
    the choice compares it (explorer.pipeline.choose) and ((89) - 2N)/a^2 tends to the log spiral's
    energy - 2N (explorer.theory.logspiral)."""
    delta = np.asarray(delta, float)
    return 2.0 * (n / (delta * (n + delta)) + (N - n) / (delta * (N - n + delta)))


def s_tail_bounds(n, N, theta_i, kappa, p):
    """log(delta) interval [t_lo, t_hi] outside which (80) provably has no root.

    Near 0 and near infinity the scaled (80) tends to a limit L; a bound B(delta) on its
    distance to L holds on the whole tail, so |L| > B(delta_lo) certifies that no sign change
    lies in (0, delta_lo) (likewise beyond delta_hi).  Returns (t_lo, t_hi, certified).
    |p| > P_BIG takes the bounds of _s_tail_big (the scale of the module doc).
    """
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    theta_i, kappa, p = (np.asarray(v, float) for v in (theta_i, kappa, p))
    big = np.abs(p) > P_BIG
    p_all, p = p, np.where(p > P_BIG, 1.0, p)          # (overflow) the big rows' from _s_tail_big
    C = len(n)
    kmax = int(np.max(N)) + 1
    k = np.arange(kmax)[None, :]
    active = k <= N[:, None]
    j = np.abs(k - n[:, None]).astype(float)
    sin_phi = np.where(active, np.sin(theta_i[:, None] + j * kappa[:, None]), 0.0)
    nz = active & (j > 0)
    jn = np.where(nz, j, 1.0)
    pa = np.abs(p)[:, None]
    certified = np.ones(C, bool)

    # delta -> 0
    t_lo = np.empty(C)
    neg = p < 0
    # p < 0: scaled f -> sin(theta_I); |f - L| <= delta^|p| * sum_{j>0} j^-|p|
    H = row_sum(np.where(nz, row_power(jn, -pa), 0.0), axis=1)
    L0 = np.abs(np.sin(theta_i))
    with np.errstate(divide="ignore", over="ignore"):           # |p| subnormal: inf, not certified
        t_a = (np.log(L0 / (2.0 * H))) / np.abs(p)
    # theta_I == 0 or p > 0: unscaled f -> f(0+) = sum_{j>0} j^p sin(phi_j);
    # |f(delta) - f(0+)| <= delta^p |sin theta_I| [p > 0] + delta * |p| * sum_j max(j, j+1)^(p-1)
    F0 = np.abs(row_sum(np.where(nz, row_power(jn, p[:, None]) * sin_phi, 0.0), axis=1))
    P1 = np.abs(p) * row_sum(np.where(nz, np.maximum(row_power(jn, p[:, None] - 1), row_power(jn + 1, p[:, None] - 1)), 0.0), axis=1)
    with np.errstate(divide="ignore", over="ignore"):
        t_b = np.minimum(0.0, np.log(F0 / (4.0 * P1)))
        t_c = np.where(neg, 0.0, np.log(F0 / 4.0) / np.where(neg, 1.0, p))  # delta^p <= F0/4
    t_b = np.minimum(t_b, t_c)
    use_a = neg & (t_a > -T_LIMIT)
    t_lo = np.where(use_a, t_a, t_b)
    bad_lo = ~np.isfinite(t_lo) | (t_lo < -T_LIMIT)
    certified &= ~bad_lo
    t_lo = np.where(bad_lo, -T_LIMIT, np.minimum(t_lo, 0.0))

    # delta -> inf: scaled f -> S0 = sum_k sin(phi_k); |(1+x)^p - 1| <= |p| x max(1, 2^(p-1)), x <= 1
    S0 = np.abs(row_sum(sin_phi, axis=1))
    J = row_sum(np.where(active, j, 0.0), axis=1)
    jmax = np.max(np.where(active, j, 0.0), axis=1)
    cfac = np.maximum(1.0, 2.0 ** (p - 1.0))
    with np.errstate(divide="ignore"):
        t_hi = np.log(np.maximum(np.maximum(jmax, 1.0), 2.0 * np.abs(p) * cfac * J / S0))
    bad_hi = ~np.isfinite(t_hi) | (t_hi > T_LIMIT)
    certified &= ~bad_hi
    t_hi = np.where(bad_hi, T_LIMIT, t_hi)
    if big.any():
        i = np.nonzero(big)[0]
        t_lo[i], t_hi[i], certified[i] = _s_tail_big(n[i], N[i], p_all[i], sin_phi[i], j[i], active[i],
                                                     t_lo[i], ~bad_lo[i])
    return t_lo, t_hi, certified


def _s_tail_big(n, N, p, sin_phi, j, active, t_lo_a, cert_a):
    """s_tail_bounds for |p| > P_BIG, on the scale of the module doc (the largest term 1):
    every term other than the limit's is at most r^|p|, so the bounds follow p: for a -> 0
    they tend to fixed bounds on the ratio u = e^(1/(a delta)) of explorer.theory.logspiral.
      p < 0, delta -> 0: f -> c_0 = sin(theta_I), the others ((j + delta)/delta)^p <=
        (1 + 1/delta)^p; no root where sum_{j>0} |c_j| (1 + 1/delta)^p <= |c_0| / 2.  With
        theta_I = 0 the bound of s_tail_bounds (t_lo_a, certified where cert_a) stays.
      p > 0, delta -> 0: f -> c_J (J = max(n, N - n), one term), the others
        ((j + delta)/(J + delta))^p <= (1 - 1/(J + delta))^p; and the bound of s_tail_bounds
        (f(0+), delta <= 1) in logs, divided by J^p; the larger of the two.
      delta -> inf: f -> S0 = sum_k sin(phi_k); p < 0 as s_tail_bounds (|p| sum j / delta),
        p > 0: 1 - r^p <= p (1 - r) (Bernoulli) with 1 - r = (J - j)/(J + delta).
    A limit that dominates the other terms for every delta (sum |c_j| <= |c_lim| / 2) has no
    root at all: t_lo = t_hi.  Returns (t_lo, t_hi, certified)."""
    Jr = np.maximum(n, N - n).astype(float)
    neg = p < 0
    at = np.where(neg[:, None], j == 0, j == Jr[:, None]) & active
    lim = np.abs(row_sum(np.where(at, sin_phi, 0.0), axis=1))
    rest = row_sum(np.where(active & ~at, np.abs(sin_phi), 0.0), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.log(2.0 * rest / lim)                      # rest r^|p| <= lim / 2 for r <= e^(-lam/|p|)
        x = -np.expm1(-lam / np.abs(p))                     # 1 - r
        t_new = np.where(neg, -np.log(np.expm1(lam / np.abs(p))), np.log(1.0 / x - Jr))
        t_new = np.where(lam <= 0, np.inf, t_new)           # the limit's term dominates everywhere
        t_new = np.where(lim > 0, t_new, np.nan)
        # p > 0: the bound of s_tail_bounds divided by J^p, in logs
        nz = active & (j > 0)
        lj = np.log(np.where(nz, j, 1.0))
        lJ = np.log(np.maximum(Jr, 1.0))[:, None]
        pc = np.where(neg, 1.0, p)[:, None]
        lF0 = np.log(np.abs(row_sum(np.where(nz, np.exp(pc * (lj - lJ)) * sin_phi, 0.0), axis=1)))
        e = np.where(nz, (pc - 1.0) * np.log(np.where(nz, j, 1.0) + 1.0) - pc * lJ, -np.inf)
        em = np.max(e, axis=1)
        lP1 = np.log(pc[:, 0]) + em + np.log(row_sum(np.exp(e - em[:, None]), axis=1))
        t_old = np.minimum(np.minimum(0.0, lF0 - np.log(4.0) - lP1), lJ[:, 0] + (lF0 - np.log(4.0)) / pc[:, 0])
    t_old = np.where(neg, np.where(cert_a, t_lo_a, np.nan), t_old)
    good = lambda t: ~np.isnan(t) & (t > -T_LIMIT)      # noqa: E731
    t_lo = np.where(good(t_new), t_new, -np.inf)
    t_lo = np.where(good(t_old) & ~(t_old < t_lo), t_old, t_lo)
    cert = np.isfinite(t_lo) | (t_lo == np.inf)
    t_lo = np.where(cert, t_lo, -T_LIMIT)

    S0 = np.abs(row_sum(sin_phi, axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        Js = row_sum(np.where(active, j, 0.0), axis=1)
        K = row_sum(np.where(active, Jr[:, None] - j, 0.0), axis=1)
        d_hi = np.where(neg, 2.0 * np.abs(p) * Js / S0, 2.0 * p * K / S0 - Jr)
        t_hi = np.log(np.maximum(np.maximum(Jr, 1.0), d_hi))
    bad_hi = ~np.isfinite(t_hi) | (t_hi > T_LIMIT)
    t_hi = np.where(bad_hi, T_LIMIT, t_hi)
    cert &= ~bad_hi
    t_lo = np.minimum(t_lo, t_hi)
    return t_lo, t_hi, cert


SIGN_TOL = 1e-12           # a coefficient sin(.) this close to 0 has no trusted sign: no bound


def sign_changes(sin_rows, active):
    """S^- of each row (zeros skipped), or a large number where some |entry| < SIGN_TOL."""
    sg = np.where(active, np.sign(sin_rows), 0.0)
    m = np.arange(sg.shape[1])
    last = np.maximum.accumulate(np.where(sg != 0, m, 0), axis=1)      # the last nonzero entry so far
    filled = np.take_along_axis(sg, last, axis=1)
    count = np.sum(filled[:, 1:] * filled[:, :-1] < 0, axis=1).astype(np.int64)
    unsure = np.any(active & (np.abs(sin_rows) < SIGN_TOL), axis=1)
    return np.where(unsure, ROOT_BOUND_UNKNOWN, count)


ROOT_BOUND_UNKNOWN = 1 << 20


def _derivatives(p):
    """m = ceil(p) for p > 0 (0 for p < 0): the order after which the exponent is <= 0."""
    return np.where(p > 0, np.ceil(p), 0.0).astype(np.int64)


def s_root_bound(n, N, theta_i, kappa, p):
    """Upper bound on the number of roots of (80) in delta in (0, inf), with multiplicity.

    Grouping the terms k = n - j and k = n + j, f(delta) = sum_j c_j (j + delta)^p with
    c_j = m_j sin(theta_I + j kappa), m_j in {1, 2} the number of k with |k - n| = j,
    j = 0..max(n, N - n).  For p < 0, (j + x)^p = (1/Gamma(-p)) int_0^inf e^(-jt) e^(-xt)
    t^(-p-1) dt is a composition of two extended totally positive kernels, hence extended
    totally positive in (j, x), and by the variation-diminishing property (Karlin, Total
    Positivity, Ch. 5) f has at most S^-(c) zeros in (0, inf) counted with multiplicity,
    S^- = the sign changes of c_0, c_1, ... (zeros skipped; the signs are those of the sines).
    For p > 0 and S^-(c) <= 1, at most S^-(c) zeros as well: d^2 log (j + x)^p / dj dx =
    -p / (j + x)^2 has one sign for every p != 0, so the kernel is strictly sign-regular of
    order 2, and with c_j >= 0 up to some j = m and <= 0 after it (or the reverse) every term
    of f(x) / (m + x)^p = sum_j c_j ((j + x) / (m + x))^p is monotone in x in the same
    direction: one zero at most, where f's signs at the two ends differ (_bound_brackets).
    Otherwise for p > 0 the m = ceil(p)-th derivative is sum_j c_j p(p-1)..(p-m+1)
    (j + delta)^(p-m) with p - m < 0 (at most S^-(c) zeros) or, for integer p, a constant (f
    is a polynomial of degree <= p); by Rolle f has at most S^-(c) + m zeros.  Where a sine is
    within SIGN_TOL of 0 its sign is not trusted and the bound is ROOT_BOUND_UNKNOWN.  (The
    derivative cascade, _bracket_cascade, brackets p > 0 with S^-(c) <= 1 without using the
    one-zero rule: tests/test_root_bound.py checks the rule against it.)
    """
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    theta_i, kappa, p = (np.asarray(v, float) for v in (theta_i, kappa, p))
    J = int(np.max(np.maximum(n, N - n), initial=0)) + 1
    j = np.arange(J)[None, :]
    active = j <= np.maximum(n, N - n)[:, None]
    sin_j = np.sin(theta_i[:, None] + j * kappa[:, None])
    return _one_or_rolle(sign_changes(sin_j, active), p)


def _one_or_rolle(changes, p):
    """The root bound from S^-(c): S^- itself where S^- <= 1 (every p, the kernels being
    sign-regular of order 2) or p < 0; S^- + ceil(p) (Rolle) otherwise."""
    return np.where(changes <= 1, changes, changes + _derivatives(p))


def c_root_bound(N, theta0, kappa, a):
    """Upper bound on the sign changes of (72) in s (the roots beta), from its coefficients.

    With x = e^s and u = k/N, N w_k^a = N - k + k x, so (72) is sum_k c_k L(u_k, x) with
    c_k = sin(theta0 - k kappa) and L(u, x) = ((1 - u) + u x)^p, p = 1/a.  For 0 < u <= 1,
    L = u^p (x + (1 - u)/u)^p: the kernel (r + x)^p of s_root_bound (p < 0) in r = (1 - u)/u,
    decreasing in u, hence sign-regular in (u, x); L is continuous on [0, 1] (L(0, x) = 1), so
    it stays sign-regular there and F has at most S^-(c) sign changes (k = 0..N).  For p > 0
    and S^-(c) <= 1 too: d^2 log L / du dx = p / (1 + u (x - 1))^2 has one sign, so L is
    strictly sign-regular of order 2 for every p != 0, and (as in s_root_bound) F has at most
    one root, where its signs at -S and S differ.  Otherwise for p > 0 the k = 0 term is
    constant, m = ceil(p) derivatives in x leave the kernel (r + x)^(p - m) (p - m < 0) or a
    constant, and Rolle adds m: at most S^-(c) + m.  Signs within SIGN_TOL of 0:
    ROOT_BOUND_UNKNOWN.  (_c_bracket_cascade brackets p > 0 with S^-(c) <= 1 without the
    one-root rule: tests/test_c_solve.py checks the rule against it.)
    """
    return _one_or_rolle(c_sign_changes(N, theta0, kappa), 1.0 / np.asarray(a, float))


def c_sign_changes(N, theta0, kappa):
    """S^-(c) of the coefficients c_k = sin(theta0 - k kappa), k = 0..N, of (72)
    (ROOT_BOUND_UNKNOWN where a sine is within SIGN_TOL of 0)."""
    N = np.asarray(N, np.int64)
    theta0, kappa = (np.asarray(v, float) for v in (theta0, kappa))
    k = np.arange(int(np.max(N, initial=0)) + 1)[None, :]
    sin_k = np.sin(theta0[:, None] - k * kappa[:, None])
    return sign_changes(sin_k, k <= N[:, None])


def _dips(sg, a):
    """Interior grid points m where |f| has a local minimum between three points of one sign.

    The minimum must dip below both neighbours by more than DIP_TOL * |f_m|: flat stretches
    (where the sums have reached their limits and differ only by rounding) hide no root pair.
    """
    inner = (sg[:, :-2] == sg[:, 1:-1]) & (sg[:, 1:-1] == sg[:, 2:]) & (sg[:, 1:-1] != 0)
    return inner & (np.minimum(a[:, :-2], a[:, 2:]) - a[:, 1:-1] > DIP_TOL * a[:, 1:-1])


def _scaled_dfdt_total(f, dfdt, delta, p):
    """d/dt of the scaled f (the scale rho^-p depends on t too); s_residual's dfdt itself where
    |p| > P_BIG."""
    dlogw = np.where(p < 0, -p, -p * delta / (1.0 + delta))
    return np.where(np.abs(p) > P_BIG, dfdt, dfdt + f * dlogw)


def s_bracket_roots(n, N, theta_i, kappa, p, t_lo, t_hi, grid=384, max_roots=8):
    """Bracket every sign change of (80) in [t_lo, t_hi] (log delta).

    Where s_root_bound allows at most one root (the coefficients change sign at most once,
    every p), the signs of (80) at t_lo and t_hi decide: one bracket [t_lo, t_hi] or none.
    Where one of those signs is 0 and p > 0, the derivative cascade (_bracket_cascade)
    brackets every root from the roots of the derivatives, without a grid.  Elsewhere a
    log-delta grid of `grid` points: besides sign
    changes between grid points, every local minimum of |f| (see _dips) is searched (bisection
    on the derivative) for a hidden pair of roots.  Returns (lo, hi, count): brackets in
    log(delta) of shape (C, max_roots) and the number found per candidate.
    """
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    theta_i, kappa, p = (np.asarray(v, float) for v in (theta_i, kappa, p))
    t_lo, t_hi = np.asarray(t_lo, float), np.asarray(t_hi, float)
    C = len(n)
    lo = np.full((C, max_roots), np.nan)
    hi = np.full((C, max_roots), np.nan)
    count = np.zeros(C, np.int32)
    ends = np.stack([t_lo, t_hi], axis=1) if C else np.zeros((0, 2))
    f_ends, _, _ = s_residual(np.exp(ends), n, N, theta_i, kappa, p)
    bound = s_root_bound(n, N, theta_i, kappa, p)
    scan = _bound_brackets(bound, ends, f_ends, lo, hi, count)
    m = _derivatives(p)
    cascade = scan & cascade_applies(bound, m, max_roots)
    if cascade.any():
        i = np.nonzero(cascade)[0]
        lo[i], hi[i], count[i] = _bracket_cascade(n[i], N[i], theta_i[i], kappa[i], p[i], t_lo[i], t_hi[i],
                                                  m[i], max_roots)
        scan &= ~cascade
    if scan.all():
        return _bracket_grid(n, N, theta_i, kappa, p, t_lo, t_hi, grid, max_roots)
    if scan.any():
        i = np.nonzero(scan)[0]
        lo[i], hi[i], count[i] = _bracket_grid(n[i], N[i], theta_i[i], kappa[i], p[i], t_lo[i], t_hi[i],
                                               grid, max_roots)
    return lo, hi, count


def _bound_brackets(bound, ends, f_ends, lo, hi, count):
    """Where the root bound is <= 1, the roots follow from the signs at the two ends of the
    interval: one bracket (the whole interval) if they differ, none if they agree (the bound
    allows no pair).  Fills lo/hi/count there; returns where the grid is still needed."""
    s0, s1 = np.sign(f_ends[:, 0]), np.sign(f_ends[:, 1])
    one = (bound == 1) & (s0 * s1 < 0)
    lo[one, 0], hi[one, 0], count[one] = ends[one, 0], ends[one, 1], 1
    none = (bound == 0) | ((bound == 1) & (s0 * s1 > 0))
    count[none] = 0
    return ~(one | none)


def cascade_applies(bound, m, max_roots):
    """The derivative cascade needs p > 0 (m >= 1 derivatives), at most one sign change of
    the coefficients (bound = S^- <= 1) and room for the S^- + m roots its levels can have
    (m levels: p up to max_roots - 1)."""
    return (m >= 1) & (bound <= 1) & (bound + m <= max_roots)


def _bracket_cascade(n, N, theta_i, kappa, p, t_lo, t_hi, m, max_roots):
    """Brackets of every root of (80) in [t_lo, t_hi] from the derivatives, no grid (p > 0).

    d^k f / d delta^k = p (p-1) .. (p-k+1) g_k with g_k(delta) = sum_j c_j (j + delta)^(p-k),
    and the factor is positive for k <= m = ceil(p).  g_m has at most S^-(c) <= 1 zero (total
    positivity, s_root_bound; a constant for integer p), so its sign at the two ends finds it.
    Between consecutive zeros of g_(k+1), g_k is monotone (d g_k / d delta = (p-k) g_(k+1)), so
    each such piece holds at most one zero of g_k, found from the signs at the piece's ends
    and refined (s_refine_roots with the exponent p - k); the zeros of g_1 split [t_lo, t_hi]
    into the pieces that bracket the roots of f = g_0.  A sign 0 at a point is a root there
    (bracket [x, x]).  Returns (lo, hi, count) as s_bracket_roots.
    """
    args = (n, N, theta_i, kappa)

    def level_value(pts, k):
        with np.errstate(invalid="ignore"):
            return s_residual(np.exp(pts), *args, p - k)[0]

    return _cascade(t_lo, t_hi, m, max_roots, level_value,
                    lambda k, a, b: np.log(s_refine_roots(*args, p - k, a, b)))


def _cascade(end_lo, end_hi, m, max_roots, level_value, refine):
    """The derivative cascade of _bracket_cascade (80) and _c_bracket_cascade (72) on rows
    with their own interval [end_lo, end_hi] and depth m: level_value(pts, k) evaluates the
    level-k function at the partition points (NaN where unused; only its sign matters),
    refine(k, lo, hi) returns the zero of level k in each bracket.  Levels m .. 1 cut the
    interval at their zeros; level 0's pieces with a sign change (or a zero at a point,
    bracket [x, x]) are the brackets returned as (lo, hi, count)."""
    C, R = len(end_lo), int(max_roots)
    pts = np.full((C, R + 2), np.nan)                 # partition points end_lo < zeros < end_hi
    pts[:, 0], pts[:, 1] = end_lo, end_hi
    npts = np.full(C, 2)
    for k in range(int(np.max(m, initial=0)), -1, -1):
        rows = m >= k
        sg = np.where(np.isfinite(pts), np.sign(level_value(pts, k)), np.nan)
        a, b = np.full((C, R), np.nan), np.full((C, R), np.nan)
        cnt = np.zeros(C, np.int64)
        for i in range(R + 1):
            inside = rows & (i < npts)
            first = inside & ((i == 0) | (pts[:, i] != pts[:, max(i - 1, 0)]))
            zero = first & (sg[:, i] == 0)                   # a root at the point itself
            pair = inside & (i + 1 < npts) & (sg[:, i] * sg[:, min(i + 1, R + 1)] < 0)
            for sel, right in ((zero, pts[:, i]), (pair, pts[:, min(i + 1, R + 1)])):
                put = sel & (cnt < R)
                r = np.nonzero(put)[0]
                a[r, cnt[r]], b[r, cnt[r]] = pts[r, i], right[r]
                cnt += put
        if k == 0:
            return a, b, cnt.astype(np.int32)
        new = np.full((C, R + 2), np.nan)
        new[:, 0] = end_lo
        new[:, 1:R + 1] = refine(k, a, b)
        new[np.arange(C), cnt + 1] = end_hi
        pts = np.where(rows[:, None], new, pts)
        npts = np.where(rows, cnt + 2, npts)
    return np.full((C, R), np.nan), np.full((C, R), np.nan), np.zeros(C, np.int32)


def _bracket_grid(n, N, theta_i, kappa, p, t_lo, t_hi, grid, max_roots):
    C = len(n)
    u = np.linspace(0.0, 1.0, grid)[None, :]
    t = t_lo[:, None] + (t_hi - t_lo)[:, None] * u
    delta = np.exp(t)
    f, _, dfdt = s_residual(delta, n, N, theta_i, kappa, p)
    sg = np.sign(f)
    lo_list = [[] for _ in range(C)]
    hi_list = [[] for _ in range(C)]
    ci, mi = np.nonzero(sg[:, :-1] * sg[:, 1:] <= 0)
    for c, m in zip(ci, mi):
        if sg[c, m] == 0 and m > 0:
            continue                                          # exact zero counted once
        lo_list[c].append(t[c, m])
        hi_list[c].append(t[c, m + 1] if sg[c, m] != 0 else t[c, m])
    # hidden pairs: local minima of |f| between points of one sign
    inner = _dips(sg, np.abs(f))
    ci, mi = np.nonzero(inner)
    if len(ci):
        mi = mi + 1
        sel = (n[ci], N[ci], theta_i[ci], kappa[ci], p[ci])
        ta, tb = t[ci, mi - 1], t[ci, mi + 1]
        s0 = sg[ci, mi]
        for _ in range(60):                                 # bisection on d|f|/dt
            tm = 0.5 * (ta + tb)
            dm = np.exp(tm)
            fm, _, dm_dt = s_residual(dm, *sel)
            slope = _scaled_dfdt_total(fm, dm_dt, dm, sel[4]) * s0
            ta = np.where(slope < 0, tm, ta)
            tb = np.where(slope < 0, tb, tm)
        tm = 0.5 * (ta + tb)
        fm, _, _ = s_residual(np.exp(tm), *sel)
        for c, m, tmin, fmin, sign in zip(ci, mi, tm, fm, s0):
            if fmin * sign <= 0:
                lo_list[c] += [t[c, m - 1], tmin]
                hi_list[c] += [tmin, t[c, m + 1]]
    return _pack_brackets(lo_list, hi_list, max_roots)


def _pack_brackets(lo_list, hi_list, max_roots):
    """Per-candidate bracket lists as (lo, hi, count): each row's brackets sorted by their
    lower end, at most max_roots of them, NaN after the last."""
    C = len(lo_list)
    lo = np.full((C, max_roots), np.nan)
    hi = np.full((C, max_roots), np.nan)
    count = np.zeros(C, np.int32)
    for c in range(C):
        order = np.argsort(lo_list[c])[:max_roots]
        r = len(order)
        lo[c, :r] = np.asarray(lo_list[c])[order]
        hi[c, :r] = np.asarray(hi_list[c])[order]
        count[c] = r
    return lo, hi, count


def s_refine_roots(n, N, theta_i, kappa, p, lo, hi):
    """Refine bracketed roots of (80): safeguarded Newton in log(delta); where a Newton step
    leaves the bracket, the Illinois false-position point (or the midpoint) instead; where it
    exceeds half the step before the last, the midpoint.  Where |p| > P_BIG a Newton step
    below the tolerance ends the iteration at x (Newton there is on the scaled (80), s_residual,
    and converges in a few steps; the step that rounds to x would leave the bracket, whose end x
    has become, and fall back to bisection).

    lo, hi: brackets in log(delta), shape (C, R) (NaN = no bracket).  Returns delta (C, R).
    """
    C, R = lo.shape
    rep = lambda v: np.repeat(np.asarray(v), R)  # noqa: E731
    args = (rep(n), rep(N), rep(theta_i), rep(kappa), rep(p))
    a, b = lo.ravel().copy(), hi.ravel().copy()
    valid = np.isfinite(a) & np.isfinite(b)
    a, b = np.where(valid, a, 0.0), np.where(valid, b, 0.0)
    fa, fb = _residual_on(valid, a, args)[0], _residual_on(valid, b, args)[0]
    side = np.zeros(len(a), np.int8)                  # which end moved last (Illinois)
    x = 0.5 * (a + b)
    dx = np.abs(b - a)                                # the last step and the one before it
    dxold = dx.copy()
    done = ~valid | (a == b)
    x = np.where(a == b, a, x)
    big = np.abs(args[4]) > P_BIG
    for _ in range(REFINE_MAXITER):
        if done.all():
            break
        f, dfdt = _residual_on(~done, x, args)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            conv = big & ~done & (np.abs(f / dfdt) < REFINE_TOL * np.maximum(1.0, np.abs(x)))
        same = (np.sign(f) == np.sign(fa)) & ~done
        other = (np.sign(f) != np.sign(fa)) & ~done
        a, fa = np.where(same, x, a), np.where(same, f, fa)
        b, fb = np.where(other, x, b), np.where(other, f, fb)
        fb = np.where(same & (side == 1), 0.5 * fb, fb)       # an end kept twice: halve its value
        fa = np.where(other & (side == -1), 0.5 * fa, fa)
        side = np.where(same, 1, np.where(other, -1, side)).astype(np.int8)
        xn = _newton_falsi_bisect(x, f, dfdt, a, b, fa, fb, 0.5 * dxold)
        xn = np.where((f == 0) | conv, x, xn)         # an exact root stays where it is
        step = np.abs(xn - x)
        dxold, dx = np.where(done, dxold, dx), np.where(done, dx, step)
        x = np.where(done, x, xn)
        done |= (f == 0) | conv | (step < REFINE_TOL * np.maximum(1.0, np.abs(x))) | (np.abs(b - a) < REFINE_TOL)
    return np.where(valid, np.exp(x), np.nan).reshape(C, R)


def _residual_on(lanes, t, args):
    """(f, dfdt) of s_residual at delta = exp(t) on the lanes (a mask) alone, 0 and 1 on the
    others (whose values the iteration does not read: done, or without a bracket).  A lane's
    values do not depend on the lanes beside it, so they are those of the whole call."""
    f, dfdt = np.zeros(len(t)), np.ones(len(t))
    on = np.flatnonzero(lanes)
    if len(on):
        f[on], _, dfdt[on] = s_residual(np.exp(t[on]), *(v[on] for v in args))
    return f, dfdt


def _newton_falsi_bisect(x, f, df, a, b, fa, fb, limit):
    """The next iterate inside the bracket (a, b): the Newton step where it lands inside and
    is at most `limit` long (half the step before the last); the midpoint where it lands
    inside but longer (rtsafe's rule: Newton creeping over a flat stretch, where false
    position would creep too); else the (Illinois) false-position point, else the midpoint."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    inside = lambda v: np.isfinite(v) & (v > lo) & (v < hi)  # noqa: E731
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        xt = x - f / df
        xf = a - fa * (b - a) / (fb - fa)
    mid = 0.5 * (a + b)
    newton = inside(xt)
    slow = newton & (np.abs(xt - x) > limit)
    return np.where(slow, mid, np.where(newton, xt, np.where(inside(xf), xf, mid)))


def s_evaluate(delta, n, N, theta_i, kappa, p, ell, status):
    """Evaluate candidates at delta: residual of (80), z from (79), energy (89), status.

    status: the constraint status from s_candidates; a candidate whose constraints hold but
    whose z is not positive gets z_nonpositive, one whose scaled z = l / g (the scale of the
    curve, q_k = (l / g) w_k) or energy is not finite non_finite; z itself may lie outside
    the float range (inf or 0: module doc).  Returns (residual80, z, energy, status).
    Shapes follow delta, (C,) or (C, M).
    """
    delta = np.asarray(delta, float)
    f, g, _ = s_residual(delta, n, N, theta_i, kappa, p)
    shape = (-1,) + (1,) * (delta.ndim - 1)
    p_, n_, N_ = (np.asarray(v).reshape(shape) for v in (p, n, N))
    ell_ = np.asarray(ell, float).reshape(shape)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        log_rho = _log_rho(delta, p_, np.maximum(n_, N_ - n_))
        zs = ell_ / g                                                   # l/g: the scaled z
        z = ell_ * np.exp(-p_ * log_rho) / g                            # l/g, g unscaled
        big = np.broadcast_to(np.abs(p_) > P_BIG, delta.shape)
        if big.any():                                                   # z out of range: inf or 0
            z = np.where(big, np.sign(zs) * np.exp(np.log(np.abs(zs)) - p_ * log_rho), z)
        energy = s_energy(delta, n_, N_)
    st = np.broadcast_to(np.asarray(status).reshape(shape), delta.shape).copy()
    st[(st == STATUS["ok"]) & ~(zs > 0)] = STATUS["z_nonpositive"]
    st[(st == STATUS["ok"]) & ~(np.isfinite(zs) & np.isfinite(energy))] = STATUS["non_finite"]
    return f, z, energy, st


def s_solve(n, N, theta_i, kappa, p, ell, status, grid=384, max_roots=8):
    """The whole S pipeline per candidate (fused in the device backends): s_tail_bounds ->
    s_bracket_roots -> s_refine_roots -> s_evaluate, and s_energy_direct for the ok roots.

    Returns (count (C,), delta, residual80, z, energy, status, energy_direct, residual91), the
    last seven (C, max_roots) with roots in bracket order; unused slots are NaN (status -1);
    energy_direct and residual91 are NaN unless the root's status is ok.
    """
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    theta_i, kappa, p, ell = (np.asarray(v, float) for v in (theta_i, kappa, p, ell))
    C, R = len(n), int(max_roots)
    out = [np.full((C, R), np.nan) for _ in range(6)]
    st_out = np.full((C, R), -1, np.int32)
    if C == 0:
        return np.zeros(0, np.int32), out[0], out[1], out[2], out[3], st_out, out[4], out[5]
    args = (n, N, theta_i, kappa, p)
    t_lo, t_hi, _ = s_tail_bounds(*args)
    lo, hi, count = s_bracket_roots(*args, t_lo, t_hi, grid=grid, max_roots=R)
    delta = s_refine_roots(*args, lo, hi)
    ci, ri = np.nonzero(np.isfinite(delta))
    d = delta[ci, ri]
    f, z, e, st = s_evaluate(d, n[ci], N[ci], theta_i[ci], kappa[ci], p[ci], ell[ci], np.asarray(status)[ci])
    for arr, v in zip(out[:4], (d, f, z, e)):
        arr[ci, ri] = v
    st_out[ci, ri] = st
    ok = st == STATUS["ok"]
    if ok.any():
        e_dir, r91 = s_energy_direct(d[ok], z[ok], n[ci][ok], N[ci][ok], p[ci][ok])
        out[4][ci[ok], ri[ok]] = e_dir
        out[5][ci[ok], ri[ok]] = r91
    return count, out[0], out[1], out[2], out[3], st_out, out[4], out[5]


def s_energy_direct(delta, z, n, N, p):
    """Per solution: the direct energy (87) and max |(91) residual| over k != n.

    Both are sums of ratios of Q_k = q_k^a, homogeneous of degree 0 in q: they are taken on
    Q_k / z^a = |k - n| + delta (78), (90), where lambda (92) times Q_0 Q_N is
    |Q_1 - Q_0|^2 = 1, so (87) = sum_k (u_k)^a + 1/(u_k)^a + 1/(Q_k Q_(k+1)).  z is not used
    (it may lie outside the float range near alpha = 1, module doc); p neither."""
    delta = np.asarray(delta, float)
    S = len(delta)
    if S == 0:
        return np.zeros(0), np.zeros(0)
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    k = np.arange(int(np.max(N)) + 1)[None, :]
    Q = np.where(k <= N[:, None], np.abs(k - n[:, None]) + delta[:, None], 1.0)
    inv = 1.0 / Q[:, 1:]
    ua = Q[:, 1:] / Q[:, :-1]                                        # (u_k)^a
    term = ua + Q[:, :-1] * inv + inv / Q[:, :-1]                  # (87), lambda (92)
    e = row_sum(np.where(k[:, 1:] <= N[:, None], term, 0.0), axis=1)
    ric = np.abs(ua[:, 1:] + Q[:, :-2] / Q[:, 1:-1] - 2.0)          # (91) at vertex k = 2..N
    kk = k[:, 2:]
    use = (kk <= N[:, None]) & (kk - 1 != n[:, None])
    r = np.max(np.where(use, ric, 0.0), axis=1, initial=0.0)
    return e, r


def s_choose(problem, energy, status, num_problems):
    """Index of the minimum-energy ok solution of each problem (-1 where none)."""
    problem = np.asarray(problem, np.int64)
    e = np.where(np.asarray(status) == STATUS["ok"], np.asarray(energy, float), np.inf)
    choice = np.full(num_problems, -1, np.int64)
    if len(e) == 0:
        return choice
    order = np.lexsort((np.arange(len(e)), e, problem))      # ties: lowest index
    first = np.ones(len(order), bool)
    first[1:] = problem[order][1:] != problem[order][:-1]
    best = order[first]
    ok = np.isfinite(e[best])
    choice[problem[best][ok]] = best[ok]
    return choice


MIN_SEGMENT = 1e-300       # a segment shorter than this (chord 1) is not representable: non_finite
COLLAPSE_ULPS = 4.0        # a world segment this many ulps of its vertices' coordinates or shorter collapses
CLEAR_ULPS = 2.0 ** 0.5 * (COLLAPSE_ULPS + 16.0)   # members this far from collapsing need no vertices
EPS = float(np.finfo(float).eps)


class SFamily(NamedTuple):
    """What s_family_solve returns: choice and solved per problem (P,), the rest per root (K,),
    every root (finite delta) in (problem, n, slot) order."""
    choice: np.ndarray          # index of the chosen root (-1: none): minimum excess (89) - 2N, ok roots
    problem: np.ndarray
    n: np.ndarray
    slot: np.ndarray            # the root's column in s_solve's rows (bracket order)
    delta: np.ndarray
    residual80: np.ndarray
    z: np.ndarray               # unit chord (ell as given)
    energy: np.ndarray
    status: np.ndarray
    energy_direct: np.ndarray
    residual91: np.ndarray
    q0: np.ndarray              # q_0 of (78), as z
    excess: np.ndarray          # (89) - 2N without cancellation (s_energy_excess)
    check: np.ndarray           # 1: an ok root the end segments cannot clear of collapsing (s_root_extras)
    solved: np.ndarray          # (P,) candidates n whose (80) was solved


def s_root_extras(delta, n, N, p, z, status, origin):
    """Per S root: q_0 (78), the excess (89) - 2N, the status (an ok root whose shortest segment
    is below MIN_SEGMENT becomes non_finite) and `check`.  q_k = z (|k - n| + delta)^p is
    monotone in |k - n|, so its extremes are those of j = 0 and J = max(n, N - n); taken in logs
    (exact where z is finite and |p| <= P_BIG).  origin: max(|x0|, |y0|) of the world start over
    the chord length.  A world segment is at least l min q / sqrt 2 in its larger coordinate,
    every coordinate at most l (origin + (N + 1) max q), and the vertices' rounding (one addition
    a vertex, the frame's rotation) a few ulps of that: an ok root clear by CLEAR_ULPS cannot
    collapse (explorer.model.problem.collapsing); check = 1 for the other ok roots (and those whose
    lengths are not exact in logs), whose vertices the host builds.  Returns (q0, excess, status,
    check)."""
    delta, p, z, origin = (np.asarray(v, np.float64) for v in (delta, p, z, origin))
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    J = np.maximum(n, N - n)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lz = np.log(z)
        q0 = np.exp(lz + p * np.log(n + delta))
        qa, qb = np.exp(lz + p * np.log(delta)), np.exp(lz + p * np.log(J + delta))
        qmin, qmax = np.minimum(qa, qb), np.maximum(qa, qb)
        exact = np.isfinite(q0) & np.isfinite(qmin) & np.isfinite(qmax) & (q0 > 0) & (np.abs(p) <= P_BIG)
        st = np.asarray(status).copy()
        st[(st == STATUS["ok"]) & exact & ~(qmin >= MIN_SEGMENT)] = STATUS["non_finite"]
        bound = origin + (N + 1.0) * qmax
        clear = np.isfinite(bound) & (qmin > 0) & (qmin > CLEAR_ULPS * EPS * bound)
        excess = s_energy_excess(delta, n, N)
    check = ((st == STATUS["ok"]) & ~(exact & clear)).astype(np.int8)
    return q0, excess, st, check


def choice_key(excess, energy):
    """The minimum-energy choice compares (89) - 2N where finite (near alpha = 1 the energies are
    2N after rounding), else the energy."""
    excess = np.asarray(excess, np.float64)
    return np.where(np.isfinite(excess), excess, np.asarray(energy, np.float64))


def lemma71_ends(theta0, theta1, N):
    """The two ends of Lemma 7.1's range (85) on n, real-valued and unordered (the one place they
    are computed): (theta0 + pi/2) / (theta0 + theta1 + pi) N and theta0 / (theta0 + theta1) N.
    NaN or inf where a denominator is 0."""
    theta0, theta1 = np.asarray(theta0, float), np.asarray(theta1, float)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return (theta0 + np.pi / 2) / (theta0 + theta1 + np.pi) * N, theta0 / (theta0 + theta1) * N


WINDOW_MARGIN = 2          # n beyond the real bounds of (85) still built (their status decides)


def s_candidate_window(theta0, theta1, N, solve_all=False):
    """(lo, hi): the n with lo <= n < hi whose candidates s_family_compose builds.  Lemma 7.1
    (85) bounds the n whose status is ok; (83)/(84) hold within ANGLE_TOL, so the window keeps
    WINDOW_MARGIN more on each side.  solve_all (also the n violating (83)/(84)), or bounds that
    are not finite: every n in 1..N-1."""
    theta0, theta1 = np.asarray(theta0, float), np.asarray(theta1, float)
    N = np.asarray(N, np.int64)
    full_lo, full_hi = np.ones(len(N), np.int64), np.maximum(N, 1)
    if solve_all:
        return full_lo, full_hi
    a, b = lemma71_ends(theta0, theta1, N)
    with np.errstate(invalid="ignore", over="ignore"):
        lo_r, hi_r = np.floor(np.minimum(a, b)) - WINDOW_MARGIN, np.ceil(np.maximum(a, b)) + WINDOW_MARGIN + 1
    finite = np.isfinite(lo_r) & np.isfinite(hi_r) & (np.abs(lo_r) < 2.0 ** 62) & (np.abs(hi_r) < 2.0 ** 62)
    lo = np.where(finite, np.maximum(full_lo, np.where(finite, lo_r, 0).astype(np.int64)), full_lo)
    hi = np.where(finite, np.minimum(full_hi, np.where(finite, hi_r, 0).astype(np.int64)), full_hi)
    return lo, np.maximum(lo, hi)


def s_family_candidates(theta0, theta1, N, solve_all=False):
    """The candidates s_family_compose builds (the window s_candidate_window, (82)-(84)), problem
    by problem in n order: (n, kappa, theta_i, status) of each, idx those it solves (status ok;
    solve_all: also those violating (83)/(84)) and pi = their problems (ascending)."""
    P = len(N)
    lo, hi = s_candidate_window(theta0, theta1, N, solve_all)
    per = hi - lo
    problem = np.repeat(np.arange(P), per)
    start = np.concatenate([[0], np.cumsum(per)[:-1]]) if P else np.zeros(0, np.int64)
    n = np.arange(len(problem)) - np.repeat(start, per) + np.repeat(lo, per)
    kappa, theta_i, status = s_candidates(theta0[problem], theta1[problem], N[problem], n)
    solvable = status == STATUS["ok"]
    if solve_all:
        solvable |= np.isin(status, (STATUS["violates_83"], STATUS["violates_84"]))
    idx = np.nonzero(solvable)[0]
    return n, kappa, theta_i, status, idx, problem[idx]


def s_family_compose(solve, choose, theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8,
                     solve_all=False) -> SFamily:
    """s_family_solve from a backend's s_solve and s_choose (the reference's own here; a device
    backend may fuse the whole)."""
    theta0, theta1, p, ell = (np.asarray(v, float) for v in (theta0, theta1, p, ell))
    N = np.asarray(N, np.int64)
    P = len(N)
    origin = np.zeros(P) if origin is None else np.asarray(origin, float)
    n, kappa, theta_i, status, idx, pi = s_family_candidates(theta0, theta1, N, solve_all)
    _, delta, res, z, energy, st, e_dir, r91 = solve(n[idx], N[pi], theta_i[idx], kappa[idx], p[pi], ell[pi],
                                                     status[idx], grid=grid, max_roots=max_roots)
    ci, ri = np.nonzero(np.isfinite(delta))
    rp, rn, d = pi[ci], n[idx][ci], np.asarray(delta[ci, ri], np.float64)
    q0, excess, rst, check = s_root_extras(d, rn, N[rp], p[rp], z[ci, ri], st[ci, ri], origin[rp])
    choice = choose(rp, choice_key(excess, energy[ci, ri]), rst, P)
    return SFamily(np.asarray(choice, np.int64), rp, rn, ri, delta[ci, ri], res[ci, ri], z[ci, ri], energy[ci, ri],
                   rst, e_dir[ci, ri], r91[ci, ri], q0, excess, check, np.bincount(pi, minlength=P))


def s_family_solve(theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False) -> SFamily:
    """The S family of each S-shaped problem (Sec. 7.2), problems in, rows out: every n in 1..N-1
    (82) with its constraints (83)/(84), the candidates inside (85) (solve_all: also those
    violating (83)/(84)) through s_solve, q_0 and the collapse check of every root
    (s_root_extras) and the minimum-energy ok root (s_choose on choice_key).

    Inputs (P,): the normalised tangent angles theta0, theta1 (explorer.model.problem.Frame), N,
    p = 1/a, the chord length ell (the pipeline solves on the unit chord) and origin
    (s_root_extras; default 0).  Returns an SFamily."""
    return s_family_compose(s_solve, s_choose, theta0, theta1, N, p, ell, origin, grid=grid, max_roots=max_roots,
                            solve_all=solve_all)


class SCells(NamedTuple):
    """What s_family_cells returns, one value per problem (P,): the summary of its S family that
    a design map's cell takes (explorer.pipeline.design), without the roots themselves."""
    count: np.ndarray           # ok roots
    energy: np.ndarray          # the chosen root's energy (89), NaN where none
    excess: np.ndarray          # its (89) - 2N, NaN where none
    n: np.ndarray               # its inflection edge n, -1 where none
    first_status: np.ndarray    # the status of the problem's first root ((n, slot) order), -1 where none
    q0_max: np.ndarray          # the largest q_0 (78) of its ok roots (unit chord), 0 where none
    check: np.ndarray           # 1: a root the host must check (SFamily.check): its rows are in `roots`
    solved: np.ndarray          # candidates n whose (80) was solved
    roots: SFamily              # the roots of the problems with check = 1 (an SFamily of the P problems)


def s_family_take(fam: SFamily, keep) -> SFamily:
    """The roots of the problems `keep` (a (P,) mask) of an SFamily, as an SFamily of the same P
    problems (choice -1 and no roots elsewhere; solved as it was)."""
    keep = np.asarray(keep, bool)
    r = np.flatnonzero(keep[np.asarray(fam.problem, np.int64)])
    new = np.full(len(fam.problem), -1, np.int64)
    new[r] = np.arange(len(r))
    choice = np.where(keep & (fam.choice >= 0), new[np.maximum(fam.choice, 0)], -1) if len(new) else fam.choice
    return SFamily(choice, *(np.asarray(f)[r] for f in fam[1:14]), fam.solved)


def s_family_join(parts, solved, real=np.float64) -> SFamily:
    """SFamily parts of disjoint problems of the same P (each an SFamily of the P problems, its
    choice -1 outside its problems) as one, in (problem, n, slot) order, with `solved` (P,)."""
    P = len(solved)
    kinds = (np.int64, np.int64, np.int64) + (real,) * 4 + (np.int64,) + (real,) * 4 + (np.int8,)
    if not parts:
        return SFamily(np.full(P, -1, np.int64), *(np.zeros(0, k) for k in kinds), np.asarray(solved, np.int64))
    fields = [np.concatenate([np.asarray(pt[i]) for pt in parts]) for i in range(1, 14)]
    choice = np.full(P, -1, np.int64)
    base = 0
    for pt in parts:
        choice = np.where(pt.choice >= 0, pt.choice + base, choice)
        base += len(pt.problem)
    order = np.argsort(fields[0], kind="stable")       # each problem's roots come from one part, in order
    inv = np.empty_like(order)
    inv[order] = np.arange(len(order))
    if len(order):
        choice = np.where(choice >= 0, inv[np.maximum(choice, 0)], -1)
    return SFamily(choice, *(f[order] for f in fields), np.asarray(solved, np.int64))


def s_cells_of(fam: SFamily, num_problems: int) -> SCells:
    """The SCells of an SFamily of num_problems problems."""
    P = int(num_problems)
    pr = np.asarray(fam.problem, np.int64)
    ok = np.asarray(fam.status) == STATUS["ok"]
    count = np.bincount(pr[ok], minlength=P).astype(np.int64)
    energy, excess = np.full(P, np.nan), np.full(P, np.nan)
    n = np.full(P, -1, np.int64)
    has = np.flatnonzero(fam.choice >= 0)
    c = fam.choice[has]
    energy[has], excess[has] = np.asarray(fam.energy, np.float64)[c], np.asarray(fam.excess, np.float64)[c]
    n[has] = np.asarray(fam.n, np.int64)[c]
    first_status = np.full(P, -1, np.int64)
    if len(pr):
        first = np.r_[True, pr[1:] != pr[:-1]]
        first_status[pr[first]] = np.asarray(fam.status, np.int64)[first]
    q0 = np.where(ok, np.nan_to_num(np.asarray(fam.q0, np.float64), nan=np.inf), 0.0)
    q0_max = np.zeros(P)
    np.maximum.at(q0_max, pr, q0)
    check = np.zeros(P, np.int8)
    check[pr[np.asarray(fam.check) != 0]] = 1
    return SCells(count, energy, excess, n, first_status, q0_max, check, np.asarray(fam.solved, np.int64),
                  s_family_take(fam, check != 0))


class SRowCells(NamedTuple):
    """What s_cells_of_rows returns, one value per problem (P,)."""
    count: np.ndarray           # ok roots
    choice_c: np.ndarray        # the chosen root's candidate (row of the rows), -1 where none
    choice_r: np.ndarray        # its slot, -1 where none
    first_status: np.ndarray    # the status of the problem's first root ((n, slot) order), -1 where none
    q0_max: np.ndarray          # the largest q_0 (78) of its ok roots, 0 where none
    check: np.ndarray           # 1: a root the host must check (SFamily.check)
    delta: np.ndarray           # the chosen root's delta, NaN where none
    energy: np.ndarray          # its energy (89), NaN where none


def s_cells_of_rows(start, n, N, p, origin, delta, z, energy, status) -> SRowCells:
    """The summary per problem (s_cells_of's) of s_solve's rows of the candidates of P problems,
    those of problem b the rows start[b]:start[b + 1] (start (P + 1,), in n order, as
    s_family_compose solves them); n, N, p, origin (C,) per candidate, delta, z, energy, status
    (C, R) s_solve's.  Every root (finite delta) gets s_root_extras; the choice is s_choose's
    on choice_key.  A device backend computes it where the rows lie (the design map's fetch)."""
    start = np.asarray(start, np.int64)
    P = len(start) - 1
    delta, z, energy = (np.asarray(v, np.float64) for v in (delta, z, energy))
    problem = np.repeat(np.arange(P), np.diff(start))
    ci, ri = np.nonzero(np.isfinite(delta))
    rp = problem[ci]
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    q0, excess, rst, check = s_root_extras(delta[ci, ri], n[ci], N[ci], np.asarray(p, float)[ci], z[ci, ri],
                                           np.asarray(status)[ci, ri], np.asarray(origin, float)[ci])
    choice = s_choose(rp, choice_key(excess, energy[ci, ri]), rst, P)
    fam = SFamily(choice, rp, n[ci], ri, delta[ci, ri], delta[ci, ri], z[ci, ri], energy[ci, ri], rst,
                  energy[ci, ri], energy[ci, ri], q0, excess, check, np.zeros(P, np.int64))
    sc = s_cells_of(fam, P)
    has = choice >= 0
    c = np.maximum(choice, 0)
    pick = lambda v, fill: np.where(has, v[c] if len(v) else fill, fill)  # noqa: E731
    return SRowCells(sc.count, pick(ci, -1), pick(ri, -1), sc.first_status, sc.q0_max, sc.check,
                     pick(delta[ci, ri], np.nan), pick(energy[ci, ri], np.nan))


def s_family_cells(theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False) -> SCells:
    """s_family_solve's summary per problem (SCells): the count of its ok roots, the chosen
    root's energy (89), excess and n, the status of its first root, the largest q_0 (78) of its
    ok roots (the caller's check of q_0 l against the float range), whether a root is flagged
    for the host's checks (SFamily.check), the candidates solved, and the roots of the flagged
    problems (an SFamily: the host checks them, and its summary is the caller's to take).  Same inputs as s_family_solve; a device backend returns these P
    values instead of every root (the design map's fetch)."""
    fam = s_family_solve(theta0, theta1, N, p, ell, origin, grid=grid, max_roots=max_roots, solve_all=solve_all)
    return s_cells_of(fam, len(np.asarray(N)))


# --------------------------------------------------------------------------------------------
# C-shaped
# --------------------------------------------------------------------------------------------

def _c_log_base(s, N):
    """log((N - k + k e^s)/N) = log b_k (so that N w_k^a = N b_k, (74)), k e^s / (N - k + k e^s)
    and the mask k <= N, k = 0..max N."""
    k = np.arange(int(np.max(N)) + 1)
    shape = s.shape + (len(k),)
    Nb = np.asarray(N).reshape(s.shape[:1] + (1,) * (s.ndim - 1) + (1,))
    kb = k.reshape((1,) * s.ndim + (-1,))
    with np.errstate(divide="ignore"):
        lg = np.logaddexp(np.log(np.maximum(Nb - kb, 0).astype(float)), np.log(kb.astype(float)) + s[..., None])
    lgn = lg - np.log(Nb.astype(float))
    with np.errstate(divide="ignore", invalid="ignore"):
        sig = np.nan_to_num(np.exp(np.log(kb.astype(float)) + s[..., None] - lg))   # k e^s / (N - k + k e^s)
    active = np.broadcast_to(kb <= Nb, shape)
    return lgn, sig, active, Nb, kb


def _c_log_w(s, N, a):
    """log w_k = (1/a) log((N - k + k e^s)/N), k = 0..max N; -inf padding beyond N.

    Near alpha = 1 (|1/a| > P_BIG) the roots have s = a log(beta) ~ a and log b_k ~ (k/N) s is
    divided by a: it is taken as log1p(u_k expm1(s)), u_k = k/N, accurate relative to itself
    (the logaddexp form carries an absolute error ~1e-16, ~1e-16/|a| in log w_k), where
    u_k expm1(s) >= -1/2 (else b_k < 1/2 and the logaddexp form is as accurate)."""
    lgn, sig, active, Nb, kb = _c_log_base(s, N)
    a_ = np.asarray(a, float).reshape(Nb.shape)
    big = np.abs(a_) * P_BIG < 1.0
    if np.any(big):
        x = (np.minimum(kb, Nb) / Nb) * np.expm1(s[..., None])
        lgn = np.where(big & (x >= -0.5), np.log1p(np.maximum(x, -0.5)), lgn)
    logw = lgn / a_
    return np.where(active, logw, -np.inf), sig, active


def c_residual(s, N, theta0, kappa, a):
    """Scaled (72), (71) and d(72)/ds at s = a log(beta).

    s: (B,) or (B, M); N, theta0 (normalised, > 0), kappa (> 0), a: (B,).  Segment k points
    at theta0 - k kappa (71)(72).  Returns (F, G, dFds) scaled by 1/max_k w_k.
    """
    s = np.asarray(s, float)
    if s.size == 0:
        return s.copy(), s.copy(), s.copy()
    s2 = s.reshape(len(N), -1)
    logw, sig, active = _c_log_w(s2, N, a)
    lmax = np.max(logw, axis=-1, keepdims=True)
    w = np.exp(logw - lmax)
    k = np.arange(logw.shape[-1])
    phi = np.asarray(theta0, float)[:, None] - k[None, :] * np.asarray(kappa, float)[:, None]
    sin_phi = np.where(active[:, 0, :], np.sin(phi), 0.0)[:, None, :]
    cos_phi = np.where(active[:, 0, :], np.cos(phi), 0.0)[:, None, :]
    F = row_sum(w * sin_phi, axis=-1)
    G = row_sum(w * cos_phi, axis=-1)
    dF = row_sum(w * sig * sin_phi, axis=-1) / np.asarray(a, float)[:, None]
    return F.reshape(s.shape), G.reshape(s.shape), dF.reshape(s.shape)


def c_level_residual(s, N, theta0, kappa, a, level):
    """The level-j function of the C derivative cascade and its s-derivative, scaled.

    With x = e^s and u_k = k/N, (72) is F = sum_k c_k ((1 - u_k) + u_k x)^p (c_root_bound), and
    d^j F / dx^j = p (p-1) .. (p-j+1) G_j with G_j(x) = sum_k c_k u_k^j ((1 - u_k) + u_k x)^(p-j)
    (the k = 0 term drops out for j >= 1); dG_j/dx = (p - j) G_(j+1), and x dG_j/dx =
    (p - j) sum_k c_k sig_k (term k), sig_k = k x / (N - k + k x).  The log of term k is
    (p - j) log b_k + j (log k - log N) (_c_log_base); both sums are scaled by 1 / max_k term_k.
    level: int j >= 1 (for j = 0 use c_residual).  Returns (G_j, dG_j/ds), shape of s.
    """
    s = np.asarray(s, float)
    if s.size == 0:
        return s.copy(), s.copy()
    s2 = s.reshape(len(N), -1)
    lgn, sig, active, Nb, kb = _c_log_base(s2, N)
    j = float(level)
    e = (1.0 / np.asarray(a, float)).reshape(Nb.shape) - j
    with np.errstate(divide="ignore"):
        lu = np.log(kb.astype(float)) - np.log(Nb.astype(float))
    logt = np.where(active, e * lgn + j * lu, -np.inf)
    lmax = np.max(logt, axis=-1, keepdims=True)
    t = np.exp(logt - lmax)
    k = np.arange(logt.shape[-1])
    phi = np.asarray(theta0, float)[:, None] - k[None, :] * np.asarray(kappa, float)[:, None]
    sin_phi = np.where(active[:, 0, :], np.sin(phi), 0.0)[:, None, :]
    G = row_sum(t * sin_phi, axis=-1)
    dG = row_sum(t * sig * sin_phi, axis=-1) * e[:, :, 0]
    return G.reshape(s.shape), dG.reshape(s.shape)


def c_span(N, a):
    """Half-width S of the s-interval beyond which (72) has reached its limits to ~e^-36:
    there the k = 0 or k = N term exceeds the others by e^36 N, from |p| log(1 + (e^S - 1)/N) >=
    36 + log N.  Near alpha = 1 that holds from S = 2 |a| N (36 + log N) on (log(1 + x) >= x/2,
    x = S/N <= 1), where this is smaller: |log beta| <= 2 N (36 + log N), ~N times the largest
    ratio of the log spiral's q_(k+1)/q_k that (72) can tell apart."""
    N, a = np.asarray(N, float), np.abs(np.asarray(a, float))
    L = 36.0 + np.log(N)
    S = np.maximum(1.0, a) * L
    near = 2.0 * a * L <= 1.0
    return np.where(near, np.minimum(S, 2.0 * a * N * L), S)


def c_grid_step(a, grid_step=0.25):
    """The grid step in s of c_bracket_roots: grid_step, times P_BIG |a| where that is below 1
    (near alpha = 1, where (72) changes on the scale |a| in s: grid_step P_BIG in log beta)."""
    return grid_step * np.minimum(1.0, P_BIG * np.abs(np.asarray(a, float)))


def c_bracket_roots(N, theta0, kappa, a, grid_step=0.25, max_roots=8):
    """Bracket every sign change of (72) in s over [-S, S]: from the signs at -S and S where
    c_root_bound allows at most one (the coefficients change sign at most once, every a);
    where one of those signs is 0 and p = 1/a > 0, by the derivative cascade
    (_c_bracket_cascade), without a grid; else on a grid of step c_grid_step(a, grid_step)
    (hidden pairs included; the grid size is the batch's largest span over step)."""
    N = np.asarray(N, np.int64)
    theta0, kappa, a = (np.asarray(v, float) for v in (theta0, kappa, a))
    B = len(N)
    S = c_span(N, a)
    lo = np.full((B, max_roots), np.nan)
    hi = np.full((B, max_roots), np.nan)
    count = np.zeros(B, np.int32)
    ends = np.stack([-S, S], axis=1) if B else np.zeros((0, 2))
    F_ends, _, _ = c_residual(ends, N, theta0, kappa, a)
    bound = c_root_bound(N, theta0, kappa, a)
    scan = _bound_brackets(bound, ends, F_ends, lo, hi, count)
    m = _derivatives(1.0 / a)
    cascade = scan & cascade_applies(bound, m, max_roots)
    if cascade.any():
        i = np.nonzero(cascade)[0]
        lo[i], hi[i], count[i] = _c_bracket_cascade(N[i], theta0[i], kappa[i], a[i], m[i], max_roots)
        scan &= ~cascade
    if scan.any():
        i = np.nonzero(scan)[0]
        M = int(np.ceil(2 * np.max(S / c_grid_step(a, grid_step)))) + 1    # the batch's grid size
        lo[i], hi[i], count[i] = _c_bracket_grid(N[i], theta0[i], kappa[i], a[i], M, max_roots)
    return lo, hi, count


def _c_level(s, N, theta0, kappa, a, level):
    """(G_level, dG_level/ds) scaled: (72) and its s-derivative for level 0 (c_residual)."""
    if level == 0:
        F, _, dF = c_residual(s, N, theta0, kappa, a)
        return F, dF
    return c_level_residual(s, N, theta0, kappa, a, level)


def _c_bracket_cascade(N, theta0, kappa, a, m, max_roots):
    """Brackets of every root of (72) in [-S, S] from its x-derivatives (x = e^s), no grid (p > 0).

    d^j F / dx^j = p (p-1) .. (p-j+1) G_j (c_level_residual), the factor positive for
    j <= m = ceil(p).  G_m = sum_(k>=1) c_k u_k^m ((1 - u_k) + u_k x)^(p-m) has at most
    S^-(c) <= 1 zero (the kernel of c_root_bound with p - m <= 0; a constant for integer p),
    so its signs at -S and S find it.  Between consecutive zeros of G_(j+1), G_j is monotone
    (dG_j/dx = (p - j) G_(j+1), and x = e^s is increasing), so each such piece holds at most one
    zero of G_j, found from the signs at the piece's ends and refined (c_refine_roots at level
    j); the zeros of G_1 cut [-S, S] into the pieces that bracket the roots of (72) = G_0.  A
    sign 0 at a point is a root there (bracket [x, x]).  As reference._bracket_cascade (80).
    """
    args = (N, theta0, kappa, a)
    S = c_span(N, a)
    return _cascade(-S, S, m, max_roots,
                    lambda pts, k: _c_level(np.where(np.isfinite(pts), pts, 0.0), *args, k)[0],
                    lambda k, lo, hi: c_refine_roots(*args, lo, hi, level=k))


def _c_bracket_grid(N, theta0, kappa, a, M, max_roots):
    B = len(N)
    S = c_span(N, a)
    s = -S[:, None] + 2 * S[:, None] * np.linspace(0.0, 1.0, M)[None, :]
    F, _, dF = c_residual(s, N, theta0, kappa, a)
    sg = np.sign(F)
    lo_list = [[] for _ in range(B)]
    hi_list = [[] for _ in range(B)]
    for c, m in zip(*np.nonzero(sg[:, :-1] * sg[:, 1:] <= 0)):
        if sg[c, m] == 0 and m > 0:
            continue
        lo_list[c].append(s[c, m])
        hi_list[c].append(s[c, m + 1] if sg[c, m] != 0 else s[c, m])
    cs, ms = np.nonzero(_dips(sg, np.abs(F)))
    if len(cs):                          # every dip bisected at once: 60 halvings of [m - 1, m + 1]
        ms = ms + 1
        args = (N[cs], theta0[cs], kappa[cs], a[cs])
        sa, sb, sign = s[cs, ms - 1], s[cs, ms + 1], sg[cs, ms]
        for _ in range(60):
            sm = 0.5 * (sa + sb)
            Fm, _, dFm = c_residual(sm, *args)
            # derivative of the scaled F: dF - F * d(lmax)/ds; lmax = max(0, s/a)
            dl = np.where(sm / args[3] > 0, 1.0 / args[3], 0.0)
            left = (dFm - Fm * dl) * sign < 0
            sa, sb = np.where(left, sm, sa), np.where(left, sb, sm)
        sm = 0.5 * (sa + sb)
        Fm, _, _ = c_residual(sm, *args)
        for c, m, x, keep in zip(cs, ms, sm, Fm * sign <= 0):
            if keep:
                lo_list[c] += [s[c, m - 1], x]
                hi_list[c] += [x, s[c, m + 1]]
    return _pack_brackets(lo_list, hi_list, max_roots)


def c_refine_roots(N, theta0, kappa, a, lo, hi, level=0):
    """Refine bracketed roots of (72) in s: safeguarded Newton/bisection.  Returns s (B, R).
    level j >= 1: the roots of G_j of the derivative cascade instead (c_level_residual).
    Each iteration evaluates only the brackets still open (the others are final).  A Newton
    step is taken where it lands inside the bracket and is at most half the step before the
    last (rtsafe's rule), else the midpoint: near alpha = 1 (|p| ~ 1e3) (72) is flat at
    (scaled) F ~ c_N over most of [-S, S] and Newton alone creeps there by |a| a step.  The
    tolerance is relative to max(1, |s|), to max(|a|, |s|) where |1/a| > P_BIG: there the
    roots have s = a log(beta) ~ a, and log(beta) is found to the same relative accuracy."""
    B, R = lo.shape
    rep = lambda v: np.repeat(np.asarray(v), R)  # noqa: E731
    args = (rep(N), rep(theta0), rep(kappa), rep(a))
    x0, x1 = lo.ravel().copy(), hi.ravel().copy()
    valid = np.isfinite(x0) & np.isfinite(x1)
    x0, x1 = np.where(valid, x0, 0.0), np.where(valid, x1, 0.0)
    x = np.where(x0 == x1, x0, 0.5 * (x0 + x1))
    done = ~valid | (x0 == x1)
    live = np.nonzero(~done)[0]
    f0 = np.zeros(len(x0))
    dx = np.abs(x1 - x0)                               # the last step and the one before it
    dxold = dx.copy()
    a_abs = np.abs(args[3])
    unit = np.where(a_abs * P_BIG < 1.0, a_abs, 1.0)   # the scale of s (docstring)
    if len(live):
        f0[live], _ = _c_level(x0[live], *(v[live] for v in args), level)
    for _ in range(REFINE_MAXITER):
        if not len(live):
            break
        i = live
        f, df = _c_level(x[i], *(v[i] for v in args), level)
        same = np.sign(f) == np.sign(f0[i])
        x0[i] = np.where(same, x[i], x0[i])
        f0[i] = np.where(same, f, f0[i])
        x1[i] = np.where(~same, x[i], x1[i])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            xn = x[i] - f / df                         # (inf where df ~ 0: bisection)
        bad = ~np.isfinite(xn) | (xn <= np.minimum(x0[i], x1[i])) | (xn >= np.maximum(x0[i], x1[i]))
        bad |= np.abs(xn - x[i]) > 0.5 * dxold[i]
        xn = np.where(bad, 0.5 * (x0[i] + x1[i]), xn)
        xn = np.where(f == 0, x[i], xn)
        step = np.abs(xn - x[i])
        dxold[i], dx[i] = dx[i], step
        x[i] = xn
        fin = ((f == 0) | (step < REFINE_TOL * np.maximum(unit[i], np.abs(xn)))
               | (np.abs(x1[i] - x0[i]) < REFINE_TOL * unit[i]))
        live = i[~fin]
    return np.where(valid, x, np.nan).reshape(B, R)


def c_segment_lengths(s, ell, N, theta0, kappa, a):
    """q_k (74) with q_0 from (71); returns (q (B, maxN+1), q0 (B,))."""
    s = np.asarray(s, float)
    logw, _, active = _c_log_w(s[:, None], N, a)
    logw = logw[:, 0, :]
    k = np.arange(logw.shape[-1])
    phi = np.asarray(theta0, float)[:, None] - k[None, :] * np.asarray(kappa, float)[:, None]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # beyond float64: inf, non_finite
        w = np.exp(logw)
        G = row_sum(np.where(active[:, 0, :], w * np.cos(phi), 0.0), axis=-1)
        q0 = np.asarray(ell, float) / G
        return np.where(active[:, 0, :], q0[:, None] * w, np.nan), q0


def c_evaluate(s, ell, N, theta0, kappa, a):
    """Per root s of (72): beta = q_N/q_0, q_0 (71), energy (closed form, c_energy), the direct
    energy (87), max |(91) residual| over k = 1..N-1 and the status (ok, q0_nonpositive,
    non_finite).  All inputs and outputs have shape (B,); energy_direct and the residual are
    NaN where the status is not ok."""
    s, a = np.asarray(s, float), np.asarray(a, float)
    N = np.asarray(N, np.int64)
    B = len(s)
    q, q0 = c_segment_lengths(s, ell, N, theta0, kappa, a) if B else (np.zeros((0, 1)), np.zeros(0))
    with np.errstate(over="ignore", invalid="ignore"):
        beta = np.where(np.abs(s / a) < 700, np.exp(np.clip(s / a, -700, 700)), np.inf)
    energy = c_energy(s, N)
    status = np.full(B, STATUS["ok"], np.int32)
    k = np.arange(q.shape[1])[None, :]
    valid = k <= N[:, None]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        finite = np.all(np.where(valid, np.isfinite(q) & (q > 0), True), axis=1) & np.isfinite(beta)
        status[~finite] = STATUS["non_finite"]
        status[~(q0 > 0)] = STATUS["q0_nonpositive"]
        # (87) with lambda from (92), and (53) at k = 1..N-1, on padded rows (as energy_direct_from_q)
        Q = row_power(np.where(valid, q, 1.0), a[:, None])
        u_a = Q[:, 1:] / Q[:, :-1]
        rows = np.arange(B)
        Q0, QN = Q[:, 0], Q[rows, N]
        lam = (Q[:, 1] - Q[:, 0]) ** 2 / (Q0 * QN)
        term = u_a + 1.0 / u_a + lam[:, None] * (Q0 * QN)[:, None] / (Q[:, :-1] * Q[:, 1:])
        e_dir = row_sum(np.where(k[:, 1:] <= N[:, None], term, 0.0), axis=1)
        ric = u_a[:, 1:] + 1.0 / u_a[:, :-1] - 2.0
        res = np.max(np.where(k[:, 2:] <= N[:, None], np.abs(ric), 0.0), axis=1, initial=0.0)
    ok = status == STATUS["ok"]
    e_dir, res = np.where(ok, e_dir, np.nan), np.where(ok, res, np.nan)
    return beta, q0, energy, e_dir, res, status


def c_energy(s, N):
    """Closed form of (87) for the C-shaped dLAC, derived as Prop. 7.2 with (q_k)^a linear (74):
    2N + 2 (beta^a - 1)^2 / (N beta^a) = 2N + (8/N) sinh^2(s/2), s = a log(beta)."""
    with np.errstate(over="ignore"):             # |s| > ~1420: inf (the member is non_finite)
        return 2.0 * N + 8.0 / N * np.sinh(0.5 * np.asarray(s, float)) ** 2


def c_vertices(s, N, theta0, kappa, a):
    """Vertices gamma_0..gamma_{N+1} (73) of the unit-chord C-shaped dLAC at roots s of (72):
    q_k from (74) with q_0 from (71) (l = 1), gamma_{k+1} = gamma_k + q_k (cos, sin)(theta0 - k kappa).
    All inputs (n,); returns (n, max N + 2, 2), NaN beyond N + 2 (explorer.model.problem.polyline)."""
    s, N = np.asarray(s, float), np.asarray(N, np.int64)
    n = len(s)
    if n == 0:
        return np.zeros((0, int(np.max(N, initial=0)) + 2, 2))
    q, _ = c_segment_lengths(s, np.ones(n), N, theta0, kappa, a)
    phi = np.asarray(theta0, float)[:, None] - np.arange(q.shape[1])[None, :] * np.asarray(kappa, float)[:, None]
    return polyline(q, phi)


def polyline(q, phi):
    """Vertices gamma_0 = 0, gamma_{k+1} = gamma_k + q_k (cos phi_k, sin phi_k) (73) along the last
    axis of q and phi (segment lengths and directions, any leading shape: one member (K,) or a
    batch (B, K)); returns (..., K + 1, 2).  The one construction of a member's vertices (the
    C kernels' c_vertices, explorer.model.forms for every other member)."""
    q, phi = np.asarray(q, float), np.asarray(phi, float)
    steps = np.stack([q * np.cos(phi), q * np.sin(phi)], axis=-1)
    start = np.zeros(steps.shape[:-2] + (1, 2))
    return np.concatenate([start, np.cumsum(steps, axis=-2)], axis=-2)


def c_energy_excess(s, N):
    """c_energy - 2N = (8/N) sinh^2(s/2), without the cancellation (s_energy_excess)."""
    with np.errstate(over="ignore"):
        return 8.0 / N * np.sinh(0.5 * np.asarray(s, float)) ** 2


def c_clear_of_collapse(q0, beta, N, ell, origin) -> np.ndarray:
    """C rows whose members cannot collapse (explorer.pipeline.solve.collapsed_rows), from their
    end segments alone: q_k is monotone in k (74), so its extremes are q_0 and q_0 beta.  A
    world segment is at least l min q / sqrt 2 in its larger coordinate, every coordinate at
    most max(|x0|, |y0|) + l (N + 1) max q, and the vertices' rounding a few ulps of that
    (CLEAR_ULPS; the S rows' own check is s_root_extras)."""
    with np.errstate(all="ignore"):
        qa = np.asarray(q0, np.float64)
        qb = qa * beta
        qmin, qmax = np.minimum(qa, qb), np.maximum(qa, qb)          # NaN propagates, as min/max do
        bound = origin + ell * (N + 1.0) * qmax
        return np.isfinite(bound) & (qmin > 0) & (ell * qmin > CLEAR_ULPS * EPS * bound)


class CCells(NamedTuple):
    """What c_cells returns, one value per curve (B,): the summary of its c_solve rows that a
    design map's cell takes (explorer.pipeline.design), without the rows themselves."""
    count: np.ndarray           # ok roots
    choice: np.ndarray          # the chosen root's slot (minimum choice_key of the ok roots), -1 where none
    first_status: np.ndarray    # the status of the curve's first root (slot order), -1 where none
    check: np.ndarray           # 1: an ok root c_clear_of_collapse does not clear: the host checks the curve
    s: np.ndarray               # the chosen root's s (72), NaN where none
    energy: np.ndarray          # its energy, NaN where none


def c_cells(s, beta, q0, energy, status, N, ell, origin) -> CCells:
    """The summary per curve of c_solve's rows (s, beta, q0, energy, status: (B, R), unit chord)
    as explorer.pipeline.solve.solve_c and the design map's cell_columns take them: a root's
    status becomes non_finite where its energy is not finite or its shortest segment (q_0 or
    q_0 beta, (74)) is below MIN_SEGMENT, and (the curve's check aside) where q_0 ell (the
    world chord ell) leaves the float range; check = 1 where an ok root is not clear of
    collapsing (c_clear_of_collapse, origin = max(|x0|, |y0|)): the host solves that curve
    again and checks its vertices.  The choice: the minimum choice_key(c_energy_excess,
    energy) of the ok roots, ties to the lower slot.  Returns a CCells."""
    s, beta, q0, energy = (np.asarray(v, np.float64) for v in (s, beta, q0, energy))
    st = np.asarray(status, np.int64).copy()
    N, ell, origin = np.asarray(N, np.int64), np.asarray(ell, np.float64), np.asarray(origin, np.float64)
    B, R = s.shape if s.ndim == 2 else (len(N), 0)
    valid = np.isfinite(s)
    ok = lambda: st == STATUS["ok"]  # noqa: E731
    with np.errstate(over="ignore", invalid="ignore"):
        st[ok() & ~np.isfinite(energy)] = STATUS["non_finite"]
        st[ok() & ~(q0 * np.minimum(1.0, beta) >= MIN_SEGMENT)] = STATUS["non_finite"]
        Nr = np.broadcast_to(N[:, None], (B, R))
        bi, ri = np.nonzero(ok())
        unclear = ~c_clear_of_collapse(q0[bi, ri], beta[bi, ri], N[bi], ell[bi], origin[bi])
        check = np.zeros(B, np.int8)
        check[bi[unclear]] = 1
        st[ok() & ~np.isfinite(q0 * ell[:, None]) & np.isfinite(q0)] = STATUS["non_finite"]
        key = choice_key(c_energy_excess(s, Nr), energy)
        key = np.where(ok() & ~np.isnan(key), key, np.inf)            # s_choose: the ok roots, NaN last
    count = np.sum(ok(), axis=1).astype(np.int64)
    choice = np.argmin(key, axis=1) if R else np.zeros(B, np.int64)     # the first minimum
    has = np.isfinite(key[np.arange(B), choice]) if R else np.zeros(B, bool)
    choice = np.where(has, choice, -1)
    first = np.argmax(valid, axis=1) if R else np.zeros(B, np.int64)
    any_ = valid.any(axis=1) if R else np.zeros(B, bool)
    first_status = np.where(any_, st[np.arange(B), first] if R else 0, -1)
    pick = lambda v: np.where(has, v[np.arange(B), np.maximum(choice, 0)] if R else np.nan, np.nan)  # noqa: E731
    return CCells(count, choice.astype(np.int64), first_status.astype(np.int64), check, pick(s), pick(energy))


def c_solve_cells(N, theta0, kappa, a, ell, world_ell, origin, max_roots=8) -> CCells:
    """c_solve's summary per curve (c_cells: the count of its ok roots, the chosen root's slot,
    s and energy, the status of its first root, the collapse check), c_solve's inputs (ell:
    the chord the rows are solved on) and the world chord world_ell and origin of c_cells.  A
    device backend returns these B values instead of every root and its vertices (the design
    map's fetch of its C problems)."""
    out = c_solve(N, theta0, kappa, a, ell, max_roots=max_roots)
    return c_cells(out[1], out[2], out[3], out[4], out[7], N, world_ell, origin)


def c_solve(N, theta0, kappa, a, ell, max_roots=8):
    """Fused C-shaped solve (Sec. 7.1): every root of (72), its evaluation and its vertices.

    Inputs (B,) as c_bracket_roots, plus the chord length ell (71).  Returns
      count (B,)           number of roots found (c_bracket_roots)
      s (B, R)             roots a log(beta) of (72), ascending, NaN beyond count (c_refine_roots)
      beta, q0, energy, energy_direct, residual91 (B, R)   c_evaluate at each root, NaN beyond count
      status (B, R)        c_evaluate's status, -1 beyond count
      vertices (n, max N + 2, 2)   the vertices (73) of the unit-chord curve (gamma_{N+1} = (1, 0))
                           of each root, rows in the order of numpy.nonzero(numpy.isfinite(s))
                           (curve-major), NaN beyond N + 2 (c_vertices)
    with R = max_roots.  This composition is the reference of the fused device kernels.
    """
    N = np.asarray(N, np.int64)
    theta0, kappa, a, ell = (np.asarray(v, float) for v in (theta0, kappa, a, ell))
    B, R = len(N), int(max_roots)
    nan = np.full((B, R), np.nan)
    outs = [nan.copy() for _ in range(5)]
    status = np.full((B, R), -1, np.int32)
    if B == 0:
        return (np.zeros(0, np.int32), nan, *outs, status, c_vertices(np.zeros(0), N, theta0, kappa, a))
    lo, hi, count = c_bracket_roots(N, theta0, kappa, a, max_roots=R)
    s = c_refine_roots(N, theta0, kappa, a, lo, hi)
    bi, ri = np.nonzero(np.isfinite(s))
    if not len(bi):                                   # no curve of the batch has a root
        return (count, s, *outs, status, np.full((0, int(np.max(N)) + 2, 2), np.nan))
    ev = c_evaluate(s[bi, ri], ell[bi], N[bi], theta0[bi], kappa[bi], a[bi])
    for o, v in zip(outs, ev[:5]):
        o[bi, ri] = v
    status[bi, ri] = ev[5]
    vertices = c_vertices(s[bi, ri], N[bi], theta0[bi], kappa[bi], a[bi])
    vertices = np.pad(vertices, ((0, 0), (0, int(np.max(N)) + 2 - vertices.shape[1]), (0, 0)),
                      constant_values=np.nan)
    return (count, s, *outs, status, vertices)
