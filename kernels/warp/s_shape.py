"""Warp kernels, S-shaped dLAC (Sec. 7.2): (80), (79) scaled by rho^-p, tail bounds, brackets,
roots, z, energies (87)/(89), and the fused s_solve (see kernels/warp/common.py)."""
from __future__ import annotations

from typing import Any

import warp as wp

from .common import (P_BIG, ST_NON_FINITE, ST_OK, ST_Z_NONPOSITIVE, add_zero_point, clear_brackets,  # noqa: F401
                     derivatives, ev_exp, ev_log, ev_sincos, ev_unit, expm1_, grid_point, insert_bracket, log1p_,
                     logaddexp_, max_nan, partition_point, riccati_, root_bound, sign_, sign_changes, sign_changes_max,
                     turn_reset)


# ---------------------------------------------------------------------------------------------
# S-shaped: sums (80), (79) at delta, scaled by rho^-p (module doc of kernels.reference)
# ---------------------------------------------------------------------------------------------

@wp.func
def s_log_rho(d: Any, p: Any, J: int):
    """reference._log_rho: log delta (p < 0), log(1 + delta), log(J + delta) (p > P_BIG)."""
    r = log1p_(d)
    if p < type(p)(0.0):
        r = wp.log(d)
    elif p > type(p)(P_BIG):
        r = wp.log(type(d)(J) + d)
    return r


@wp.func
def is_big(p: Any):
    """|p| > P_BIG: the sums in the form of reference._s_log_w."""
    b = int(0)
    if wp.abs(p) > type(p)(P_BIG):
        b = 1
    return b


@wp.func
def s_log_w(j: int, d: Any, p: Any, J: int, log_rho: Any, big: int):
    """reference._s_log_w: log ((j + delta)/rho)^p; for |p| > P_BIG (big) p log1p(j / delta)
    or p log1p((j - J)/(J + delta))."""
    lw = type(d)(0.0)
    if big == 0:
        lw = p * (wp.log(type(d)(j) + d) - log_rho)
    elif p < type(p)(0.0):
        lw = p * log1p_(type(d)(j) / d)
    else:
        lw = p * log1p_(type(d)(wp.min(j, J) - J) / (type(d)(J) + d))
    return lw


@wp.func
def term_weight(j: int, both: int, x: Any):
    """How many k in 0..N have |k - n| = j: 2 for 0 < j <= min(n, N - n), else 1 (78)."""
    m = type(x)(1.0)
    if j > 0 and j <= both:
        m = type(x)(2.0)
    return m


@wp.func
def s_dlogw(j: int, d: Any, p: Any, J: int, jd: Any):
    """reference.s_residual, |p| > P_BIG: d log(w_j)/dt / p, -j / (j + delta) (p < 0) or
    delta (J - j)/((j + delta)(J + delta)) (p > 0)."""
    c = -type(d)(j) / jd
    if p > type(p)(0.0):
        c = d * type(d)(J - j) / (jd * (type(d)(J) + d))
    return c


@wp.func
def s_sums(d: Any, n: int, N: int, p: Any):
    """The setup of the sums of (80)/(79) at delta = d: (J = max(n, N - n), min(n, N - n), the
    scale's log rho, is_big(p))."""
    J = wp.max(n, N - n)
    return J, wp.min(n, N - n), s_log_rho(d, p, J), is_big(p)


@wp.func
def s_f(d: Any, n: int, N: int, p: Any, sin_tab: wp.array(dtype=Any), base: int):
    """Scaled (80) at delta = d."""
    J, both, log_rho, big = s_sums(d, n, N, p)
    f = type(d)(0.0)
    for j in range(J + 1):
        w = wp.exp(s_log_w(j, d, p, J, log_rho, big))
        f += w * (term_weight(j, both, d) * sin_tab[base + j])
    return f


@wp.func
def s_f_df(d: Any, n: int, N: int, p: Any, sin_tab: wp.array(dtype=Any), base: int):
    """Scaled (80) and its derivative in log(delta) (times the same scale)."""
    J, both, log_rho, big = s_sums(d, n, N, p)
    f = type(d)(0.0)
    df = type(d)(0.0)
    s2 = type(d)(0.0)
    for j in range(J + 1):
        jd = type(d)(j) + d
        w = wp.exp(s_log_w(j, d, p, J, log_rho, big))
        s = term_weight(j, both, d) * sin_tab[base + j]
        f += w * s
        df += (p * d / jd) * w * s
        if big != 0:
            s2 += s_dlogw(j, d, p, J, jd) * w * s
    if big != 0:
        df = p * s2                                # reference.s_residual: the scaled f's slope
    return f, df


@wp.func
def s_f_g_df(d: Any, n: int, N: int, p: Any, sin_tab: wp.array(dtype=Any),
             cos_tab: wp.array(dtype=Any), base: int):
    """Scaled (80), (79) and d(80)/d(log delta)."""
    J, both, log_rho, big = s_sums(d, n, N, p)
    f = type(d)(0.0)
    g = type(d)(0.0)
    df = type(d)(0.0)
    s2 = type(d)(0.0)
    for j in range(J + 1):
        jd = type(d)(j) + d
        w = wp.exp(s_log_w(j, d, p, J, log_rho, big))
        m = term_weight(j, both, d)
        s = m * sin_tab[base + j]
        f += w * s
        g += w * (m * cos_tab[base + j])
        df += (p * d / jd) * w * s
        if big != 0:
            s2 += s_dlogw(j, d, p, J, jd) * w * s
    if big != 0:
        df = p * s2                                # reference.s_residual: the scaled f's slope
    return f, g, df


@wp.func
def s_f_g_to(d: Any, both: int, jmax: int, J: int, p: Any, log_rho: Any, sin_tab: wp.array(dtype=Any),
             cos_tab: wp.array(dtype=Any), base: int):
    """Scaled (80) and (79) over the terms j = 0..jmax (s_f_g_df's sums, without the slope;
    J = max(n, N - n))."""
    f = type(d)(0.0)
    g = type(d)(0.0)
    if is_big(p) == 0:                          # the common loop without s_log_w's branch
        for j in range(jmax + 1):
            w = wp.exp(p * (wp.log(type(d)(j) + d) - log_rho))
            m = term_weight(j, both, d)
            f += w * (m * sin_tab[base + j])
            g += w * (m * cos_tab[base + j])
    else:
        for j in range(jmax + 1):
            w = wp.exp(s_log_w(j, d, p, J, log_rho, 1))
            m = term_weight(j, both, d)
            f += w * (m * sin_tab[base + j])
            g += w * (m * cos_tab[base + j])
    return f, g


@wp.func
def s_scaled_slope(f: Any, df: Any, d: Any, p: Any):
    """d/dt of the scaled (80): the scale rho^-p depends on t too; df itself where |p| > P_BIG
    (s_f_df returns the scaled f's slope there)."""
    dlogw = -p * d / (type(d)(1.0) + d)
    if p < type(p)(0.0):
        dlogw = -p
    r = df + f * dlogw
    if is_big(p) == 1:
        r = df
    return r


@wp.func
def s_energy_(d: Any, n: int, N: int):
    """(89)."""
    two = type(d)(2.0)
    one = type(d)(1.0)
    return two * type(d)(N) + two * (two / d - one / (type(d)(n) + d) - one / (type(d)(N - n) + d))


@wp.kernel
def s_angle_table(theta_i: wp.array(dtype=Any), kappa: wp.array(dtype=Any), J: int,
                  sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any)):
    i = wp.tid()
    c = i // J
    j = i - c * J
    phi = theta_i[c] + type(kappa[c])(j) * kappa[c]
    sin_tab[i] = wp.sin(phi)
    cos_tab[i] = wp.cos(phi)


@wp.kernel
def s_residual(delta: wp.array(dtype=Any), n: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32),
               p: wp.array(dtype=Any), sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any),
               J: int, M: int, f: wp.array(dtype=Any), g: wp.array(dtype=Any),
               dfdt: wp.array(dtype=Any)):
    i = wp.tid()
    c = i // M
    fi, gi, di = s_f_g_df(delta[i], n[c], N[c], p[c], sin_tab, cos_tab, c * J)
    f[i] = fi
    g[i] = gi
    dfdt[i] = di


@wp.func
def s_tail(n: int, N: int, theta_i: Any, kappa: Any, p: Any, t_limit: Any):
    """reference.s_tail_bounds for one candidate: (t_lo, t_hi, certified)."""
    zero = type(p)(0.0)
    one = type(p)(1.0)
    pa = wp.abs(p)
    H = zero
    F0 = zero
    P1 = zero
    S0 = zero
    Jsum = zero
    jmax = zero
    both = wp.min(n, N - n)
    lj1 = zero                                        # log(j + 1) of the previous j
    e1 = one                                          # (j + 1)^(p - 1) of the previous j
    for j in range(wp.max(n, N - n) + 1):
        jr = type(p)(j)
        m = term_weight(j, both, p)
        s = wp.sin(theta_i + jr * kappa)
        S0 += m * s
        Jsum += m * jr
        jmax = wp.max(jmax, jr)
        lj = lj1
        lj1 = wp.log(jr + one)
        e0 = e1                                       # j^(p - 1): the previous j's (j + 1)^(p - 1), the same bits
        e1 = wp.exp((p - one) * lj1)
        if j > 0:                                     # powers of j and j + 1 through one log each
            ep = wp.exp(p * lj)
            eh = ep                                   # j^-|p| is j^p for p < 0 (-|p| = p exactly)
            if p > zero:
                eh = wp.exp(-pa * lj)
            H += m * eh
            F0 += m * (ep * s)
            P1 += m * wp.max(e0, e1)
    F0 = wp.abs(F0)
    P1 = pa * P1
    S0 = wp.abs(S0)
    ok = int(1)
    # delta -> 0
    neg = p < zero
    t_a = wp.log(wp.abs(wp.sin(theta_i)) / (type(p)(2.0) * H)) / pa
    t_b = wp.min(zero, wp.log(F0 / (type(p)(4.0) * P1)))
    t_c = zero
    if not neg:
        t_c = wp.log(F0 / type(p)(4.0)) / p
    t_b = wp.min(t_b, t_c)
    lo = t_b
    if neg and t_a > -t_limit:
        lo = t_a
    if (not wp.isfinite(lo)) or lo < -t_limit:
        ok = 0
        lo = -t_limit
    else:
        lo = wp.min(lo, zero)
    # delta -> inf
    cfac = wp.max(one, wp.pow(type(p)(2.0), p - one))
    hi = t_limit
    bad_hi = int(1)
    if S0 > zero:
        hi = wp.log(wp.max(wp.max(jmax, one), type(p)(2.0) * pa * cfac * Jsum / S0))
        if wp.isfinite(hi) and hi <= t_limit:
            bad_hi = 0
    if bad_hi == 1:
        ok = 0
        hi = t_limit
    if is_big(p) == 1:
        lo_ok = int(0)
        if lo > -t_limit:
            lo_ok = 1
        lo, hi, ok = s_tail_big(n, N, theta_i, kappa, p, t_limit, lo, lo_ok)
    return lo, hi, ok


@wp.func
def s_tail_big(n: int, N: int, theta_i: Any, kappa: Any, p: Any, t_limit: Any, lo_a: Any, cert_a: int):
    """reference._s_tail_big for one candidate (|p| > P_BIG): (t_lo, t_hi, certified); lo_a and
    cert_a: s_tail's lower bound (kept for p < 0 and theta_I = 0)."""
    zero = type(p)(0.0)
    one = type(p)(1.0)
    inf = type(p)(wp.inf)
    nan = type(p)(wp.nan)
    J = wp.max(n, N - n)
    Jr = type(p)(J)
    both = wp.min(n, N - n)
    neg = p < zero
    pa = wp.abs(p)
    pc = p
    if neg:
        pc = one
    lJ = wp.log(wp.max(Jr, one))
    em = (pc - one) * wp.log(Jr + one) - pc * lJ          # the largest exponent of lP1 (j = J)
    lim = zero
    rest = zero
    S0 = zero
    Js = zero
    K = zero
    F0 = zero
    P1 = zero
    for j in range(J + 1):
        jr = type(p)(j)
        m = term_weight(j, both, p)
        s = wp.sin(theta_i + jr * kappa)
        S0 += m * s
        Js += m * jr
        K += m * (Jr - jr)
        if (neg and j == 0) or ((not neg) and j == J):
            lim += m * s
        else:
            rest += m * wp.abs(s)
        if j > 0:
            F0 += m * (wp.exp(pc * (wp.log(jr) - lJ)) * s)
            P1 += m * wp.exp((pc - one) * wp.log(jr + one) - pc * lJ - em)
    lim = wp.abs(lim)
    lam = wp.log(type(p)(2.0) * rest / lim)
    t_new = nan
    if lim > zero:
        if lam <= zero:
            t_new = inf                                 # the limit's term dominates everywhere
        elif neg:
            t_new = -wp.log(expm1_(lam / pa))
        else:
            t_new = wp.log(one / (-expm1_(-lam / pa)) - Jr)
    t_old = nan
    if neg:
        if cert_a == 1:
            t_old = lo_a
    else:
        lF0 = wp.log(wp.abs(F0))
        lP1 = wp.log(pc) + em + wp.log(P1)
        four = wp.log(type(p)(4.0))
        t_old = wp.min(wp.min(zero, lF0 - four - lP1), lJ + (lF0 - four) / pc)
    lo = -inf
    if (not wp.isnan(t_new)) and t_new > -t_limit:
        lo = t_new
    if (not wp.isnan(t_old)) and t_old > -t_limit and not (t_old < lo):
        lo = t_old
    ok = int(1)
    if lo == -inf:
        ok = 0
        lo = -t_limit
    S0 = wp.abs(S0)
    d_hi = type(p)(2.0) * p * K / S0 - Jr
    if neg:
        d_hi = type(p)(2.0) * pa * Js / S0
    hi = wp.log(wp.max(wp.max(Jr, one), d_hi))
    if not (wp.isfinite(hi) and hi <= t_limit):
        ok = 0
        hi = t_limit
    lo = wp.min(lo, hi)
    return lo, hi, ok


@wp.kernel
def s_tail_bounds(n: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32),
                  theta_i: wp.array(dtype=Any), kappa: wp.array(dtype=Any), p: wp.array(dtype=Any),
                  t_limit: Any, t_lo: wp.array(dtype=Any), t_hi: wp.array(dtype=Any),
                  certified: wp.array(dtype=wp.int32)):
    c = wp.tid()
    lo, hi, ok = s_tail(n[c], N[c], theta_i[c], kappa[c], p[c], t_limit)
    t_lo[c] = lo
    t_hi[c] = hi
    certified[c] = ok


@wp.func
def s_hidden_min(ta: Any, tb: Any, sgn: Any, n: int, N: int, p: Any,
                 sin_tab: wp.array(dtype=Any), base: int):
    """Bisection on d|f|/dt between two grid points (60 steps): (t_min, f(t_min))."""
    for it in range(60):
        tm = type(ta)(0.5) * (ta + tb)
        dm = wp.exp(tm)
        fm, dfm = s_f_df(dm, n, N, p, sin_tab, base)
        if s_scaled_slope(fm, dfm, dm, p) * sgn < type(ta)(0.0):
            ta = tm
        else:
            tb = tm
    tm = type(ta)(0.5) * (ta + tb)
    return tm, s_f(wp.exp(tm), n, N, p, sin_tab, base)


@wp.func
def newton_falsi_bisect(x: Any, f: Any, df: Any, a: Any, b: Any, fa: Any, fb: Any, limit: Any):
    """reference._newton_falsi_bisect: Newton inside (a, b) and at most limit long (the midpoint
    where it is inside but longer), else false position, else midpoint."""
    lo = wp.min(a, b)
    hi = wp.max(a, b)
    xn = type(a)(0.5) * (a + b)
    xf = a - fa * (b - a) / (fb - fa)
    if wp.isfinite(xf) and xf > lo and xf < hi:
        xn = xf
    xt = x - f / df
    if wp.isfinite(xt) and xt > lo and xt < hi:
        xn = xt
        if wp.abs(xt - x) > limit:
            xn = type(a)(0.5) * (a + b)
    return xn


@wp.func
def s_refine_from(a: Any, b: Any, fa: Any, fb: Any, n: int, N: int, p: Any, sin_tab: wp.array(dtype=Any),
                  tab: int, tol: Any, maxiter: int):
    """reference.s_refine_roots for one bracket [a, b] in log(delta) with the scaled (80) known
    at its ends (fa, fb): delta.  Starts from the false-position point."""
    one = type(a)(1.0)
    side = int(0)
    x = type(a)(0.5) * (a + b)
    xf = a - fa * (b - a) / (fb - fa)
    if wp.isfinite(xf) and xf > wp.min(a, b) and xf < wp.max(a, b):
        x = xf
    dx = wp.abs(b - a)                 # the last step and the one before it
    dxold = dx
    done = int(0)
    if a == b:
        x = a
        done = 1
    it = int(0)
    big = is_big(p)
    while done == 0 and it < maxiter:
        f, df = s_f_df(wp.exp(x), n, N, p, sin_tab, tab)
        conv = int(0)                               # reference.s_refine_roots: |p| > P_BIG
        if big == 1 and wp.abs(f / df) < tol * wp.max(one, wp.abs(x)):
            conv = 1
        if sign_(f) == sign_(fa):
            a = x
            fa = f
            if side == 1:                           # an end kept twice: halve its value
                fb = type(a)(0.5) * fb
            side = 1
        else:
            b = x
            fb = f
            if side == -1:
                fa = type(a)(0.5) * fa
            side = -1
        xn = newton_falsi_bisect(x, f, df, a, b, fa, fb, type(a)(0.5) * dxold)
        if f == type(a)(0.0) or conv == 1:
            xn = x
        step = wp.abs(xn - x)
        dxold = dx
        dx = step
        x = xn
        if f == type(a)(0.0) or conv == 1 or step < tol * wp.max(one, wp.abs(x)) or wp.abs(b - a) < tol:
            done = 1
        it += 1
    return wp.exp(x)


@wp.func
def s_refine(a: Any, b: Any, n: int, N: int, p: Any, sin_tab: wp.array(dtype=Any), tab: int,
             tol: Any, maxiter: int):
    """reference.s_refine_roots for one bracket [a, b] in log(delta): delta (NaN without one)."""
    out = a * type(a)(wp.nan)
    if wp.isfinite(a) and wp.isfinite(b):
        fa = s_f(wp.exp(a), n, N, p, sin_tab, tab)
        fb = s_f(wp.exp(b), n, N, p, sin_tab, tab)
        out = s_refine_from(a, b, fa, fb, n, N, p, sin_tab, tab, tol, maxiter)
    return out


@wp.func
def s_cascade(n: int, N: int, p: Any, t_lo: Any, t_hi: Any, m: int, sin_tab: wp.array(dtype=Any), tab: int,
              R: int, tol: Any, maxiter: int, lo: wp.array(dtype=Any), hi: wp.array(dtype=Any), row: int):
    """reference._bracket_cascade for one candidate: brackets into lo/hi[row:row+R]; the count.
    The zeros of g_k (the interior partition points) are kept in lo[row:row+q] between levels;
    step i writes at most slot i, after reading point i + 1 from it."""
    zero = type(p)(0.0)
    q = int(0)
    cnt = int(0)
    k = m
    while k >= 0:
        e = p - type(p)(k)
        x = t_lo
        fx = s_f(wp.exp(x), n, N, e, sin_tab, tab)
        sx = sign_(fx)
        xprev = x
        xnext = partition_point(lo, row, 0, q, t_hi)
        cnt = int(0)
        for i in range(q + 2):
            if i > 0:
                xprev = x
                x = xnext
                xnext = partition_point(lo, row, i, q, t_hi)    # point i + 1, read before this step writes
                sprev = sx
                fprev = fx
                fx = s_f(wp.exp(x), n, N, e, sin_tab, tab)
                sx = sign_(fx)
                if sprev * sx < zero and cnt < R:          # one zero of the monotone g_k
                    if k == 0:
                        hi[row + cnt] = x
                        lo[row + cnt] = xprev
                    else:
                        lo[row + cnt] = wp.log(s_refine_from(xprev, x, fprev, fx, n, N, e, sin_tab, tab, tol,
                                                             maxiter))
                    cnt += 1
            if sx == zero and cnt < R and (i == 0 or x != xprev):   # a zero at the point itself
                cnt = add_zero_point(lo, hi, row, cnt, k, x)
        q = cnt
        k -= 1
    clear_brackets(lo, hi, row, cnt, R, t_lo * type(p)(wp.nan))     # the scratch left in unused slots
    return cnt


@wp.func
def s_scan(n: int, N: int, p: Any, t_lo: Any, t_hi: Any, sin_tab: wp.array(dtype=Any), tab: int,
           grid: int, R: int, dip_tol: Any, sign_tol: Any, tol: Any, maxiter: int, lo: wp.array(dtype=Any),
           hi: wp.array(dtype=Any), row: int):
    """reference.s_bracket_roots for one candidate: brackets into lo/hi[row:row+R]; the count."""
    zero = type(p)(0.0)
    cnt = int(0)
    sc = sign_changes(sin_tab, tab, wp.max(n, N - n) + 1, sign_tol)
    bound = root_bound(sc, p)
    if bound == 0:
        grid = 0
    if bound == 1:                                   # the signs at the two ends decide
        e0 = sign_(s_f(wp.exp(t_lo), n, N, p, sin_tab, tab))
        e1 = sign_(s_f(wp.exp(t_hi), n, N, p, sin_tab, tab))
        if e0 * e1 < zero:
            cnt = insert_bracket(lo, hi, row, cnt, R, t_lo, t_hi)
            grid = 0
        if e0 * e1 > zero:
            grid = 0
    m = derivatives(p)
    if grid > 0 and sc >= 0 and m >= 1 and sc <= 1 and sc + m <= R:   # reference.cascade_applies
        cnt = s_cascade(n, N, p, t_lo, t_hi, m, sin_tab, tab, R, tol, maxiter, lo, hi, row)
        grid = 0
    t1 = zero
    f1 = zero
    s1 = zero
    t2 = zero
    f2 = zero
    s2 = zero
    for m in range(grid):
        t = grid_point(t_lo, t_hi, m, grid)
        f = s_f(wp.exp(t), n, N, p, sin_tab, tab)
        s = sign_(f)
        if m >= 1:
            if s1 * s <= zero:                       # sign change between m-1 and m
                if not (s1 == zero and m > 1):       # an exact zero is counted once
                    b = t
                    if s1 == zero:
                        b = t1
                    cnt = insert_bracket(lo, hi, row, cnt, R, t1, b)
        if m >= 2:                                   # hidden pair around m-1 (reference._dips)
            if s2 == s1 and s1 == s and s1 != zero and wp.min(wp.abs(f2), wp.abs(f)) - wp.abs(f1) > dip_tol * wp.abs(f1):
                tmin, fmin = s_hidden_min(t2, t, s1, n, N, p, sin_tab, tab)
                if fmin * s1 <= zero:
                    cnt = insert_bracket(lo, hi, row, cnt, R, t2, tmin)
                    cnt = insert_bracket(lo, hi, row, cnt, R, tmin, t)
        t2 = t1
        f2 = f1
        s2 = s1
        t1 = t
        f1 = f
        s1 = s
    return cnt


@wp.kernel
def s_bracket_roots(n: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32), p: wp.array(dtype=Any),
                    t_lo: wp.array(dtype=Any), t_hi: wp.array(dtype=Any),
                    sin_tab: wp.array(dtype=Any), J: int, grid: int, R: int, dip_tol: Any, sign_tol: Any,
                    tol: Any, maxiter: int, lo: wp.array(dtype=Any), hi: wp.array(dtype=Any),
                    count: wp.array(dtype=wp.int32)):
    c = wp.tid()
    count[c] = s_scan(n[c], N[c], p[c], t_lo[c], t_hi[c], sin_tab, c * J, grid, R, dip_tol, sign_tol, tol, maxiter,
                      lo, hi, c * R)


@wp.kernel
def s_refine_roots(n: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32), p: wp.array(dtype=Any),
                   sin_tab: wp.array(dtype=Any), J: int, R: int, tol: Any, maxiter: int,
                   lo: wp.array(dtype=Any), hi: wp.array(dtype=Any), delta: wp.array(dtype=Any)):
    i = wp.tid()
    c = i // R
    delta[i] = s_refine(lo[i], hi[i], n[c], N[c], p[c], sin_tab, c * J, tol, maxiter)


# ---- the Euler-Maclaurin tail of long candidates (kernels/opencl/cl/s_tail.h) -----------------------
EM_HEAD = wp.constant(32)         # the terms j < EM_HEAD directly
EM_MIN = wp.constant(160)         # long from max(n, N - n) >= EM_MIN
EM_K = wp.constant(5)             # end corrections B_2 .. B_2K
EM_ROT = wp.constant(2.0)         # a panel turns the angle by at most this
EM_MAX_TURN = wp.constant(16.0)   # long candidates turn by at most this in all
EM_MAX_P = wp.constant(20.0)      # and have |p| <= this


@wp.func
def em_node(q: int, one: Any):
    """The positive abscissa q and its weight of the 10-point Gauss-Legendre rule on [-1, 1]."""
    x = type(one)(0.14887433898163122)
    w = type(one)(0.29552422471475281)
    if q == 1:
        x = type(one)(0.43339539412924721)
        w = type(one)(0.26926671930999652)
    elif q == 2:
        x = type(one)(0.67940956829902444)
        w = type(one)(0.21908636251598201)
    elif q == 3:
        x = type(one)(0.86506336668898454)
        w = type(one)(0.14945134915058039)
    elif q == 4:
        x = type(one)(0.97390652851717174)
        w = type(one)(0.066671344308688138)
    return x, w


@wp.func
def em_bk(k: int, one: Any):
    """B_2k / (2k)!, k = 1 .. EM_K (index k - 1)."""
    b = type(one)(1.0) / type(one)(12.0)
    if k == 1:
        b = type(one)(-1.0) / type(one)(720.0)
    elif k == 2:
        b = type(one)(1.0) / type(one)(30240.0)
    elif k == 3:
        b = type(one)(-1.0) / type(one)(1209600.0)
    elif k == 4:
        b = type(one)(1.0) / type(one)(47900160.0)
    return b


@wp.func
def em_weight(x: Any, d: Any, p: Any, log_rho: Any):
    """((x + delta) / rho)^p."""
    return wp.exp(p * (wp.log(x + d) - log_rho))


@wp.func
def em_integral(A: Any, B: Any, wt: Any, th: Any, kc: Any, d: Any, p: Any, log_rho: Any):
    """wt times the integral over [A, B] of w(x) (sin, cos)(theta + x kappa): Gauss-Legendre on
    panels [a, min(2a, a + EM_ROT / |kappa|, B)]."""
    F = type(d)(0.0)
    G = type(d)(0.0)
    span = type(d)(EM_ROT) / wp.max(wp.abs(kc), type(d)(1e-30))
    a = A
    while a < B:
        b = wp.min(wp.min(type(d)(2.0) * a, a + span), B)
        h = type(d)(0.5) * (b - a)
        mid = type(d)(0.5) * (a + b)
        for q in range(5):
            gx, gw = em_node(q, d)
            for side in range(2):
                x = mid + type(d)(2 * side - 1) * h * gx
                w = em_weight(x, d, p, log_rho) * (wt * h * gw)
                phi = th + x * kc
                F += w * wp.sin(phi)
                G += w * wp.cos(phi)
        a = b
    return F, G


@wp.func
def em_coef(i: int, kc: Any):
    """c_i = sum_k B_2k / (2k)! C(2k - 1, i) (i kappa)^(2k - 1 - i) as (re, im) (Leibniz's rule),
    the terms from the first 2k - 1 >= i on, each from the one before."""
    cr = type(kc)(0.0)
    ci = type(kc)(0.0)
    k0 = i // 2                                         # the first k with r = 2k + 1 >= i
    r = 2 * k0 + 1
    m = r - i
    c = type(kc)(1.0)                                   # C(r, i) (kappa)^m
    for l in range(i):
        c = c * type(kc)(r - l) / type(kc)(l + 1)
    for l in range(m):
        c = c * kc
    for k in range(k0, EM_K):
        km = em_bk(k, kc) * c
        if m % 4 == 0:
            cr += km
        elif m % 4 == 1:
            ci += km
        elif m % 4 == 2:
            cr -= km
        else:
            ci -= km
        # r -> r + 2: C(r + 2, i) = C(r, i) (r + 1)(r + 2) / ((r + 1 - i)(r + 2 - i)), m -> m + 2
        c = c * type(kc)((r + 1) * (r + 2)) / type(kc)((r + 1 - i) * (r + 2 - i)) * kc * kc
        r += 2
        m += 2
    return cr, ci


@wp.func
def em_end(x: Any, fw: Any, corr: Any, th: Any, kc: Any, d: Any, p: Any, log_rho: Any):
    """fw f(x) + corr D(x), D = sum_k B_2k / (2k)! f^(2k-1)(x), as (imaginary, real) parts."""
    t = x + d
    g = em_weight(x, d, p, log_rho)
    f0 = g
    Cr = type(d)(0.0)
    Ci = type(d)(0.0)
    for i in range(2 * EM_K):
        cr, ci = em_coef(i, kc)
        Cr += g * cr
        Ci += g * ci
        g = g * (p - type(d)(i)) / t
    phi = th + x * kc
    sn = wp.sin(phi)
    cs = wp.cos(phi)
    return fw * f0 * sn + corr * (sn * Cr + cs * Ci), fw * f0 * cs + corr * (cs * Cr - sn * Ci)


@wp.func
def em_tail(both: int, last: int, th: Any, kc: Any, d: Any, p: Any, log_rho: Any):
    """The terms j >= EM_HEAD, weighted 2 up to both and 1 up to last: sum_J^last + sum_J^both."""
    one = type(d)(1.0)
    J = type(d)(EM_HEAD)
    Bo = type(d)(both)
    La = type(d)(last)
    F = type(d)(0.0)
    G = type(d)(0.0)
    if both >= EM_HEAD:
        f1, g1 = em_integral(J, Bo, type(d)(2.0), th, kc, d, p, log_rho)
        f2, g2 = em_integral(Bo, La, one, th, kc, d, p, log_rho)
        f3, g3 = em_end(J, one, type(d)(-2.0), th, kc, d, p, log_rho)
        f4, g4 = em_end(Bo, type(d)(0.5), one, th, kc, d, p, log_rho)
        F = f1 + f2 + f3 + f4
        G = g1 + g2 + g3 + g4
    else:
        f1, g1 = em_integral(J, La, one, th, kc, d, p, log_rho)
        f3, g3 = em_end(J, type(d)(0.5), -one, th, kc, d, p, log_rho)
        F = f1 + f3
        G = g1 + g3
    f5, g5 = em_end(La, type(d)(0.5), one, th, kc, d, p, log_rho)
    return F + f5, G + g5


@wp.func
def em_long(last: int, kc: Any, p: Any):
    return last >= EM_MIN and wp.abs(kc) * type(kc)(last) <= type(kc)(EM_MAX_TURN) and wp.abs(p) <= type(p)(EM_MAX_P)


@wp.func
def s_eval(d: Any, n: int, N: int, p: Any, ell: Any, status: int, sin_tab: wp.array(dtype=Any),
           cos_tab: wp.array(dtype=Any), tab: int, th: Any, kc: Any, tail: int):
    """reference.s_evaluate at one delta: (residual80, z, energy, status); with tail, long
    candidates sum the terms j < EM_HEAD from the tables and the rest by em_tail (s_solve
    evaluates its roots by the direct sums its refinement zeroed)."""
    both = wp.min(n, N - n)
    last = wp.max(n, N - n)
    log_rho = s_log_rho(d, p, last)
    series = tail != 0 and em_long(last, kc, p)
    jmax = last
    if series:
        jmax = EM_HEAD - 1
    f, g = s_f_g_to(d, both, jmax, last, p, log_rho, sin_tab, cos_tab, tab)
    if series:
        tf, tg = em_tail(both, last, th, kc, d, p, log_rho)
        f += tf
        g += tg
    zs = ell / g                                               # l / g: the scaled z
    z = ell * wp.exp(-p * log_rho) / g                         # l / g with g unscaled
    if is_big(p) == 1:                                         # z out of range: inf or 0
        z = sign_(zs) * wp.exp(wp.log(wp.abs(zs)) - p * log_rho)
    e = s_energy_(d, n, N)
    st = status
    if st == ST_OK and not (zs > type(d)(0.0)):
        st = ST_Z_NONPOSITIVE
    if st == ST_OK and not (wp.isfinite(zs) and wp.isfinite(e)):
        st = ST_NON_FINITE
    return f, z, e, st


@wp.kernel
def s_evaluate(delta: wp.array(dtype=Any), n: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32),
               p: wp.array(dtype=Any), ell: wp.array(dtype=Any), status: wp.array(dtype=wp.int32),
               theta_i: wp.array(dtype=Any), kappa: wp.array(dtype=Any), J: int, M: int,
               f: wp.array(dtype=Any), z: wp.array(dtype=Any), energy: wp.array(dtype=Any),
               status_out: wp.array(dtype=wp.int32)):
    """reference.s_evaluate, one delta a thread, no tables (kernels/opencl/cl/s_shape.cl's s_evaluate):
    the terms k = n -+ j share (j + delta)^p and the angle (78), so the sums run over
    j = 0..max(n, N - n), weight 2 where both k exist, in one loop; the angles turned by a
    rotation recurrence (sin kappa, 1 - cos kappa), exact every turn_reset terms; the powers
    through ev_log/ev_exp.  Long candidates: the head directly, the rest by em_tail."""
    i = wp.tid()
    c = i // M
    d = delta[i]
    nc = n[c]
    Nc = N[c]
    pc = p[c]
    th = theta_i[c]
    kc = kappa[c]
    one = type(d)(1.0)
    two = type(d)(2.0)
    both = wp.min(nc, Nc - nc)
    last = wp.max(nc, Nc - nc)
    big = is_big(pc)                                           # near alpha = 1: the log1p form
    log_rho = s_log_rho(d, pc, last)
    series = em_long(last, kc, pc)
    direct = last
    if series:
        direct = EM_HEAD - 1
    half = kc * type(d)(0.5)
    sh = wp.sin(half)
    sk = two * sh * wp.cos(half)
    vk = two * sh * sh
    reset = turn_reset(d)
    pl = pc * (log_rho * ev_unit(d))
    sc0 = ev_sincos(th)
    sj = sc0[0]
    cj = sc0[1]
    w = ev_exp(pc * ev_log(d) - pl)                             # j = 0, weight 1
    if big == 1:
        w = wp.exp(s_log_w(0, d, pc, last, log_rho, 1))
    F = w * sj
    G = w * cj
    jr = type(d)(0.0)
    for j in range(1, direct + 1):
        jr += one
        if j % reset == 0:
            sc = ev_sincos(th + jr * kc)
            sj = sc[0]
            cj = sc[1]
        else:
            s1 = sj + (cj * sk - sj * vk)
            cj = cj - (sj * sk + cj * vk)
            sj = s1
        w = ev_exp(pc * ev_log(jr + d) - pl)                    # ((j + delta) / rho)^p
        if big == 1:
            w = wp.exp(s_log_w(j, d, pc, last, log_rho, 1))
        if j <= both:
            w = w + w
        F += w * sj
        G += w * cj
    if series:
        tf, tg = em_tail(both, last, th, kc, d, pc, log_rho)
        F += tf
        G += tg
    zs = ell[c] / G                                            # l / g: the scaled z
    zi = ell[c] * wp.exp(-pc * log_rho) / G                    # l / g with g unscaled
    if big == 1:                                               # z out of range: inf or 0
        zi = sign_(zs) * wp.exp(wp.log(wp.abs(zs)) - pc * log_rho)
    e = s_energy_(d, nc, Nc)
    st = status[c]
    if st == ST_OK and not (zs > type(d)(0.0)):
        st = ST_Z_NONPOSITIVE
    if st == ST_OK and not (wp.isfinite(zs) and wp.isfinite(e)):
        st = ST_NON_FINITE
    f[i] = F
    z[i] = zi
    energy[i] = e
    status_out[i] = st


@wp.func
def s_direct(d: Any, z: Any, n: int, N: int, p: Any):
    """reference.s_energy_direct for one solution: (energy (87), max |(91) residual|, k != n),
    on Q_k = |k - n| + delta (q_k^a / z^a, (90)), lambda (92) times Q_0 Q_N = 1."""
    one = type(d)(1.0)
    e = type(d)(0.0)
    r = type(d)(0.0)
    Qprev = type(d)(n) + d
    ratio_prev = type(d)(0.0)
    for k in range(1, N + 1):
        Q = type(d)(wp.abs(k - n)) + d
        inv = one / Q
        ua = Q / Qprev
        e += ua + Qprev * inv + inv / Qprev                     # (87)
        if k >= 2 and k - 1 != n:
            r = max_nan(r, wp.abs(ua + ratio_prev - type(d)(2.0)))
        ratio_prev = Qprev * inv
        Qprev = Q
    return e, r


@wp.kernel
def s_energy_direct(delta: wp.array(dtype=Any), z: wp.array(dtype=Any), n: wp.array(dtype=wp.int32),
                    N: wp.array(dtype=wp.int32), p: wp.array(dtype=Any),
                    energy: wp.array(dtype=Any), residual: wp.array(dtype=Any)):
    i = wp.tid()
    e, r = s_direct(delta[i], z[i], n[i], N[i], p[i])
    energy[i] = e
    residual[i] = r


@wp.kernel
def s_solve(n: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32), theta_i: wp.array(dtype=Any),
            kappa: wp.array(dtype=Any), p: wp.array(dtype=Any), ell: wp.array(dtype=Any),
            status: wp.array(dtype=wp.int32), sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any),
            J: int, grid: int, R: int, t_limit: Any, dip_tol: Any, sign_tol: Any, tol: Any, maxiter: int,
            lo: wp.array(dtype=Any), hi: wp.array(dtype=Any), count: wp.array(dtype=wp.int32),
            delta: wp.array(dtype=Any), res80: wp.array(dtype=Any), z: wp.array(dtype=Any),
            energy: wp.array(dtype=Any), status_out: wp.array(dtype=wp.int32),
            energy_direct: wp.array(dtype=Any), res91: wp.array(dtype=Any)):
    """Fused S pipeline for one candidate: tail bounds, brackets, roots, z, energies; writes its
    whole row (lo/hi are scratch)."""
    c = wp.tid()
    nc = n[c]
    Nc = N[c]
    pc = p[c]
    tab = c * J
    row = c * R
    nan = type(pc)(wp.nan)
    for r in range(R):                               # the row's unused slots: NaN, status -1
        delta[row + r] = nan
        res80[row + r] = nan
        z[row + r] = nan
        energy[row + r] = nan
        energy_direct[row + r] = nan
        res91[row + r] = nan
        status_out[row + r] = -1
    t_lo, t_hi, ok = s_tail(nc, Nc, theta_i[c], kappa[c], pc, t_limit)
    # s_scan's one-root case (root bound 1, the signs of (80) at t_lo and t_hi differ) here, so
    # that s_refine_from takes those two values instead of evaluating them again (the same bits)
    f_lo = nan
    f_hi = nan
    cnt = int(-1)
    jc = wp.max(nc, Nc - nc) + 1
    bound = root_bound(sign_changes(sin_tab, tab, jc, sign_tol), pc)
    if bound < 0:                                    # untrusted sines: the largest S^- over their signs (190)
        if sign_changes_max(sin_tab, tab, jc, sign_tol) == 1:
            bound = 1
    if bound == 1:
        f_lo = s_f(wp.exp(t_lo), nc, Nc, pc, sin_tab, tab)
        f_hi = s_f(wp.exp(t_hi), nc, Nc, pc, sin_tab, tab)
        e = sign_(f_lo) * sign_(f_hi)
        if e < type(pc)(0.0):
            cnt = insert_bracket(lo, hi, row, 0, R, t_lo, t_hi)
        if e > type(pc)(0.0):
            cnt = 0
    one = cnt == 1
    if cnt < 0:
        cnt = s_scan(nc, Nc, pc, t_lo, t_hi, sin_tab, tab, grid, R, dip_tol, sign_tol, tol, maxiter, lo, hi, row)
    count[c] = cnt
    for r in range(cnt):
        d = nan
        if one:
            if wp.isfinite(t_lo) and wp.isfinite(t_hi):
                d = s_refine_from(t_lo, t_hi, f_lo, f_hi, nc, Nc, pc, sin_tab, tab, tol, maxiter)
        else:
            d = s_refine(lo[row + r], hi[row + r], nc, Nc, pc, sin_tab, tab, tol, maxiter)
        if wp.isfinite(d):
            f, zi, e, st = s_eval(d, nc, Nc, pc, ell[c], status[c], sin_tab, cos_tab, tab, theta_i[c], kappa[c], 0)
            delta[row + r] = d
            res80[row + r] = f
            z[row + r] = zi
            energy[row + r] = e
            status_out[row + r] = st
            if st == ST_OK:
                ed, rr = s_direct(d, zi, nc, Nc, pc)
                energy_direct[row + r] = ed
                res91[row + r] = rr


@wp.kernel
def s_cells_of_rows(start: wp.array(dtype=wp.int32), n: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32),
                    p: wp.array(dtype=Any), origin: wp.array(dtype=Any), delta: wp.array(dtype=Any),
                    z: wp.array(dtype=Any), energy: wp.array(dtype=Any), status: wp.array(dtype=wp.int32), R: int,
                    min_segment: Any, clear_eps: Any, count: wp.array(dtype=wp.int32),
                    choice_c: wp.array(dtype=wp.int32), choice_r: wp.array(dtype=wp.int32),
                    first_status: wp.array(dtype=wp.int32), q0_max: wp.array(dtype=Any),
                    check: wp.array(dtype=wp.int32), delta_c: wp.array(dtype=Any), energy_c: wp.array(dtype=Any)):
    """reference.s_cells_of_rows: problem b's summary of the s_solve rows start[b]:start[b+1]
    (R slots each), s_root_extras per root (q_0 (78) and the extremes of q_k in logs, the
    excess (89) - 2N, MIN_SEGMENT, the collapse check) and the minimum choice_key of its ok
    roots (ties: the first root in (n, slot) order), where the rows lie."""
    b = wp.tid()
    o = origin[0]
    zero = o - o
    one = zero + type(o)(1.0)
    inf = type(o)(wp.inf)
    cnt = int(0)
    cc = int(-1)
    cr = int(-1)
    first = int(-1)
    chk = int(0)
    qmx = zero
    best = inf
    for c in range(start[b], start[b + 1]):
        nc = n[c]
        Nc = N[c]
        nf = type(o)(float(nc))
        Nf = type(o)(float(Nc))
        Jf = type(o)(float(wp.max(nc, Nc - nc)))
        pc = p[c]
        for r in range(R):
            i = c * R + r
            d = delta[i]
            if wp.isfinite(d):
                lz = wp.log(z[i])
                q0 = wp.exp(lz + pc * wp.log(nf + d))
                qa = wp.exp(lz + pc * wp.log(d))
                qb = wp.exp(lz + pc * wp.log(Jf + d))
                qmin = wp.min(qa, qb)
                qmax = wp.max(qa, qb)
                if wp.isnan(qa) or wp.isnan(qb):
                    qmin = type(o)(wp.nan)
                    qmax = type(o)(wp.nan)
                exact = wp.isfinite(q0) and wp.isfinite(qmin) and wp.isfinite(qmax) and q0 > zero \
                    and wp.abs(pc) <= type(o)(P_BIG)
                st = status[i]
                if st == ST_OK and exact and not (qmin >= min_segment):
                    st = ST_NON_FINITE
                bound = origin[c] + (Nf + one) * qmax
                clear = wp.isfinite(bound) and qmin > zero and qmin > clear_eps * bound
                if st == ST_OK and not (exact and clear):
                    chk = 1
                if first < 0:
                    first = st
                if st == ST_OK:
                    cnt += 1
                    qv = q0
                    if wp.isnan(q0):
                        qv = inf
                    qmx = wp.max(qmx, qv)
                    ex = type(o)(2.0) * (nf / (d * (nf + d)) + (Nf - nf) / (d * (Nf - nf + d)))
                    key = energy[i]
                    if wp.isfinite(ex):
                        key = ex
                    if key < best:
                        best = key
                        cc = c
                        cr = r
    count[b] = cnt
    choice_c[b] = cc
    choice_r[b] = cr
    first_status[b] = first
    q0_max[b] = qmx
    check[b] = chk
    delta_c[b] = type(o)(wp.nan)
    energy_c[b] = type(o)(wp.nan)
    if cc >= 0:
        delta_c[b] = delta[cc * R + cr]
        energy_c[b] = energy[cc * R + cr]


KERNELS = ("s_angle_table", "s_residual", "s_tail_bounds", "s_bracket_roots", "s_refine_roots",
           "s_evaluate", "s_energy_direct", "s_solve", "s_cells_of_rows")
