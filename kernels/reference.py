"""numpy reference of every kernel operation (float64, vectorised over candidates).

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

C-shaped dLAC (Sec. 7.1).  (q_k)^a is linear in k (74); with q_N = beta q_0 and
s = a log(beta) the segment ratios are w_k = q_k/q_0 = ((N - k + k e^s)/N)^(1/a), and (72)
reads F(s) = sum_k w_k sin(theta0 - k kappa) = 0.  F is scaled by max_k w_k.
"""
from __future__ import annotations

import numpy as np

# Status codes shared by every backend (kernels return the integer, explorer the name).
STATUS_NAMES = (
    "ok",                 # 0
    "no_root",            # 1  (80) has no root delta in (0, inf)
    "z_nonpositive",      # 2  (79) gives z <= 0
    "violates_83",        # 3  theta_I < -pi/2
    "violates_84",        # 4  theta_I > 0
    "kappa_nonpositive",  # 5  (82) gives kappa <= 0
    "n_equals_N_over_2",  # 6  (82) undefined
    "non_finite",         # 7  overflow in float64 for this alpha and N
    "q0_nonpositive",     # 8  C-shaped: (71) gives q_0 <= 0
)
STATUS = {name: i for i, name in enumerate(STATUS_NAMES)}

ANGLE_TOL = 1e-12          # tolerance on (83) and (84), radians
T_LIMIT = 690.0            # |log delta| beyond this is outside float64
REFINE_TOL = 1e-14         # stop when the Newton/bisection step in log(delta) is below this
REFINE_MAXITER = 200
DIP_TOL = 1e-12            # a local minimum of |f| on the grid must dip by this much (relative)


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


def _log_rho(delta, p):
    return np.where(p < 0, np.log(delta), np.log1p(delta))


def s_residual(delta, n, N, theta_i, kappa, p):
    """Scaled (80), (79) and d(80)/d(log delta) at delta.

    delta: shape (C,) or (C, M); n, N, theta_i, kappa, p: shape (C,).
    Returns (f, g, dfdt), each shaped like delta and multiplied by rho^-p (see module doc).
    """
    delta = np.asarray(delta, float)
    if delta.size == 0:
        return delta.copy(), delta.copy(), delta.copy()
    d = delta.reshape(len(n), -1)
    n_, N_ = np.asarray(n)[:, None], np.asarray(N)[:, None]
    ti, ka, p_ = (np.asarray(v, float)[:, None] for v in (theta_i, kappa, p))
    log_rho = _log_rho(d, p_)
    f = np.zeros_like(d)
    g = np.zeros_like(d)
    dfdt = np.zeros_like(d)
    for k in range(int(np.max(N)) + 1):
        j = _term_index(k, n_)
        active = k <= N_
        w = np.exp(p_ * (np.log(j + d) - log_rho))       # ((j + delta)/rho)^p
        s = np.where(active, np.sin(ti + j * ka), 0.0)
        c = np.where(active, np.cos(ti + j * ka), 0.0)
        f += w * s
        g += w * c
        dfdt += (p_ * d / (j + d)) * w * s
    return f.reshape(delta.shape), g.reshape(delta.shape), dfdt.reshape(delta.shape)


def s_energy(delta, n, N):
    """Closed form (89) of the discrete fairing energy (87)."""
    return 2.0 * N + 2.0 * (2.0 / delta - 1.0 / (n + delta) - 1.0 / (N - n + delta))


def s_tail_bounds(n, N, theta_i, kappa, p):
    """log(delta) interval [t_lo, t_hi] outside which (80) provably has no root.

    Near 0 and near infinity the scaled (80) tends to a limit L; a bound B(delta) on its
    distance to L holds on the whole tail, so |L| > B(delta_lo) certifies that no sign change
    lies in (0, delta_lo) (likewise beyond delta_hi).  Returns (t_lo, t_hi, certified).
    """
    n, N = np.asarray(n, np.int64), np.asarray(N, np.int64)
    theta_i, kappa, p = (np.asarray(v, float) for v in (theta_i, kappa, p))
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
    H = np.sum(np.where(nz, jn ** -pa, 0.0), axis=1)
    L0 = np.abs(np.sin(theta_i))
    with np.errstate(divide="ignore"):
        t_a = (np.log(L0 / (2.0 * H))) / np.abs(p)
    # theta_I == 0 or p > 0: unscaled f -> f(0+) = sum_{j>0} j^p sin(phi_j);
    # |f(delta) - f(0+)| <= delta^p |sin theta_I| [p > 0] + delta * |p| * sum_j max(j, j+1)^(p-1)
    F0 = np.abs(np.sum(np.where(nz, jn ** p[:, None] * sin_phi, 0.0), axis=1))
    P1 = np.abs(p) * np.sum(np.where(nz, np.maximum(jn ** (p[:, None] - 1), (jn + 1) ** (p[:, None] - 1)), 0.0), axis=1)
    with np.errstate(divide="ignore"):
        t_b = np.minimum(0.0, np.log(F0 / (4.0 * P1)))
        t_c = np.where(neg, 0.0, np.log(F0 / 4.0) / np.where(neg, 1.0, p))  # delta^p <= F0/4
    t_b = np.minimum(t_b, t_c)
    use_a = neg & (t_a > -T_LIMIT)
    t_lo = np.where(use_a, t_a, t_b)
    bad_lo = ~np.isfinite(t_lo) | (t_lo < -T_LIMIT)
    certified &= ~bad_lo
    t_lo = np.where(bad_lo, -T_LIMIT, np.minimum(t_lo, 0.0))

    # delta -> inf: scaled f -> S0 = sum_k sin(phi_k); |(1+x)^p - 1| <= |p| x max(1, 2^(p-1)), x <= 1
    S0 = np.abs(np.sum(sin_phi, axis=1))
    J = np.sum(np.where(active, j, 0.0), axis=1)
    jmax = np.max(np.where(active, j, 0.0), axis=1)
    cfac = np.maximum(1.0, 2.0 ** (p - 1.0))
    with np.errstate(divide="ignore"):
        t_hi = np.log(np.maximum(np.maximum(jmax, 1.0), 2.0 * np.abs(p) * cfac * J / S0))
    bad_hi = ~np.isfinite(t_hi) | (t_hi > T_LIMIT)
    certified &= ~bad_hi
    t_hi = np.where(bad_hi, T_LIMIT, t_hi)
    return t_lo, t_hi, certified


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
    """d/dt of the scaled f (the scale rho^-p depends on t too)."""
    dlogw = np.where(p < 0, -p, -p * delta / (1.0 + delta))
    return dfdt + f * dlogw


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
    exceeds half the step before the last, the midpoint.

    lo, hi: brackets in log(delta), shape (C, R) (NaN = no bracket).  Returns delta (C, R).
    """
    C, R = lo.shape
    rep = lambda v: np.repeat(np.asarray(v), R)
    args = (rep(n), rep(N), rep(theta_i), rep(kappa), rep(p))
    a, b = lo.ravel().copy(), hi.ravel().copy()
    valid = np.isfinite(a) & np.isfinite(b)
    a, b = np.where(valid, a, 0.0), np.where(valid, b, 0.0)
    fa, _, _ = s_residual(np.exp(a), *args)
    fb, _, _ = s_residual(np.exp(b), *args)
    side = np.zeros(len(a), np.int8)                  # which end moved last (Illinois)
    x = 0.5 * (a + b)
    dx = np.abs(b - a)                                # the last step and the one before it
    dxold = dx.copy()
    done = ~valid | (a == b)
    x = np.where(a == b, a, x)
    for _ in range(REFINE_MAXITER):
        if done.all():
            break
        f, _, dfdt = s_residual(np.exp(x), *args)
        same = (np.sign(f) == np.sign(fa)) & ~done
        other = (np.sign(f) != np.sign(fa)) & ~done
        a, fa = np.where(same, x, a), np.where(same, f, fa)
        b, fb = np.where(other, x, b), np.where(other, f, fb)
        fb = np.where(same & (side == 1), 0.5 * fb, fb)       # an end kept twice: halve its value
        fa = np.where(other & (side == -1), 0.5 * fa, fa)
        side = np.where(same, 1, np.where(other, -1, side)).astype(np.int8)
        xn = _newton_falsi_bisect(x, f, dfdt, a, b, fa, fb, 0.5 * dxold)
        xn = np.where(f == 0, x, xn)                  # an exact root stays where it is
        step = np.abs(xn - x)
        dxold, dx = np.where(done, dxold, dx), np.where(done, dx, step)
        x = np.where(done, x, xn)
        done |= (f == 0) | (step < REFINE_TOL * np.maximum(1.0, np.abs(x))) | (np.abs(b - a) < REFINE_TOL)
    return np.where(valid, np.exp(x), np.nan).reshape(C, R)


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
    whose z is not positive gets z_nonpositive.  Returns (residual80, z, energy, status).
    Shapes follow delta, (C,) or (C, M).
    """
    delta = np.asarray(delta, float)
    f, g, _ = s_residual(delta, n, N, theta_i, kappa, p)
    shape = (-1,) + (1,) * (delta.ndim - 1)
    p_, n_, N_ = (np.asarray(v).reshape(shape) for v in (p, n, N))
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        log_rho = _log_rho(delta, p_)
        z = np.asarray(ell, float).reshape(shape) * np.exp(-p_ * log_rho) / g   # l/g, g unscaled
        energy = s_energy(delta, n_, N_)
    st = np.broadcast_to(np.asarray(status).reshape(shape), delta.shape).copy()
    st[(st == STATUS["ok"]) & ~(z > 0)] = STATUS["z_nonpositive"]
    st[(st == STATUS["ok"]) & ~(np.isfinite(z) & np.isfinite(energy))] = STATUS["non_finite"]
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


def s_segment_lengths(delta, z, n, N, p):
    """q_k = z (|k - n| + delta)^p (78), k = 0..N; padded with NaN beyond each N."""
    k = np.arange(int(np.max(N)) + 1)[None, :]
    n_, N_ = np.asarray(n)[:, None], np.asarray(N)[:, None]
    q = np.asarray(z, float)[:, None] * (np.abs(k - n_) + np.asarray(delta, float)[:, None]) ** np.asarray(p, float)[:, None]
    return np.where(k <= N_, q, np.nan)


def energy_direct_from_q(q, a):
    """Direct sum (87) with lambda = (d^2/(q_0 q_N))^a from (92); d = |q_{k+1}^a - q_k^a|."""
    Q = q ** a                                   # q_k^a, linear in k on each side (90)
    u_a = Q[1:] / Q[:-1]                         # (u_k)^a
    d = np.abs(Q[1] - Q[0])
    lam = d * d / (Q[0] * Q[-1])
    return float(np.sum(u_a + 1.0 / u_a + lam * Q[0] * Q[-1] / (Q[:-1] * Q[1:]))), float(lam)


def riccati_residual_from_q(q, a, n=None):
    """(91): (u_k)^a + 1/(u_{k-1})^a - 2 for k = 1..N-1 (at k = n the target is 2(1+d)/d)."""
    Q = q ** a
    u_a = Q[1:] / Q[:-1]
    lhs = u_a[1:] + 1.0 / u_a[:-1]
    target = np.full(lhs.shape, 2.0)
    if n is not None:
        delta = Q[n] / abs(Q[n + 1] - Q[n])       # q_n^a = z^a delta and |q_{n+1}^a - q_n^a| = z^a
        target[n - 1] = 2.0 * (1.0 + delta) / delta
    return lhs - target


def s_energy_direct(delta, z, n, N, p):
    """Per solution: the direct energy (87) and max |(91) residual| over k != n."""
    q = s_segment_lengths(delta, z, n, N, p)
    out_e, out_r = np.empty(len(delta)), np.empty(len(delta))
    for i in range(len(delta)):
        qi = q[i, : int(N[i]) + 1]
        a = 1.0 / p[i]
        out_e[i], _ = energy_direct_from_q(qi, a)
        r = riccati_residual_from_q(qi, a, int(n[i]))
        r[int(n[i]) - 1] = 0.0
        out_r[i] = np.max(np.abs(r)) if len(r) else 0.0
    return out_e, out_r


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


S_FAMILY_FIELDS = ("problem", "n", "slot", "delta", "residual80", "z", "energy", "status", "energy_direct",
                   "residual91")


def s_family_compose(solve, choose, theta0, theta1, N, p, ell, grid=384, max_roots=8, solve_all=False):
    """s_family_solve from a backend's s_solve and s_choose (the reference's own here; a device
    backend may fuse the whole)."""
    theta0, theta1, p, ell = (np.asarray(v, float) for v in (theta0, theta1, p, ell))
    N = np.asarray(N, np.int64)
    P = len(N)
    per = np.maximum(N - 1, 0)
    problem = np.repeat(np.arange(P), per)
    start = np.concatenate([[0], np.cumsum(per)[:-1]]) if P else np.zeros(0, np.int64)
    n = np.arange(len(problem)) - np.repeat(start, per) + 1
    kappa, theta_i, status = s_candidates(theta0[problem], theta1[problem], N[problem], n)
    solvable = status == STATUS["ok"]
    if solve_all:
        solvable |= np.isin(status, (STATUS["violates_83"], STATUS["violates_84"]))
    idx = np.nonzero(solvable)[0]
    pi = problem[idx]
    _, delta, res, z, energy, st, e_dir, r91 = solve(n[idx], N[pi], theta_i[idx], kappa[idx], p[pi], ell[pi],
                                                     status[idx], grid=grid, max_roots=max_roots)
    ci, ri = np.nonzero(np.isfinite(delta))
    rp = pi[ci]
    roots = (rp, n[idx][ci], ri, delta[ci, ri], res[ci, ri], z[ci, ri], energy[ci, ri], st[ci, ri], e_dir[ci, ri],
             r91[ci, ri])
    choice = choose(rp, roots[6], roots[7], P)
    return (np.asarray(choice, np.int64),) + roots


def s_family_solve(theta0, theta1, N, p, ell, grid=384, max_roots=8, solve_all=False):
    """The S family of each S-shaped problem (Sec. 7.2), problems in: every n in 1..N-1 (82)
    with its constraints (83)/(84), the candidates inside (85) (solve_all: also those violating
    (83)/(84)) through s_solve, and the minimum-energy ok root (s_choose).

    Inputs (P,): the normalised tangent angles theta0, theta1 (explorer.problem.Frame), N,
    p = 1/a and the chord length ell.  Returns (choice, problem, n, slot, delta, residual80, z,
    energy, status, energy_direct, residual91): choice (P,) the index of the chosen root (-1
    where none), the rest (K,) every root (finite delta) in (problem, n, slot) order, slot its
    column in s_solve's rows (S_FAMILY_FIELDS)."""
    return s_family_compose(s_solve, s_choose, theta0, theta1, N, p, ell, grid=grid, max_roots=max_roots,
                            solve_all=solve_all)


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
    """log w_k = (1/a) log((N - k + k e^s)/N), k = 0..max N; -inf padding beyond N."""
    lgn, sig, active, Nb, _ = _c_log_base(s, N)
    logw = lgn / np.asarray(a, float).reshape(Nb.shape)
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
    F = np.sum(w * sin_phi, axis=-1)
    G = np.sum(w * cos_phi, axis=-1)
    dF = np.sum(w * sig * sin_phi, axis=-1) / np.asarray(a, float)[:, None]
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
    G = np.sum(t * sin_phi, axis=-1)
    dG = np.sum(t * sig * sin_phi, axis=-1) * e[:, :, 0]
    return G.reshape(s.shape), dG.reshape(s.shape)


def c_span(N, a):
    """Half-width S of the s-interval beyond which (72) has reached its limits to ~e^-36."""
    return np.maximum(1.0, np.abs(np.asarray(a, float))) * (36.0 + np.log(np.asarray(N, float)))


def c_bracket_roots(N, theta0, kappa, a, grid_step=0.25, max_roots=8):
    """Bracket every sign change of (72) in s over [-S, S]: from the signs at -S and S where
    c_root_bound allows at most one (the coefficients change sign at most once, every a);
    where one of those signs is 0 and p = 1/a > 0, by the derivative cascade
    (_c_bracket_cascade), without a grid; else on a grid of step grid_step (hidden pairs
    included; the grid size is the batch's largest span)."""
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
        M = int(np.ceil(2 * np.max(S) / grid_step)) + 1          # the batch's grid size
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
    inner = _dips(sg, np.abs(F))
    for c, m in zip(*np.nonzero(inner)):
        m += 1
        sa, sb, sign = s[c, m - 1], s[c, m + 1], sg[c, m]
        one = lambda v: np.asarray([v])
        for _ in range(60):
            sm = 0.5 * (sa + sb)
            Fm, _, dFm = c_residual(one(sm), N[c:c + 1], theta0[c:c + 1], kappa[c:c + 1], a[c:c + 1])
            # derivative of the scaled F: dF - F * d(lmax)/ds; lmax = max(0, s/a)
            dl = (1.0 / a[c]) if sm / a[c] > 0 else 0.0
            if (dFm[0] - Fm[0] * dl) * sign < 0:
                sa = sm
            else:
                sb = sm
        sm = 0.5 * (sa + sb)
        Fm, _, _ = c_residual(one(sm), N[c:c + 1], theta0[c:c + 1], kappa[c:c + 1], a[c:c + 1])
        if Fm[0] * sign <= 0:
            lo_list[c] += [s[c, m - 1], sm]
            hi_list[c] += [sm, s[c, m + 1]]
    lo = np.full((B, max_roots), np.nan)
    hi = np.full((B, max_roots), np.nan)
    count = np.zeros(B, np.int32)
    for c in range(B):
        order = np.argsort(lo_list[c])[:max_roots]
        lo[c, :len(order)] = np.asarray(lo_list[c])[order]
        hi[c, :len(order)] = np.asarray(hi_list[c])[order]
        count[c] = len(order)
    return lo, hi, count


def c_refine_roots(N, theta0, kappa, a, lo, hi, level=0):
    """Refine bracketed roots of (72) in s: safeguarded Newton/bisection.  Returns s (B, R).
    level j >= 1: the roots of G_j of the derivative cascade instead (c_level_residual).
    Each iteration evaluates only the brackets still open (the others are final).  A Newton
    step is taken where it lands inside the bracket and is at most half the step before the
    last (rtsafe's rule), else the midpoint: near alpha = 1 (|p| ~ 1e3) (72) is flat at
    (scaled) F ~ c_N over most of [-S, S] and Newton alone creeps there by |a| a step."""
    B, R = lo.shape
    rep = lambda v: np.repeat(np.asarray(v), R)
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
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = x[i] - f / df
        bad = ~np.isfinite(xn) | (xn <= np.minimum(x0[i], x1[i])) | (xn >= np.maximum(x0[i], x1[i]))
        bad |= np.abs(xn - x[i]) > 0.5 * dxold[i]
        xn = np.where(bad, 0.5 * (x0[i] + x1[i]), xn)
        xn = np.where(f == 0, x[i], xn)
        step = np.abs(xn - x[i])
        dxold[i], dx[i] = dx[i], step
        x[i] = xn
        fin = (f == 0) | (step < REFINE_TOL * np.maximum(1.0, np.abs(xn))) | (np.abs(x1[i] - x0[i]) < REFINE_TOL)
        live = i[~fin]
    return np.where(valid, x, np.nan).reshape(B, R)


def c_segment_lengths(s, ell, N, theta0, kappa, a):
    """q_k (74) with q_0 from (71); returns (q (B, maxN+1), q0 (B,))."""
    s = np.asarray(s, float)
    logw, _, active = _c_log_w(s[:, None], N, a)
    logw = logw[:, 0, :]
    k = np.arange(logw.shape[-1])
    phi = np.asarray(theta0, float)[:, None] - k[None, :] * np.asarray(kappa, float)[:, None]
    w = np.exp(logw)
    G = np.sum(np.where(active[:, 0, :], w * np.cos(phi), 0.0), axis=-1)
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
        Q = np.where(valid, q, 1.0) ** a[:, None]
        u_a = Q[:, 1:] / Q[:, :-1]
        rows = np.arange(B)
        Q0, QN = Q[:, 0], Q[rows, N]
        lam = (Q[:, 1] - Q[:, 0]) ** 2 / (Q0 * QN)
        term = u_a + 1.0 / u_a + lam[:, None] * (Q0 * QN)[:, None] / (Q[:, :-1] * Q[:, 1:])
        e_dir = np.sum(np.where(k[:, 1:] <= N[:, None], term, 0.0), axis=1)
        ric = u_a[:, 1:] + 1.0 / u_a[:, :-1] - 2.0
        res = np.max(np.where(k[:, 2:] <= N[:, None], np.abs(ric), 0.0), axis=1, initial=0.0)
    ok = status == STATUS["ok"]
    e_dir, res = np.where(ok, e_dir, np.nan), np.where(ok, res, np.nan)
    return beta, q0, energy, e_dir, res, status


def c_energy(s, N):
    """Closed form of (87) for the C-shaped dLAC, derived as Prop. 7.2 with (q_k)^a linear (74):
    2N + 2 (beta^a - 1)^2 / (N beta^a) = 2N + (8/N) sinh^2(s/2), s = a log(beta)."""
    return 2.0 * N + 8.0 / N * np.sinh(0.5 * np.asarray(s, float)) ** 2


def c_vertices(s, N, theta0, kappa, a):
    """Vertices gamma_0..gamma_{N+1} (73) of the unit-chord C-shaped dLAC at roots s of (72):
    q_k from (74) with q_0 from (71) (l = 1), gamma_{k+1} = gamma_k + q_k (cos, sin)(theta0 - k kappa).
    All inputs (n,); returns (n, max N + 2, 2), NaN beyond N + 2 (explorer.problem.polyline)."""
    s, N = np.asarray(s, float), np.asarray(N, np.int64)
    n = len(s)
    if n == 0:
        return np.zeros((0, int(np.max(N, initial=0)) + 2, 2))
    q, _ = c_segment_lengths(s, np.ones(n), N, theta0, kappa, a)
    phi = np.asarray(theta0, float)[:, None] - np.arange(q.shape[1])[None, :] * np.asarray(kappa, float)[:, None]
    steps = np.stack([q * np.cos(phi), q * np.sin(phi)], axis=-1)
    return np.concatenate([np.zeros((n, 1, 2)), np.cumsum(steps, axis=1)], axis=1)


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
