/* C-shaped dLAC (Sec. 7.1): w_k = ((N - k + k e^s)/N)^(1/a), F(s) = sum_k w_k sin(theta0 - k kappa). */
#include "dlac.h"

__kernel void c_angle_table(__global const real *theta0, __global const real *kappa, int J,
                            __global real *sin_t, __global real *cos_t) {
    size_t i = get_global_id(0);
    size_t b = i / J;
    int k = (int)(i - b * J);
    real phi = theta0[b] - (real)k * kappa[b];
    sin_t[i] = sin(phi);
    cos_t[i] = cos(phi);
}

/* log b_k = log((N - k + k e^s)/N); writes k e^s / (N - k + k e^s) (reference._c_log_base) */
inline real c_log_b(real s, int k, int N, real log_N, real *sig) {
    real lg = log_N;
    *sig = R(0);
    if (k == N) {
        lg = log((real)k) + s;
        *sig = exp(log((real)k) + s - lg);
    } else if (k > 0) {
        real lk = log((real)k) + s;
        lg = logaddexp_(log((real)(N - k)), lk);
        *sig = exp(lk - lg);
    }
    return lg - log_N;
}

/* log w_k; writes k e^s / (N - k + k e^s) (reference._c_log_w: log1p(u_k expm1(s)) for log b_k
 * where |1/a| > P_BIG and u_k expm1(s) >= -1/2) */
inline real c_log_w(real s, int k, int N, real a, real log_N, real *sig) {
    real lb = c_log_b(s, k, N, log_N, sig);
    if (fabs(a) * P_BIG < R(1)) {
        real x = ((real)k / (real)N) * expm1(s);
        if (x >= R(-0.5)) lb = log1p(x);
    }
    return lb / a;
}

inline real c_log_w_max(real s, int N, real a, real log_N) {
    real lmax = -INFINITY, sig;
    for (int k = 0; k <= N; ++k) lmax = fmax(lmax, c_log_w(s, k, N, a, log_N, &sig));
    return lmax;
}

/* scaled (72) */
inline real c_f(real s, int N, real a, __global const real *sin_t) {
    real log_N = log((real)N), lmax = c_log_w_max(s, N, a, log_N), F = R(0), sig;
    for (int k = 0; k <= N; ++k) F += exp(c_log_w(s, k, N, a, log_N, &sig) - lmax) * sin_t[k];
    return F;
}

/* scaled (72), (71) and d(72)/ds */
inline real c_f_g_df(real s, int N, real a, __global const real *sin_t, __global const real *cos_t,
                     real *G_out, real *dF_out) {
    real log_N = log((real)N), lmax = c_log_w_max(s, N, a, log_N);
    real F = R(0), G = R(0), dF = R(0), sig;
    for (int k = 0; k <= N; ++k) {
        real w = exp(c_log_w(s, k, N, a, log_N, &sig) - lmax);
        real sn = sin_t[k];
        F += w * sn;
        G += w * cos_t[k];
        dF += w * sig * sn;
    }
    *G_out = G;
    *dF_out = dF / a;
    return F;
}

/* log of term k of G_j (reference.c_level_residual), j >= 1: (p - j) log b_k + j log(k/N) */
inline real c_level_log_t(real s, int k, int N, real e, real j, real log_N, real *sig) {
    real lb = c_log_b(s, k, N, log_N, sig);
    return k > 0 ? e * lb + j * (log((real)k) - log_N) : -INFINITY;
}

/* scaled G_level of the derivative cascade ((72) for level 0) */
inline real c_level_f(real s, int N, real a, int level, __global const real *sin_t) {
    if (level == 0) return c_f(s, N, a, sin_t);
    real log_N = log((real)N), j = (real)level, e = R(1) / a - j, lmax = -INFINITY, G = R(0), sig;
    for (int k = 0; k <= N; ++k) lmax = fmax(lmax, c_level_log_t(s, k, N, e, j, log_N, &sig));
    for (int k = 0; k <= N; ++k) G += exp(c_level_log_t(s, k, N, e, j, log_N, &sig) - lmax) * sin_t[k];
    return G;
}

/* scaled G_level; writes dG_level/ds (reference._c_level) */
inline real c_level_f_df(real s, int N, real a, int level, __global const real *sin_t,
                         __global const real *cos_t, real *dG_out) {
    if (level == 0) {
        real G0;
        return c_f_g_df(s, N, a, sin_t, cos_t, &G0, dG_out);
    }
    real log_N = log((real)N), j = (real)level, e = R(1) / a - j, lmax = -INFINITY, G = R(0), dG = R(0), sig;
    for (int k = 0; k <= N; ++k) lmax = fmax(lmax, c_level_log_t(s, k, N, e, j, log_N, &sig));
    for (int k = 0; k <= N; ++k) {
        real t = exp(c_level_log_t(s, k, N, e, j, log_N, &sig) - lmax);
        real sn = sin_t[k];
        G += t * sn;
        dG += t * sig * sn;
    }
    *dG_out = dG * e;
    return G;
}

__kernel void c_residual(__global const real *s, __global const int *N, __global const real *a,
                         __global const real *sin_tab, __global const real *cos_tab, int J, int M,
                         __global real *F, __global real *G, __global real *dF) {
    size_t i = get_global_id(0);
    size_t b = i / M;
    real Gi, dFi;
    F[i] = c_f_g_df(s[i], N[b], a[b], sin_tab + b * J, cos_tab + b * J, &Gi, &dFi);
    G[i] = Gi;
    dF[i] = dFi;
}

/* bisection on d|F|/ds between two grid points (60 steps); returns s_min, writes F(s_min) */
inline real c_hidden_min(real sa, real sb, real sgn, int N, real a, __global const real *sin_t,
                         __global const real *cos_t, real *Fmin) {
    for (int it = 0; it < 60; ++it) {
        real sm = R(0.5) * (sa + sb), Gm, dFm;
        real Fm = c_f_g_df(sm, N, a, sin_t, cos_t, &Gm, &dFm);
        real dl = sm / a > R(0) ? R(1) / a : R(0);          /* d(lmax)/ds, lmax = fmax(0, s/a) */
        if ((dFm - Fm * dl) * sgn < R(0)) sa = sm; else sb = sm;
    }
    real sm = R(0.5) * (sa + sb);
    *Fmin = c_f(sm, N, a, sin_t);
    return sm;
}

/* reference.c_refine_roots for one bracket [x0, x1] at a cascade level: s (NaN without one) */
inline real c_refine(real x0, real x1, int Nb, real ab, int level, __global const real *sin_t,
                     __global const real *cos_t, real tol, int maxiter) {
    if (!(isfinite(x0) && isfinite(x1))) return NAN;
    real f0 = c_level_f(x0, Nb, ab, level, sin_t);
    real unit = fabs(ab) * P_BIG < R(1) ? fabs(ab) : R(1);   /* the scale of s (reference.c_refine_roots) */
    real x = R(0.5) * (x0 + x1);
    real dx = fabs(x1 - x0), dxold = dx;         /* the last step and the one before it */
    int done = 0;
    if (x0 == x1) { x = x0; done = 1; }
    for (int it = 0; !done && it < maxiter; ++it) {
        real df;
        real f = c_level_f_df(x, Nb, ab, level, sin_t, cos_t, &df);
        if (sign_(f) == sign_(f0)) { x0 = x; f0 = f; } else x1 = x;
        real xn = R(0.5) * (x0 + x1);
        if (df != R(0)) {             /* Newton inside the bracket, at most half the step before last */
            real xt = x - f / df;
            if (isfinite(xt) && xt > fmin(x0, x1) && xt < fmax(x0, x1) && fabs(xt - x) <= R(0.5) * dxold)
                xn = xt;
        }
        if (f == R(0)) xn = x;
        real step = fabs(xn - x);
        dxold = dx;
        dx = step;
        x = xn;
        done = f == R(0) || step < tol * fmax(unit, fabs(x)) || fabs(x1 - x0) < tol * unit;
    }
    return x;
}

/* reference._c_bracket_cascade for one curve: brackets into lo_b/hi_b[0:Rmax]; the count.
 * The zeros of G_k (the interior partition points of [-S, S]) are kept in lo_b[0:q] between
 * levels; step i writes at most slot i, after reading point i + 1 from it (s_cascade). */
inline int c_cascade(int Nb, real ab, real S, int m, __global const real *sin_t, __global const real *cos_t,
                     int Rmax, real tol, int maxiter, __global real *lo_b, __global real *hi_b) {
    int q = 0, cnt = 0;
    for (int k = m; k >= 0; --k) {
        real x = -S, xprev = -S, xnext = q > 0 ? lo_b[0] : S;
        real sx = sign_(c_level_f(x, Nb, ab, k, sin_t));
        cnt = 0;
        for (int i = 0; i < q + 2; ++i) {
            if (i > 0) {
                xprev = x;
                x = xnext;
                xnext = i < q ? lo_b[i] : S;
                real sprev = sx;
                sx = sign_(c_level_f(x, Nb, ab, k, sin_t));
                if (sprev * sx < R(0) && cnt < Rmax) {                 /* one zero of the monotone G_k */
                    if (k == 0) { hi_b[cnt] = x; lo_b[cnt] = xprev; }
                    else lo_b[cnt] = c_refine(xprev, x, Nb, ab, k, sin_t, cos_t, tol, maxiter);
                    ++cnt;
                }
            }
            if (sx == R(0) && cnt < Rmax && (i == 0 || x != xprev)) {   /* a zero at the point itself */
                if (k == 0) hi_b[cnt] = x;
                lo_b[cnt] = x;
                ++cnt;
            }
        }
        q = cnt;
    }
    for (int i = cnt; i < Rmax; ++i) { lo_b[i] = NAN; hi_b[i] = NAN; }    /* clear the scratch */
    return cnt;
}

__kernel void c_bracket_roots(__global const int *N, __global const real *a, __global const real *S,
                              __global const real *sin_tab, __global const real *cos_tab, int J, int grid,
                              int Rmax, real dip_tol, real sign_tol, real tol, int maxiter, __global real *lo,
                              __global real *hi, __global int *count) {
    size_t b = get_global_id(0);
    int Nb = N[b];
    real ab = a[b];
    __global const real *sin_t = sin_tab + b * J, *cos_t = cos_tab + b * J;
    __global real *lo_b = lo + b * Rmax, *hi_b = hi + b * Rmax;
    int cnt = 0;
    int sc = sign_changes(sin_t, Nb + 1, sign_tol);
    int bound = root_bound(sc, R(1) / ab);
    if (bound == 0) grid = 0;
    if (bound == 1) {                                            /* the signs at -S and S decide */
        real e = sign_(c_f(-S[b], Nb, ab, sin_t)) * sign_(c_f(S[b], Nb, ab, sin_t));
        if (e < R(0)) { cnt = insert_bracket(lo_b, hi_b, cnt, Rmax, -S[b], S[b]); grid = 0; }
        if (e > R(0)) grid = 0;
    }
    int m = ab > R(0) ? (int)ceil(R(1) / ab) : 0;                /* reference._derivatives */
    if (grid > 0 && sc >= 0 && m >= 1 && sc <= 1 && sc + m <= Rmax) {   /* reference.cascade_applies */
        cnt = c_cascade(Nb, ab, S[b], m, sin_t, cos_t, Rmax, tol, maxiter, lo_b, hi_b);
        grid = 0;
    }
    real x1 = R(0), f1 = R(0), s1 = R(0), x2 = R(0), f2 = R(0), s2 = R(0);
    for (int m = 0; m < grid; ++m) {
        real x = grid_point(-S[b], S[b], m, grid);
        real f = c_f(x, Nb, ab, sin_t);
        real s = sign_(f);
        if (m >= 1 && s1 * s <= R(0) && !(s1 == R(0) && m > 1))
            cnt = insert_bracket(lo_b, hi_b, cnt, Rmax, x1, s1 == R(0) ? x1 : x);
        if (m >= 2 && s2 == s1 && s1 == s && s1 != R(0) &&
            fmin(fabs(f2), fabs(f)) - fabs(f1) > dip_tol * fabs(f1)) {
            real fmin_;
            real smin = c_hidden_min(x2, x, s1, Nb, ab, sin_t, cos_t, &fmin_);
            if (fmin_ * s1 <= R(0)) {
                cnt = insert_bracket(lo_b, hi_b, cnt, Rmax, x2, smin);
                cnt = insert_bracket(lo_b, hi_b, cnt, Rmax, smin, x);
            }
        }
        x2 = x1; f2 = f1; s2 = s1;
        x1 = x; f1 = f; s1 = s;
    }
    count[b] = cnt;
}

__kernel void c_refine_roots(__global const int *N, __global const real *a, __global const real *sin_tab,
                             __global const real *cos_tab, int J, int Rmax, real tol, int maxiter,
                             __global const real *lo, __global const real *hi, __global real *s_out) {
    size_t i = get_global_id(0);
    size_t b = i / Rmax;
    s_out[i] = c_refine(lo[i], hi[i], N[b], a[b], 0, sin_tab + b * J, cos_tab + b * J, tol, maxiter);
}

/* reference.c_evaluate for one root s: returns the status, writes beta, q0, the energy, the
 * direct energy (87) and max |(91) residual| (NaN unless ok) */
inline int c_eval_one(real si, real elli, int Nb, real ab, __global const real *cos_t, real *beta_o, real *q0_o,
                      real *energy_o, real *edir_o, real *res_o) {
    real sig, log_N = log((real)Nb), G = R(0);
    for (int k = 0; k <= Nb; ++k) G += exp(c_log_w(si, k, Nb, ab, log_N, &sig)) * cos_t[k];   /* (71) */
    real q0i = elli / G;
    real r = si / ab;
    real b = fabs(r) < R(700) ? exp(r) : INFINITY;
    real sh = sinh(R(0.5) * si);
    *energy_o = R(2) * (real)Nb + R(8) / (real)Nb * sh * sh;
    *beta_o = b;
    *q0_o = q0i;
    int st = ST_OK;
    if (!(q0i > R(0))) st = ST_Q0_NONPOSITIVE;                                   /* q0_nonpositive */
    else {
        int ok = isfinite(b);
        for (int k = 0; k <= Nb; ++k) {
            real q = q0i * exp(c_log_w(si, k, Nb, ab, log_N, &sig));
            if (!(isfinite(q) && q > R(0))) ok = 0;
        }
        if (!ok) st = ST_NON_FINITE;                                         /* non_finite */
    }
    real e = NAN, res = NAN;
    if (st == ST_OK) {                                           /* (87) with lambda (92); (91) */
        real Q0 = pow(q0i * exp(c_log_w(si, 0, Nb, ab, log_N, &sig)), ab);
        real QN = pow(q0i * exp(c_log_w(si, Nb, Nb, ab, log_N, &sig)), ab);
        real Q1 = pow(q0i * exp(c_log_w(si, 1, Nb, ab, log_N, &sig)), ab);
        real dd = fabs(Q1 - Q0), lam = dd * dd / (Q0 * QN);
        real Qprev = Q0, Qprev2 = Q0;
        e = R(0);
        res = R(0);
        for (int k = 1; k <= Nb; ++k) {
            real Q = pow(q0i * exp(c_log_w(si, k, Nb, ab, log_N, &sig)), ab);
            real ua = Q / Qprev;
            e += ua + R(1) / ua + lam * Q0 * QN / (Qprev * Q);
            if (k >= 2) res = max_nan(res, fabs(riccati_(Qprev2, Qprev, Q) - R(2)));
            Qprev2 = Qprev;
            Qprev = Q;
        }
    }
    *edir_o = e;
    *res_o = res;
    return st;
}

__kernel void c_evaluate(__global const real *s, __global const real *ell, __global const int *N,
                         __global const real *a, __global const real *sin_tab, __global const real *cos_tab,
                         int J, __global real *beta, __global real *q0, __global real *energy,
                         __global real *energy_direct, __global real *residual, __global int *status) {
    size_t i = get_global_id(0);
    real b, q, e, ed, res;
    status[i] = c_eval_one(s[i], ell[i], N[i], a[i], cos_tab + i * J, &b, &q, &e, &ed, &res);
    beta[i] = b;
    q0[i] = q;
    energy[i] = e;
    energy_direct[i] = ed;
    residual[i] = res;
}

/* c_solve on GPUs (KernelBackend._c_solve_device): c_evaluate at every slot (b, r) of the
 * roots s (B, Rmax) of c_refine_roots, NaN and status -1 where s is NaN */
__kernel void c_evaluate_rows(__global const real *s, __global const real *ell, __global const int *N,
                              __global const real *a, __global const real *cos_tab, int J, int Rmax,
                              __global real *beta, __global real *q0, __global real *energy,
                              __global real *energy_direct, __global real *residual, __global int *status) {
    size_t i = get_global_id(0), b = i / Rmax;
    real si = s[i], bt = NAN, q = NAN, e = NAN, ed = NAN, res = NAN;
    int st = -1;
    if (isfinite(si)) st = c_eval_one(si, ell[b], N[b], a[b], cos_tab + b * J, &bt, &q, &e, &ed, &res);
    beta[i] = bt;
    q0[i] = q;
    energy[i] = e;
    energy_direct[i] = ed;
    residual[i] = res;
    status[i] = st;
}

/* reference.c_vertices for the root rows: row r of (rows, V, 2) the vertices gamma_0..gamma_{N+1}
 * (73) of curve rows_b[r] at its root rows_s[r], unit chord (q_0 from (71) with l = 1), NaN
 * beyond N + 2 */
__kernel void c_vertices(__global const int *rows_b, __global const real *rows_s, __global const int *N,
                         __global const real *a, __global const real *sin_tab, __global const real *cos_tab,
                         int J, int V, __global real *out) {
    size_t r = get_global_id(0);
    int b = rows_b[r], Nb = N[b];
    real si = rows_s[r], ab = a[b], sig, log_N = log((real)Nb), G = R(0);
    __global const real *sin_t = sin_tab + (size_t)b * J, *cos_t = cos_tab + (size_t)b * J;
    for (int k = 0; k <= Nb; ++k) G += exp(c_log_w(si, k, Nb, ab, log_N, &sig)) * cos_t[k];
    real q0i = R(1) / G, x = R(0), y = R(0);
    __global real *o = out + (size_t)r * V * 2;
    o[0] = R(0);
    o[1] = R(0);
    for (int k = 0; k <= Nb; ++k) {
        real q = q0i * exp(c_log_w(si, k, Nb, ab, log_N, &sig));
        x += q * cos_t[k];
        y += q * sin_t[k];
        o[2 * k + 2] = x;
        o[2 * k + 3] = y;
    }
    for (int k = Nb + 2; k < V; ++k) {
        o[2 * k] = NAN;
        o[2 * k + 1] = NAN;
    }
}

/* reference.c_cells: the summary of curve b's c_solve rows (B, Rmax) that a design map's cell
 * takes.  A root's status becomes non_finite where its energy is not finite or its shortest
 * segment q_0 min(1, beta) (74) is below min_segment, and after the check where q_0 l (the
 * world chord l) leaves the float range; check = 1 where an ok root is not clear of collapsing
 * (reference.c_clear_of_collapse, clear_eps = CLEAR_ULPS eps); the choice: the ok root of
 * least choice_key (the excess (8/N) sinh^2(s/2) where finite, else the energy), ties to the
 * lower slot.  Outputs per curve: count, choice (slot, -1), first_status, check, s and energy
 * of the choice (NaN where none). */
__kernel void c_cells(__global const real *s, __global const real *beta, __global const real *q0,
                      __global const real *energy, __global const int *status, __global const int *N,
                      __global const real *ell, __global const real *origin, int Rmax, real min_segment,
                      real clear_eps, __global int *count, __global int *choice, __global int *first_status,
                      __global int *check, __global real *s_c, __global real *energy_c) {
    size_t b = get_global_id(0);
    int cnt = 0, ch = -1, first = -1, chk = 0;
    real best = INFINITY, lb = ell[b], Nb = (real)N[b];
    for (int r = 0; r < Rmax; ++r) {
        size_t i = b * (size_t)Rmax + r;
        real si = s[i];
        if (!isfinite(si)) continue;
        int st = status[i];
        real q = q0[i], bt = beta[i], e = energy[i];
        if (st == ST_OK && !isfinite(e)) st = ST_NON_FINITE;
        if (st == ST_OK && !(q * fmin(R(1), bt) >= min_segment)) st = ST_NON_FINITE;
        if (st == ST_OK) {
            real qa = q, qb = q * bt;
            real qmin = fmin(qa, qb), qmax = fmax(qa, qb);
            real bound = origin[b] + lb * (Nb + R(1)) * qmax;
            if (!(isfinite(qa) && isfinite(qb) && isfinite(bound) && qmin > R(0) && lb * qmin > clear_eps * bound))
                chk = 1;
            if (!isfinite(q * lb) && isfinite(q)) st = ST_NON_FINITE;
        }
        if (first < 0) first = st;
        if (st == ST_OK) {
            ++cnt;
            real sh = sinh(R(0.5) * si);
            real x = R(8) / Nb * (sh * sh);
            real key = isfinite(x) ? x : e;
            if (key < best) { best = key; ch = r; }
        }
    }
    count[b] = cnt;
    choice[b] = ch;
    first_status[b] = first;
    check[b] = chk;
    s_c[b] = ch >= 0 ? s[b * (size_t)Rmax + ch] : NAN;
    energy_c[b] = ch >= 0 ? energy[b * (size_t)Rmax + ch] : NAN;
}
