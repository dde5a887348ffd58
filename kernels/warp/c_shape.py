"""Warp kernels, C-shaped dLAC (Sec. 7.1): (72), (71), brackets, roots, beta, q_0, energies
(see kernels/warp/common.py)."""
from __future__ import annotations

from typing import Any

import warp as wp

from .common import (P_BIG, ST_NON_FINITE, ST_OK, ST_Q0_NONPOSITIVE, add_zero_point, clear_brackets, derivatives,
                     expm1_, grid_point, insert_bracket, log1p_, logaddexp_, max_nan, partition_point, riccati_,
                     root_bound, sign_, sign_changes)


# ---------------------------------------------------------------------------------------------
# C-shaped (Sec. 7.1): w_k = ((N - k + k e^s)/N)^(1/a), F(s) = sum_k w_k sin(theta0 - k kappa)
# ---------------------------------------------------------------------------------------------

@wp.kernel
def c_angle_table(theta0: wp.array(dtype=Any), kappa: wp.array(dtype=Any), J: int,
                  sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any)):
    i = wp.tid()
    b = i // J
    k = i - b * J
    phi = theta0[b] - type(kappa[b])(k) * kappa[b]
    sin_tab[i] = wp.sin(phi)
    cos_tab[i] = wp.cos(phi)


@wp.func
def c_log_b(s: Any, k: int, N: int, log_N: Any):
    """log b_k = log((N - k + k e^s)/N) and k e^s / (N - k + k e^s) (reference._c_log_base)."""
    lg = log_N
    sig = type(s)(0.0)
    if k == N:
        lg = wp.log(type(s)(k)) + s
        sig = wp.exp(wp.log(type(s)(k)) + s - lg)
    elif k > 0:
        lk = wp.log(type(s)(k)) + s
        lg = logaddexp_(wp.log(type(s)(N - k)), lk)
        sig = wp.exp(lk - lg)
    return lg - log_N, sig


@wp.func
def c_log_w(s: Any, k: int, N: int, a: Any, log_N: Any):
    """log w_k and k e^s / (N - k + k e^s) (reference._c_log_w: log1p(u_k expm1(s)) for
    log b_k where |1/a| > P_BIG and u_k expm1(s) >= -1/2)."""
    lb, sig = c_log_b(s, k, N, log_N)
    if wp.abs(a) * type(a)(P_BIG) < type(a)(1.0):
        x = (type(s)(k) / type(s)(N)) * expm1_(s)
        if x >= type(s)(-0.5):
            lb = log1p_(x)
    return lb / a, sig


@wp.func
def c_log_w_max(s: Any, N: int, a: Any, log_N: Any):
    lmax = type(s)(-wp.inf)
    for k in range(N + 1):
        lw, sig = c_log_w(s, k, N, a, log_N)
        lmax = wp.max(lmax, lw)
    return lmax


@wp.func
def c_f(s: Any, N: int, a: Any, sin_tab: wp.array(dtype=Any), base: int):
    """Scaled (72) at s."""
    log_N = wp.log(type(s)(N))
    lmax = c_log_w_max(s, N, a, log_N)
    F = type(s)(0.0)
    for k in range(N + 1):
        lw, sig = c_log_w(s, k, N, a, log_N)
        F += wp.exp(lw - lmax) * sin_tab[base + k]
    return F


@wp.func
def c_f_g_df(s: Any, N: int, a: Any, sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any),
             base: int):
    """Scaled (72), (71) and d(72)/ds."""
    log_N = wp.log(type(s)(N))
    lmax = c_log_w_max(s, N, a, log_N)
    F = type(s)(0.0)
    G = type(s)(0.0)
    dF = type(s)(0.0)
    for k in range(N + 1):
        lw, sig = c_log_w(s, k, N, a, log_N)
        w = wp.exp(lw - lmax)
        sn = sin_tab[base + k]
        F += w * sn
        G += w * cos_tab[base + k]
        dF += w * sig * sn
    return F, G, dF / a


@wp.func
def c_level_log_t(s: Any, k: int, N: int, e: Any, j: Any, log_N: Any):
    """log of term k of G_j (reference.c_level_residual), j >= 1: (p - j) log b_k + j log(k/N)."""
    lb, sig = c_log_b(s, k, N, log_N)
    lt = type(s)(-wp.inf)
    if k > 0:
        lt = e * lb + j * (wp.log(type(s)(k)) - log_N)
    return lt, sig


@wp.func
def c_level_scale(s: Any, N: int, a: Any, level: int):
    """The setup of G_level's sum (reference._c_level): (log N, the level j, the exponent 1/a - j,
    the largest log term, the sum's scale)."""
    log_N = wp.log(type(s)(N))
    j = type(s)(level)
    e = type(s)(1.0) / a - j
    lmax = type(s)(-wp.inf)
    for k in range(N + 1):
        lt, sig = c_level_log_t(s, k, N, e, j, log_N)
        lmax = wp.max(lmax, lt)
    return log_N, j, e, lmax


@wp.func
def c_level_f(s: Any, N: int, a: Any, level: int, sin_tab: wp.array(dtype=Any), base: int):
    """Scaled G_level of the derivative cascade ((72) for level 0)."""
    if level == 0:
        return c_f(s, N, a, sin_tab, base)
    log_N, j, e, lmax = c_level_scale(s, N, a, level)
    G = type(s)(0.0)
    for k in range(N + 1):
        lt, sig = c_level_log_t(s, k, N, e, j, log_N)
        G += wp.exp(lt - lmax) * sin_tab[base + k]
    return G


@wp.func
def c_level_f_df(s: Any, N: int, a: Any, level: int, sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any),
                 base: int):
    """Scaled G_level and dG_level/ds (reference._c_level)."""
    if level == 0:
        F, G0, dF = c_f_g_df(s, N, a, sin_tab, cos_tab, base)
        return F, dF
    log_N, j, e, lmax = c_level_scale(s, N, a, level)
    G = type(s)(0.0)
    dG = type(s)(0.0)
    for k in range(N + 1):
        lt, sig = c_level_log_t(s, k, N, e, j, log_N)
        t = wp.exp(lt - lmax)
        sn = sin_tab[base + k]
        G += t * sn
        dG += t * sig * sn
    return G, dG * e


@wp.kernel
def c_residual(s: wp.array(dtype=Any), N: wp.array(dtype=wp.int32), a: wp.array(dtype=Any),
               sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any), J: int, M: int,
               F: wp.array(dtype=Any), G: wp.array(dtype=Any), dF: wp.array(dtype=Any)):
    i = wp.tid()
    b = i // M
    Fi, Gi, dFi = c_f_g_df(s[i], N[b], a[b], sin_tab, cos_tab, b * J)
    F[i] = Fi
    G[i] = Gi
    dF[i] = dFi


@wp.func
def c_hidden_min(sa: Any, sb: Any, sgn: Any, N: int, a: Any, sin_tab: wp.array(dtype=Any),
                 cos_tab: wp.array(dtype=Any), base: int):
    """Bisection on d|F|/ds between two grid points (60 steps): (s_min, F(s_min))."""
    zero = type(sa)(0.0)
    for it in range(60):
        sm = type(sa)(0.5) * (sa + sb)
        Fm, Gm, dFm = c_f_g_df(sm, N, a, sin_tab, cos_tab, base)
        dl = zero
        if sm / a > zero:
            dl = type(sa)(1.0) / a                  # d(lmax)/ds, lmax = max(0, s/a)
        if (dFm - Fm * dl) * sgn < zero:
            sa = sm
        else:
            sb = sm
    sm = type(sa)(0.5) * (sa + sb)
    return sm, c_f(sm, N, a, sin_tab, base)


@wp.func
def c_refine(x0: Any, x1: Any, Nb: int, ab: Any, level: int, sin_tab: wp.array(dtype=Any),
             cos_tab: wp.array(dtype=Any), tab: int, tol: Any, maxiter: int):
    """reference.c_refine_roots for one bracket [x0, x1] at a cascade level: s (NaN without one)."""
    if not (wp.isfinite(x0) and wp.isfinite(x1)):
        return x0 * type(x0)(wp.nan)
    one = type(x0)(1.0)
    zero = type(x0)(0.0)
    unit = one                         # the scale of s (reference.c_refine_roots)
    if wp.abs(ab) * type(ab)(P_BIG) < one:
        unit = wp.abs(ab)
    f0 = c_level_f(x0, Nb, ab, level, sin_tab, tab)
    x = type(x0)(0.5) * (x0 + x1)
    dx = wp.abs(x1 - x0)               # the last step and the one before it
    dxold = dx
    done = int(0)
    if x0 == x1:
        x = x0
        done = 1
    it = int(0)
    while done == 0 and it < maxiter:
        f, df = c_level_f_df(x, Nb, ab, level, sin_tab, cos_tab, tab)
        if sign_(f) == sign_(f0):
            x0 = x
            f0 = f
        else:
            x1 = x
        xn = type(x0)(0.5) * (x0 + x1)
        if df != zero:                 # Newton inside the bracket, at most half the step before last
            xt = x - f / df
            inside = wp.isfinite(xt) and xt > wp.min(x0, x1) and xt < wp.max(x0, x1)
            if inside and wp.abs(xt - x) <= type(x0)(0.5) * dxold:
                xn = xt
        if f == zero:
            xn = x
        step = wp.abs(xn - x)
        dxold = dx
        dx = step
        x = xn
        if f == zero or step < tol * wp.max(unit, wp.abs(x)) or wp.abs(x1 - x0) < tol * unit:
            done = 1
        it += 1
    return x


@wp.func
def c_cascade(Nb: int, ab: Any, S: Any, m: int, sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any),
              tab: int, R: int, tol: Any, maxiter: int, lo: wp.array(dtype=Any), hi: wp.array(dtype=Any),
              row: int):
    """reference._c_bracket_cascade for one curve: brackets into lo/hi[row:row+R]; the count.
    The zeros of G_k (the interior partition points of [-S, S]) are kept in lo[row:row+q]
    between levels; step i writes at most slot i, after reading point i + 1 from it (s_cascade)."""
    zero = type(ab)(0.0)
    q = int(0)
    cnt = int(0)
    k = m
    while k >= 0:
        x = -S
        sx = sign_(c_level_f(x, Nb, ab, k, sin_tab, tab))
        xprev = x
        xnext = partition_point(lo, row, 0, q, S)
        cnt = int(0)
        for i in range(q + 2):
            if i > 0:
                xprev = x
                x = xnext
                xnext = partition_point(lo, row, i, q, S)    # point i + 1, read before this step writes
                sprev = sx
                sx = sign_(c_level_f(x, Nb, ab, k, sin_tab, tab))
                if sprev * sx < zero and cnt < R:          # one zero of the monotone G_k
                    if k == 0:
                        hi[row + cnt] = x
                        lo[row + cnt] = xprev
                    else:
                        lo[row + cnt] = c_refine(xprev, x, Nb, ab, k, sin_tab, cos_tab, tab, tol, maxiter)
                    cnt += 1
            if sx == zero and cnt < R and (i == 0 or x != xprev):   # a zero at the point itself
                cnt = add_zero_point(lo, hi, row, cnt, k, x)
        q = cnt
        k -= 1
    clear_brackets(lo, hi, row, cnt, R, S * type(ab)(wp.nan))     # the scratch left in unused slots
    return cnt


@wp.kernel
def c_bracket_roots(N: wp.array(dtype=wp.int32), a: wp.array(dtype=Any), S: wp.array(dtype=Any),
                    sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any), J: int, grid: int,
                    R: int, dip_tol: Any, sign_tol: Any, tol: Any, maxiter: int, lo: wp.array(dtype=Any),
                    hi: wp.array(dtype=Any), count: wp.array(dtype=wp.int32)):
    b = wp.tid()
    Nb = N[b]
    ab = a[b]
    tab = b * J
    row = b * R
    zero = type(ab)(0.0)
    cnt = int(0)
    sc = sign_changes(sin_tab, tab, Nb + 1, sign_tol)
    bound = root_bound(sc, type(ab)(1.0) / ab)
    if bound == 0:
        grid = 0
    if bound == 1:                                   # the signs at -S and S decide
        e0 = sign_(c_f(-S[b], Nb, ab, sin_tab, tab))
        e1 = sign_(c_f(S[b], Nb, ab, sin_tab, tab))
        if e0 * e1 < zero:
            cnt = insert_bracket(lo, hi, row, cnt, R, -S[b], S[b])
            grid = 0
        if e0 * e1 > zero:
            grid = 0
    m = derivatives(type(ab)(1.0) / ab)
    if grid > 0 and sc >= 0 and m >= 1 and sc <= 1 and sc + m <= R:   # reference.cascade_applies
        cnt = c_cascade(Nb, ab, S[b], m, sin_tab, cos_tab, tab, R, tol, maxiter, lo, hi, row)
        grid = 0
    x1 = zero
    f1 = zero
    s1 = zero
    x2 = zero
    f2 = zero
    s2 = zero
    for m in range(grid):
        x = grid_point(-S[b], S[b], m, grid)
        f = c_f(x, Nb, ab, sin_tab, tab)
        s = sign_(f)
        if m >= 1:
            if s1 * s <= zero:
                if not (s1 == zero and m > 1):
                    e = x
                    if s1 == zero:
                        e = x1
                    cnt = insert_bracket(lo, hi, row, cnt, R, x1, e)
        if m >= 2:
            if s2 == s1 and s1 == s and s1 != zero and wp.min(wp.abs(f2), wp.abs(f)) - wp.abs(f1) > dip_tol * wp.abs(f1):
                smin, fmin = c_hidden_min(x2, x, s1, Nb, ab, sin_tab, cos_tab, tab)
                if fmin * s1 <= zero:
                    cnt = insert_bracket(lo, hi, row, cnt, R, x2, smin)
                    cnt = insert_bracket(lo, hi, row, cnt, R, smin, x)
        x2 = x1
        f2 = f1
        s2 = s1
        x1 = x
        f1 = f
        s1 = s
    count[b] = cnt


@wp.kernel
def c_refine_roots(N: wp.array(dtype=wp.int32), a: wp.array(dtype=Any), sin_tab: wp.array(dtype=Any),
                   cos_tab: wp.array(dtype=Any), J: int, R: int, tol: Any, maxiter: int,
                   lo: wp.array(dtype=Any), hi: wp.array(dtype=Any), s_out: wp.array(dtype=Any)):
    i = wp.tid()
    b = i // R
    s_out[i] = c_refine(lo[i], hi[i], N[b], a[b], 0, sin_tab, cos_tab, b * J, tol, maxiter)


@wp.func
def c_eval_one(si: Any, elli: Any, Nb: int, ab: Any, cos_tab: wp.array(dtype=Any), tab: int):
    """reference.c_evaluate for one root s: (beta, q0, energy, energy_direct, residual91, status)."""
    zero = type(si)(0.0)
    one = type(si)(1.0)
    nan = type(si)(wp.nan)
    log_N = wp.log(type(si)(Nb))
    G = zero                                       # (71) with unscaled w_k
    for k in range(Nb + 1):
        lw, sig = c_log_w(si, k, Nb, ab, log_N)
        G += wp.exp(lw) * cos_tab[tab + k]
    q0i = elli / G
    r = si / ab
    b = type(si)(wp.inf)
    if wp.abs(r) < type(si)(700.0):
        b = wp.exp(r)
    sh = wp.sinh(type(si)(0.5) * si)
    energy = type(si)(2.0) * type(si)(Nb) + type(si)(8.0) / type(si)(Nb) * sh * sh
    st = int(ST_OK)
    if not (q0i > zero):
        st = ST_Q0_NONPOSITIVE
    else:
        ok = wp.isfinite(b)
        for k in range(Nb + 1):
            lw, sig = c_log_w(si, k, Nb, ab, log_N)
            q = q0i * wp.exp(lw)
            if not (wp.isfinite(q) and q > zero):
                ok = False
        if not ok:
            st = ST_NON_FINITE
    e = nan
    res = nan
    if st == ST_OK:
        # (87) with lambda from (92), and max |(91) residual| (target 2)
        lw0, sg0 = c_log_w(si, 0, Nb, ab, log_N)
        lwN, sgN = c_log_w(si, Nb, Nb, ab, log_N)
        lw1, sg1 = c_log_w(si, 1, Nb, ab, log_N)
        Q0 = wp.pow(q0i * wp.exp(lw0), ab)
        QN = wp.pow(q0i * wp.exp(lwN), ab)
        Q1 = wp.pow(q0i * wp.exp(lw1), ab)
        dd = wp.abs(Q1 - Q0)
        lam = dd * dd / (Q0 * QN)
        e = zero
        res = zero
        Qprev = Q0
        Qprev2 = Q0
        for k in range(1, Nb + 1):
            lw, sig = c_log_w(si, k, Nb, ab, log_N)
            Q = wp.pow(q0i * wp.exp(lw), ab)
            ua = Q / Qprev
            e += ua + one / ua + lam * Q0 * QN / (Qprev * Q)
            if k >= 2:
                res = max_nan(res, wp.abs(riccati_(Qprev2, Qprev, Q) - type(si)(2.0)))
            Qprev2 = Qprev
            Qprev = Q
    return b, q0i, energy, e, res, st


@wp.func
def store_c_eval(i: int, b: Any, q: Any, e: Any, ed: Any, res: Any, st: int, beta: wp.array(dtype=Any),
                 q0: wp.array(dtype=Any), energy: wp.array(dtype=Any), energy_direct: wp.array(dtype=Any),
                 residual: wp.array(dtype=Any), status: wp.array(dtype=wp.int32)):
    """Slot i of c_evaluate's outputs: beta, q0, the energies (87)/(89), the residual, the status."""
    beta[i] = b
    q0[i] = q
    energy[i] = e
    energy_direct[i] = ed
    residual[i] = res
    status[i] = st


@wp.kernel
def c_evaluate(s: wp.array(dtype=Any), ell: wp.array(dtype=Any), N: wp.array(dtype=wp.int32),
               a: wp.array(dtype=Any), sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any),
               J: int, beta: wp.array(dtype=Any), q0: wp.array(dtype=Any),
               energy: wp.array(dtype=Any), energy_direct: wp.array(dtype=Any),
               residual: wp.array(dtype=Any), status: wp.array(dtype=wp.int32)):
    i = wp.tid()
    b, q, e, ed, res, st = c_eval_one(s[i], ell[i], N[i], a[i], cos_tab, i * J)
    store_c_eval(i, b, q, e, ed, res, st, beta, q0, energy, energy_direct, residual, status)


@wp.kernel
def c_evaluate_rows(s: wp.array(dtype=Any), ell: wp.array(dtype=Any), N: wp.array(dtype=wp.int32),
                    a: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any), J: int, R: int,
                    beta: wp.array(dtype=Any), q0: wp.array(dtype=Any), energy: wp.array(dtype=Any),
                    energy_direct: wp.array(dtype=Any), residual: wp.array(dtype=Any),
                    status: wp.array(dtype=wp.int32)):
    """c_solve on GPUs (KernelBackend._c_solve_device): c_evaluate at every slot (b, r) of the
    roots s (B, R), NaN and status -1 where s is NaN."""
    i = wp.tid()
    bi = i // R
    si = s[i]
    nan = type(si)(wp.nan)
    store_c_eval(i, nan, nan, nan, nan, nan, -1, beta, q0, energy, energy_direct, residual, status)
    if wp.isfinite(si):
        b, q, e, ed, res, st = c_eval_one(si, ell[bi], N[bi], a[bi], cos_tab, bi * J)
        store_c_eval(i, b, q, e, ed, res, st, beta, q0, energy, energy_direct, residual, status)


@wp.kernel
def c_vertices(rows_b: wp.array(dtype=wp.int32), rows_s: wp.array(dtype=Any), N: wp.array(dtype=wp.int32),
               a: wp.array(dtype=Any), sin_tab: wp.array(dtype=Any), cos_tab: wp.array(dtype=Any), J: int,
               V: int, out: wp.array(dtype=Any)):
    """reference.c_vertices for the root rows: row r of (rows, V, 2) the vertices (73) of curve
    rows_b[r] at its root rows_s[r], unit chord, NaN beyond N + 2."""
    r = wp.tid()
    b = rows_b[r]
    Nb = N[b]
    si = rows_s[r]
    ab = a[b]
    tab = b * J
    log_N = wp.log(type(si)(Nb))
    G = type(si)(0.0)
    for k in range(Nb + 1):
        lw, sig = c_log_w(si, k, Nb, ab, log_N)
        G += wp.exp(lw) * cos_tab[tab + k]
    q0i = type(si)(1.0) / G
    x = type(si)(0.0)
    y = type(si)(0.0)
    o = r * V * 2
    out[o] = x
    out[o + 1] = y
    for k in range(Nb + 1):
        lw, sig = c_log_w(si, k, Nb, ab, log_N)
        q = q0i * wp.exp(lw)
        x += q * cos_tab[tab + k]
        y += q * sin_tab[tab + k]
        out[o + 2 * k + 2] = x
        out[o + 2 * k + 3] = y
    for k in range(Nb + 2, V):
        out[o + 2 * k] = type(si)(wp.nan)
        out[o + 2 * k + 1] = type(si)(wp.nan)


@wp.kernel
def c_cells(s: wp.array(dtype=Any), beta: wp.array(dtype=Any), q0: wp.array(dtype=Any),
            energy: wp.array(dtype=Any), status: wp.array(dtype=wp.int32), N: wp.array(dtype=wp.int32),
            ell: wp.array(dtype=Any), origin: wp.array(dtype=Any), R: int, min_segment: Any, clear_eps: Any,
            count: wp.array(dtype=wp.int32), choice: wp.array(dtype=wp.int32),
            first_status: wp.array(dtype=wp.int32), check: wp.array(dtype=wp.int32), s_c: wp.array(dtype=Any),
            energy_c: wp.array(dtype=Any)):
    """reference.c_cells: the summary of curve b's c_solve rows (B, R) that a design map's cell
    takes (kernels/opencl/cl/c_shape.cl's c_cells, line by line)."""
    b = wp.tid()
    lb = ell[b]
    one = type(lb)(1.0)
    cnt = int(0)
    ch = int(-1)
    first = int(-1)
    chk = int(0)
    best = type(one)(wp.inf)
    Nb = type(one)(float(N[b]))
    for r in range(R):
        i = b * R + r
        si = s[i]
        if wp.isfinite(si):
            st = status[i]
            q = q0[i]
            bt = beta[i]
            e = energy[i]
            if st == ST_OK and not wp.isfinite(e):
                st = ST_NON_FINITE
            if st == ST_OK and not (q * wp.min(one, bt) >= min_segment):
                st = ST_NON_FINITE
            if st == ST_OK:
                qb = q * bt
                qmin = wp.min(q, qb)
                qmax = wp.max(q, qb)
                bound = origin[b] + lb * (Nb + one) * qmax
                if not (wp.isfinite(q) and wp.isfinite(qb) and wp.isfinite(bound) and qmin > type(one)(0.0)
                        and lb * qmin > clear_eps * bound):
                    chk = 1
                if (not wp.isfinite(q * lb)) and wp.isfinite(q):
                    st = ST_NON_FINITE
            if first < 0:
                first = st
            if st == ST_OK:
                cnt += 1
                sh = wp.sinh(type(one)(0.5) * si)
                x = type(one)(8.0) / Nb * (sh * sh)
                key = e
                if wp.isfinite(x):
                    key = x
                if key < best:
                    best = key
                    ch = r
    count[b] = cnt
    choice[b] = ch
    first_status[b] = first
    check[b] = chk
    nan = type(one)(wp.nan)
    s_c[b] = nan
    energy_c[b] = nan
    if ch >= 0:
        s_c[b] = s[b * R + ch]
        energy_c[b] = energy[b * R + ch]


KERNELS = ("c_angle_table", "c_residual", "c_bracket_roots", "c_refine_roots", "c_evaluate", "c_evaluate_rows",
           "c_vertices", "c_cells")
