/* S-shaped dLAC (Sec. 7.2): (80), (79) scaled by rho^-p, tail bounds, brackets, roots, z, (87).
 * With S_HELPERS_ONLY defined, the helpers alone (s_family.cl includes them with TABSPACE
 * __private: tables per work-item). */
#include "dlac.h"

/* reference._log_rho: log delta (p < 0), log(1 + delta), log(J + delta) (p > P_BIG) */
inline real s_log_rho(real d, real p, int J) {
    return p < R(0) ? log(d) : (p > P_BIG ? log((real)J + d) : log1p(d));
}

/* reference._s_log_w: log ((j + delta)/rho)^p; for |p| > P_BIG (big) p log1p(j / delta) or
 * p log1p((j - J)/(J + delta)) */
inline real s_log_w(int j, real d, real p, int J, real log_rho, int big) {
    if (!big) return p * (log((real)j + d) - log_rho);
    return p < R(0) ? p * log1p((real)j / d) : p * log1p((real)(min(j, J) - J) / ((real)J + d));
}

/* reference.s_residual, |p| > P_BIG: d log(w_j)/dt / p, -j / (j + delta) (p < 0) or
 * delta (J - j)/((j + delta)(J + delta)) (p > 0) */
inline real s_dlogw(int j, real d, real p, int J, real jd) {
    return p < R(0) ? -(real)j / jd : d * (real)(J - j) / (jd * ((real)J + d));
}

/* scaled (80) at delta = d */
inline real s_f(real d, int n, int N, real p, TABSPACE const real *sin_t) {
    int J = max(n, N - n), big = fabs(p) > P_BIG;
    real log_rho = s_log_rho(d, p, J), f = R(0);
    for (int k = 0; k <= N; ++k) {
        int j = abs(k - n);
        f += exp(s_log_w(j, d, p, J, log_rho, big)) * sin_t[j];
    }
    return f;
}

/* scaled (80) and d(80)/d(log delta); returns f, writes df */
inline real s_f_df(real d, int n, int N, real p, TABSPACE const real *sin_t, real *df) {
    int J = max(n, N - n), big = fabs(p) > P_BIG;
    real log_rho = s_log_rho(d, p, J), f = R(0), g = R(0), s2 = R(0);
    for (int k = 0; k <= N; ++k) {
        int j = abs(k - n);
        real jd = (real)j + d;
        real w = exp(s_log_w(j, d, p, J, log_rho, big));
        real s = sin_t[j];
        f += w * s;
        g += (p * d / jd) * w * s;
        if (big) s2 += s_dlogw(j, d, p, J, jd) * w * s;
    }
    *df = big ? p * s2 : g;                    /* reference.s_residual: the scaled f's slope */
    return f;
}

/* scaled (80), (79) and d(80)/d(log delta) */
inline real s_f_g_df(real d, int n, int N, real p, TABSPACE const real *sin_t,
                     TABSPACE const real *cos_t, real *g_out, real *df) {
    int J = max(n, N - n), big = fabs(p) > P_BIG;
    real log_rho = s_log_rho(d, p, J), f = R(0), g = R(0), dd = R(0), s2 = R(0);
    for (int k = 0; k <= N; ++k) {
        int j = abs(k - n);
        real jd = (real)j + d;
        real w = exp(s_log_w(j, d, p, J, log_rho, big));
        real s = sin_t[j];
        f += w * s;
        g += w * cos_t[j];
        dd += (p * d / jd) * w * s;
        if (big) s2 += s_dlogw(j, d, p, J, jd) * w * s;
    }
    *g_out = g;
    *df = big ? p * s2 : dd;                   /* reference.s_residual: the scaled f's slope */
    return f;
}

/* d/dt of the scaled (80): the scale rho^-p depends on t too; df itself where |p| > P_BIG
 * (s_f_df returns the scaled f's slope there) */
inline real s_scaled_slope(real f, real df, real d, real p) {
    real dlogw = p < R(0) ? -p : -p * d / (R(1) + d);
    return fabs(p) > P_BIG ? df : df + f * dlogw;
}

/* (89) */
inline real s_energy_(real d, int n, int N) {
    return R(2) * (real)N + R(2) * (R(2) / d - R(1) / ((real)n + d) - R(1) / ((real)(N - n) + d));
}

#ifndef S_HELPERS_ONLY
__kernel void s_angle_table(__global const real *theta_i, __global const real *kappa, int J,
                            __global real *sin_t, __global real *cos_t) {
    size_t i = get_global_id(0);
    size_t c = i / J;
    int j = (int)(i - c * J);
    real phi = theta_i[c] + (real)j * kappa[c];
    sin_t[i] = sin(phi);
    cos_t[i] = cos(phi);
}

__kernel void s_residual(__global const real *delta, __global const int *n, __global const int *N,
                         __global const real *p, __global const real *sin_t, __global const real *cos_t,
                         int J, int M, __global real *f, __global real *g, __global real *dfdt) {
    size_t i = get_global_id(0);
    size_t c = i / M;
    real gi, di;
    f[i] = s_f_g_df(delta[i], n[c], N[c], p[c], sin_t + c * J, cos_t + c * J, &gi, &di);
    g[i] = gi;
    dfdt[i] = di;
}
#endif

/* reference._s_tail_big for one candidate (|p| > P_BIG); returns certified, writes t_lo, t_hi;
 * lo_a, cert_a: s_tail's lower bound (kept for p < 0 and theta_I = 0) */
inline int s_tail_big(int n, int N, real theta_i, real kappa, real p, real t_limit, real lo_a, int cert_a,
                      real *t_lo, real *t_hi) {
    int J = max(n, N - n), both = min(n, N - n), neg = p < R(0);
    real Jr = (real)J, pa = fabs(p), pc = neg ? R(1) : p;
    real lJ = log(fmax(Jr, R(1)));
    real em = (pc - R(1)) * log(Jr + R(1)) - pc * lJ;          /* the largest exponent of lP1 (j = J) */
    real lim = R(0), rest = R(0), S0 = R(0), Js = R(0), K = R(0), F0 = R(0), P1 = R(0);
    for (int j = 0; j <= J; ++j) {
        real jr = (real)j, m = (j > 0 && j <= both) ? R(2) : R(1);
        real s = sin(theta_i + jr * kappa);
        S0 += m * s;
        Js += m * jr;
        K += m * (Jr - jr);
        if ((neg && j == 0) || (!neg && j == J)) lim += m * s;
        else rest += m * fabs(s);
        if (j > 0) {
            F0 += m * (exp(pc * (log(jr) - lJ)) * s);
            P1 += m * exp((pc - R(1)) * log(jr + R(1)) - pc * lJ - em);
        }
    }
    lim = fabs(lim);
    real lam = log(R(2) * rest / lim), t_new = NAN, t_old = NAN;
    if (lim > R(0))
        t_new = lam <= R(0) ? INFINITY                          /* the limit's term dominates everywhere */
              : (neg ? -log(expm1(lam / pa)) : log(R(1) / (-expm1(-lam / pa)) - Jr));
    if (neg) t_old = cert_a ? lo_a : NAN;
    else {
        real lF0 = log(fabs(F0)), lP1 = log(pc) + em + log(P1), four = log(R(4));
        t_old = fmin(fmin(R(0), lF0 - four - lP1), lJ + (lF0 - four) / pc);
    }
    real lo = -INFINITY;
    if (!isnan(t_new) && t_new > -t_limit) lo = t_new;
    if (!isnan(t_old) && t_old > -t_limit && !(t_old < lo)) lo = t_old;
    int ok = 1;
    if (lo == -INFINITY) { ok = 0; lo = -t_limit; }
    S0 = fabs(S0);
    real d_hi = neg ? R(2) * pa * Js / S0 : R(2) * p * K / S0 - Jr;
    real hi = log(fmax(fmax(Jr, R(1)), d_hi));
    if (!(isfinite(hi) && hi <= t_limit)) { ok = 0; hi = t_limit; }
    *t_lo = fmin(lo, hi);
    *t_hi = hi;
    return ok;
}

/* reference.s_tail_bounds for one candidate; returns certified, writes t_lo, t_hi */
inline int s_tail(int n, int N, real theta_i, real kappa, real pc, real t_limit, real *t_lo, real *t_hi) {
    real pa = fabs(pc);
    real H = R(0), F0 = R(0), P1 = R(0), S0 = R(0), Js = R(0), jmax = R(0);
    for (int k = 0; k <= N; ++k) {
        int j = abs(k - n);
        real jr = (real)j;
        real s = sin(theta_i + jr * kappa);
        S0 += s;
        Js += jr;
        jmax = fmax(jmax, jr);
        if (j > 0) {
            H += pow(jr, -pa);
            F0 += pow(jr, pc) * s;
            P1 += fmax(pow(jr, pc - R(1)), pow(jr + R(1), pc - R(1)));
        }
    }
    F0 = fabs(F0);
    P1 = pa * P1;
    S0 = fabs(S0);
    int ok = 1;
    /* delta -> 0 */
    int neg = pc < R(0);
    real t_a = log(fabs(sin(theta_i)) / (R(2) * H)) / pa;
    real t_b = fmin(R(0), log(F0 / (R(4) * P1)));
    real t_c = neg ? R(0) : log(F0 / R(4)) / pc;
    t_b = fmin(t_b, t_c);
    real lo = (neg && t_a > -t_limit) ? t_a : t_b;
    if (!isfinite(lo) || lo < -t_limit) { ok = 0; lo = -t_limit; }
    else lo = fmin(lo, R(0));
    /* delta -> inf */
    real cfac = fmax(R(1), pow(R(2), pc - R(1)));
    real hi = t_limit;
    int bad_hi = 1;
    if (S0 > R(0)) {
        hi = log(fmax(fmax(jmax, R(1)), R(2) * pa * cfac * Js / S0));
        bad_hi = !(isfinite(hi) && hi <= t_limit);
    }
    if (bad_hi) { ok = 0; hi = t_limit; }
    if (fabs(pc) > P_BIG) return s_tail_big(n, N, theta_i, kappa, pc, t_limit, lo, lo > -t_limit, t_lo, t_hi);
    *t_lo = lo;
    *t_hi = hi;
    return ok;
}

#ifndef S_HELPERS_ONLY
__kernel void s_tail_bounds(__global const int *n, __global const int *N, __global const real *theta_i,
                            __global const real *kappa, __global const real *p, real t_limit,
                            __global real *t_lo, __global real *t_hi, __global int *certified) {
    size_t c = get_global_id(0);
    real lo, hi;
    certified[c] = s_tail(n[c], N[c], theta_i[c], kappa[c], p[c], t_limit, &lo, &hi);
    t_lo[c] = lo;
    t_hi[c] = hi;
}
#endif

/* bisection on d|f|/dt between two grid points (60 steps); returns t_min, writes f(t_min) */
inline real s_hidden_min(real ta, real tb, real sgn, int n, int N, real p, TABSPACE const real *sin_t,
                         real *fmin) {
    for (int it = 0; it < 60; ++it) {
        real tm = R(0.5) * (ta + tb), dm = exp(tm), dfm;
        real fm = s_f_df(dm, n, N, p, sin_t, &dfm);
        if (s_scaled_slope(fm, dfm, dm, p) * sgn < R(0)) ta = tm; else tb = tm;
    }
    real tm = R(0.5) * (ta + tb);
    *fmin = s_f(exp(tm), n, N, p, sin_t);
    return tm;
}

/* reference.s_refine_roots for one bracket [a, b] in log(delta): delta (NaN without one) */
inline real s_refine(real a, real b, int nc, int Nc, real pc, TABSPACE const real *sin_t, real tol, int maxiter) {
    if (!(isfinite(a) && isfinite(b))) return NAN;
    real fa = s_f(exp(a), nc, Nc, pc, sin_t), fb = s_f(exp(b), nc, Nc, pc, sin_t);
    int side = 0;
    real x = R(0.5) * (a + b);
    real dx = fabs(b - a), dxold = dx;           /* the last step and the one before it */
    int done = 0;
    if (a == b) { x = a; done = 1; }
    int big = fabs(pc) > P_BIG;
    for (int it = 0; !done && it < maxiter; ++it) {
        real df;
        real f = s_f_df(exp(x), nc, Nc, pc, sin_t, &df);
        int conv = big && fabs(f / df) < tol * fmax(R(1), fabs(x));   /* reference.s_refine_roots */
        if (sign_(f) == sign_(fa)) {
            a = x; fa = f;
            if (side == 1) fb *= R(0.5);                    /* an end kept twice: halve its value */
            side = 1;
        } else {
            b = x; fb = f;
            if (side == -1) fa *= R(0.5);
            side = -1;
        }
        real xn = newton_falsi_bisect(x, f, df, a, b, fa, fb, R(0.5) * dxold);
        if (f == R(0) || conv) xn = x;
        real step = fabs(xn - x);
        dxold = dx;
        dx = step;
        x = xn;
        done = f == R(0) || conv || step < tol * fmax(R(1), fabs(x)) || fabs(b - a) < tol;
    }
    return exp(x);
}

/* reference._bracket_cascade for one candidate: brackets into lo_c/hi_c[0:Rmax]; the count.
 * The zeros of g_k (the interior partition points) are kept in lo_c[0:q] between levels;
 * step i writes at most slot i, after reading point i + 1 from it. */
inline int s_cascade(int nc, int Nc, real pc, real t_lo, real t_hi, int m, TABSPACE const real *sin_t, int Rmax,
                     real tol, int maxiter, __global real *lo_c, __global real *hi_c) {
    int q = 0, cnt = 0;
    for (int k = m; k >= 0; --k) {
        real e = pc - (real)k;
        real x = t_lo, xprev = t_lo, xnext = q > 0 ? lo_c[0] : t_hi;
        real sx = sign_(s_f(exp(x), nc, Nc, e, sin_t));
        cnt = 0;
        for (int i = 0; i < q + 2; ++i) {
            if (i > 0) {
                xprev = x;
                x = xnext;
                xnext = i < q ? lo_c[i] : t_hi;
                real sprev = sx;
                sx = sign_(s_f(exp(x), nc, Nc, e, sin_t));
                if (sprev * sx < R(0) && cnt < Rmax) {                 /* one zero of the monotone g_k */
                    if (k == 0) { hi_c[cnt] = x; lo_c[cnt] = xprev; }
                    else lo_c[cnt] = log(s_refine(xprev, x, nc, Nc, e, sin_t, tol, maxiter));
                    ++cnt;
                }
            }
            if (sx == R(0) && cnt < Rmax && (i == 0 || x != xprev)) {   /* a zero at the point itself */
                if (k == 0) hi_c[cnt] = x;
                lo_c[cnt] = x;
                ++cnt;
            }
        }
        q = cnt;
    }
    for (int i = cnt; i < Rmax; ++i) { lo_c[i] = NAN; hi_c[i] = NAN; }    /* clear the scratch */
    return cnt;
}

/* reference.s_bracket_roots for one candidate: brackets into lo_c/hi_c[0:Rmax]; the count.
 * wild: where a sine's sign is untrusted (sc < 0), the largest S^- over the untrusted signs
 * (190) bounds the roots where it is 1 (the fused kernels; s_bracket_roots keeps the
 * reference's grid there, wild = 0) */
inline int s_scan(int nc, int Nc, real pc, real t_lo, real t_hi, TABSPACE const real *sin_t, int grid, int Rmax,
                  real dip_tol, real sign_tol, real tol, int maxiter, __global real *lo_c, __global real *hi_c,
                  int wild) {
    int cnt = 0;
    int sc = sign_changes(sin_t, max(nc, Nc - nc) + 1, sign_tol);
    int bound = root_bound(sc, pc);
    if (sc < 0 && wild) {
        int scm = sign_changes_max(sin_t, max(nc, Nc - nc) + 1, sign_tol);
        if (scm == 1) bound = 1;
    }
    if (bound == 0) return 0;
    if (bound == 1) {                                               /* the signs at the two ends decide */
        real e = sign_(s_f(exp(t_lo), nc, Nc, pc, sin_t)) * sign_(s_f(exp(t_hi), nc, Nc, pc, sin_t));
        if (e < R(0)) return insert_bracket(lo_c, hi_c, cnt, Rmax, t_lo, t_hi);
        if (e > R(0)) return 0;
    }
    int m = derivatives(pc);
    if (sc >= 0 && m >= 1 && sc <= 1 && sc + m <= Rmax)             /* reference.cascade_applies */
        return s_cascade(nc, Nc, pc, t_lo, t_hi, m, sin_t, Rmax, tol, maxiter, lo_c, hi_c);
    real t1 = R(0), f1 = R(0), s1 = R(0), t2 = R(0), f2 = R(0), s2 = R(0);
    for (int m = 0; m < grid; ++m) {
        real t = grid_point(t_lo, t_hi, m, grid);
        real f = s_f(exp(t), nc, Nc, pc, sin_t);
        real s = sign_(f);
        if (m >= 1 && s1 * s <= R(0) && !(s1 == R(0) && m > 1))     /* exact zero counted once */
            cnt = insert_bracket(lo_c, hi_c, cnt, Rmax, t1, s1 == R(0) ? t1 : t);
        if (m >= 2 && s2 == s1 && s1 == s && s1 != R(0) &&             /* hidden pair (reference._dips) */
            fmin(fabs(f2), fabs(f)) - fabs(f1) > dip_tol * fabs(f1)) {
            real fmin_;
            real tmin = s_hidden_min(t2, t, s1, nc, Nc, pc, sin_t, &fmin_);
            if (fmin_ * s1 <= R(0)) {
                cnt = insert_bracket(lo_c, hi_c, cnt, Rmax, t2, tmin);
                cnt = insert_bracket(lo_c, hi_c, cnt, Rmax, tmin, t);
            }
        }
        t2 = t1; f2 = f1; s2 = s1;
        t1 = t; f1 = f; s1 = s;
    }
    return cnt;
}

#ifndef S_HELPERS_ONLY
__kernel void s_bracket_roots(__global const int *n, __global const int *N, __global const real *p,
                              __global const real *t_lo, __global const real *t_hi,
                              __global const real *sin_tab, int J, int grid, int Rmax, real dip_tol,
                              real sign_tol, real tol, int maxiter, __global real *lo, __global real *hi,
                              __global int *count) {
    size_t c = get_global_id(0);
    count[c] = s_scan(n[c], N[c], p[c], t_lo[c], t_hi[c], sin_tab + c * J, grid, Rmax, dip_tol, sign_tol,
                      tol, maxiter, lo + c * Rmax, hi + c * Rmax, 0);
}

__kernel void s_refine_roots(__global const int *n, __global const int *N, __global const real *p,
                             __global const real *sin_tab, int J, int Rmax, real tol, int maxiter,
                             __global const real *lo, __global const real *hi, __global real *delta) {
    size_t i = get_global_id(0);
    size_t c = i / Rmax;
    delta[i] = s_refine(lo[i], hi[i], n[c], N[c], p[c], sin_tab + c * J, tol, maxiter);
}
#endif

#define EMV real
#define EM_EXP exp
#define EM_LOG log
#include "s_tail.h"

/* reference.s_evaluate at one delta: returns the status, writes residual80, z, energy; with
 * tail, long candidates (s_tail.h) sum the terms j < EM_HEAD from the tables and the rest by
 * em_tail (s_solve evaluates its roots by the direct sums its refinement zeroed) */
inline int s_eval(real d, int nc, int Nc, real pc, real ell, int st, TABSPACE const real *sin_t,
                  TABSPACE const real *cos_t, real th, real kc, int tail, real *f, real *z, real *energy) {
    real g, df;
    int both = min(nc, Nc - nc), last = max(nc, Nc - nc);
    if (tail && em_long(last, kc, pc)) {
        real log_rho = s_log_rho(d, pc, last), F = R(0), G = R(0);
        for (int j = 0; j < EM_HEAD; ++j) {
            real w = exp(pc * (log((real)j + d) - log_rho)) * ((j > 0 && j <= both) ? R(2) : R(1));
            F += w * sin_t[j];
            G += w * cos_t[j];
        }
        em_tail(both, last, th, kc, d, pc, log_rho, &F, &G);
        *f = F;
        g = G;
    } else {
        *f = s_f_g_df(d, nc, Nc, pc, sin_t, cos_t, &g, &df);
    }
    real lr = s_log_rho(d, pc, last), zs = ell / g;               /* l / g: the scaled z */
    real zi = ell * exp(-pc * lr) / g;                               /* l / g with g unscaled */
    if (fabs(pc) > P_BIG) zi = sign_(zs) * exp(log(fabs(zs)) - pc * lr);   /* out of range: inf or 0 */
    real e = s_energy_(d, nc, Nc);
    if (st == ST_OK && !(zs > R(0))) st = ST_Z_NONPOSITIVE;
    if (st == ST_OK && !(isfinite(zs) && isfinite(e))) st = ST_NON_FINITE;
    *z = zi;
    *energy = e;
    return st;
}

#ifndef S_HELPERS_ONLY
/* s_evaluate (what GPUs run; CPU drivers take s_evaluate_vec of s_vec.cl): one delta a
 * work-item, no tables.  The terms k = n - j and k = n + j share (j + delta)^p and the angle
 * theta_I + j kappa (78), so the sums (80)/(79) run over j = 0..max(n, N - n), weight 2 where
 * both k exist (one loop for every j: the work-items of a warp stay in step).  The angles are
 * turned by a rotation recurrence, exact every EV_TURN_RESET terms: float32 as s_evaluate_vec
 * (4: on the long candidates of tests/test_kernels.py 2e-6 of the sums' size, 1.2e-5 at 8);
 * float32 powers through native exp2/log2 (one instruction each on NVIDIA's special-function
 * units, about 2^-22 relative).  Long candidates (s_tail.h): the head directly, the rest by
 * em_tail. */
#ifdef DLAC_FP64
#define EV_LOG2 log2
#define EV_EXP2 exp2
#define EV_TURN_RESET 32
#else
#define EV_LOG2 native_log2
#define EV_EXP2 native_exp2
#define EV_TURN_RESET 4
#endif
#define LOG2E R(1.44269504088896340735992468100189214)

__kernel void s_evaluate(__global const real *delta, __global const int *n, __global const int *N,
                         __global const real *p, __global const real *ell, __global const int *status,
                         __global const real *theta_i, __global const real *kappa, int J, int M,
                         __global real *f, __global real *z, __global real *energy, __global int *status_out) {
    size_t i = get_global_id(0);
    size_t c = i / M;
    int nc = n[c], Nc = N[c];
    real pc = p[c], d = delta[i], th = theta_i[c], kc = kappa[c];
    int both = min(nc, Nc - nc), last = max(nc, Nc - nc);
    int big = fabs(pc) > P_BIG;                                  /* near alpha = 1: the log1p form */
    real log_rho = s_log_rho(d, pc, last);
    int series = em_long(last, kc, pc);
    int direct = series ? EM_HEAD - 1 : last;
    /* turning by kappa: sin kappa and 1 - cos kappa (no drift of |(sin, cos)|) */
    real ch, sh = sincos(R(0.5) * kc, &ch), sk = R(2) * sh * ch, vk = R(2) * sh * sh;
    real pl2 = pc * (log_rho * LOG2E);
    real cj, sj = sincos(th, &cj);
    real w = big ? exp(s_log_w(0, d, pc, last, log_rho, 1)) : EV_EXP2(fma(pc, EV_LOG2(d), -pl2));   /* j = 0 */
    real F = w * sj, G = w * cj, jr = R(0);
    for (int j = 1; j <= direct; ++j) {
        jr += R(1);
        if (j % EV_TURN_RESET == 0) {
            sj = sincos(fma(jr, kc, th), &cj);
        } else {
            real s1 = sj + fma(cj, sk, -(sj * vk));
            cj = cj - fma(sj, sk, cj * vk);
            sj = s1;
        }
        w = big ? exp(s_log_w(j, d, pc, last, log_rho, 1))
                : EV_EXP2(fma(pc, EV_LOG2(jr + d), -pl2));            /* ((j + delta) / rho)^p */
        w = j <= both ? w + w : w;
        F = fma(w, sj, F);
        G = fma(w, cj, G);
    }
    if (series)
        em_tail(both, last, th, kc, d, pc, log_rho, &F, &G);
    real zs = ell[c] / G;                                        /* l / g: the scaled z */
    real zi = ell[c] * exp(-pc * log_rho) / G;                   /* l / g with g unscaled */
    if (big) zi = sign_(zs) * exp(log(fabs(zs)) - pc * log_rho);   /* out of range: inf or 0 */
    real e = s_energy_(d, nc, Nc);
    int st = status[c];
    if (st == ST_OK && !(zs > R(0))) st = ST_Z_NONPOSITIVE;
    if (st == ST_OK && !(isfinite(zs) && isfinite(e))) st = ST_NON_FINITE;
    f[i] = F;
    z[i] = zi;
    energy[i] = e;
    status_out[i] = st;
}
#endif

/* reference.s_energy_direct for one solution: returns (87), writes max |(91) residual| (k != n);
 * on Q_k = |k - n| + delta (q_k^a / z^a, (90)), lambda (92) times Q_0 Q_N = 1 */
inline real s_direct(real d, real zi, int nc, int Nc, real pc, real *residual) {
    real e = R(0), r = R(0), Qprev = (real)nc + d, ratio_prev = R(0);
    for (int k = 1; k <= Nc; ++k) {
        real Q = (real)abs(k - nc) + d;
        real inv = R(1) / Q, ua = Q / Qprev;
        e += ua + Qprev * inv + inv / Qprev;                         /* (87) */
        if (k >= 2 && k - 1 != nc) r = max_nan(r, fabs(ua + ratio_prev - R(2)));
        ratio_prev = Qprev * inv;
        Qprev = Q;
    }
    *residual = r;
    return e;
}

#ifndef S_HELPERS_ONLY
__kernel void s_energy_direct(__global const real *delta, __global const real *z, __global const int *n,
                              __global const int *N, __global const real *p,
                              __global real *energy, __global real *residual) {
    size_t i = get_global_id(0);
    real r;
    energy[i] = s_direct(delta[i], z[i], n[i], N[i], p[i], &r);
    residual[i] = r;
}
#endif

#ifndef S_HELPERS_ONLY
/* Fused S pipeline for one candidate: tail bounds, brackets, roots, z, energies; writes its
 * whole row (lo/hi are scratch). */
__kernel void s_solve(__global const int *n, __global const int *N, __global const real *theta_i,
                      __global const real *kappa, __global const real *p, __global const real *ell,
                      __global const int *status, __global const real *sin_tab, __global const real *cos_tab,
                      int J, int grid, int Rmax, real t_limit, real dip_tol, real sign_tol, real tol, int maxiter,
                      __global real *lo, __global real *hi, __global int *count, __global real *delta,
                      __global real *res80, __global real *z, __global real *energy, __global int *status_out,
                      __global real *energy_direct, __global real *res91) {
    size_t c = get_global_id(0);
    int nc = n[c], Nc = N[c];
    real pc = p[c], t_lo, t_hi;
    __global const real *sin_t = sin_tab + c * J, *cos_t = cos_tab + c * J;
    size_t row = c * Rmax;
    for (int r = 0; r < Rmax; ++r) {             /* the row's unused slots: NaN, status -1 */
        delta[row + r] = res80[row + r] = z[row + r] = energy[row + r] = NAN;
        energy_direct[row + r] = res91[row + r] = NAN;
        status_out[row + r] = -1;
    }
    s_tail(nc, Nc, theta_i[c], kappa[c], pc, t_limit, &t_lo, &t_hi);
    int cnt = s_scan(nc, Nc, pc, t_lo, t_hi, sin_t, grid, Rmax, dip_tol, sign_tol, tol, maxiter, lo + row, hi + row, 1);
    count[c] = cnt;
    for (int r = 0; r < cnt; ++r) {
        real d = s_refine(lo[row + r], hi[row + r], nc, Nc, pc, sin_t, tol, maxiter);
        if (!isfinite(d)) continue;
        real f, zi, e;
        int st = s_eval(d, nc, Nc, pc, ell[c], status[c], sin_t, cos_t, theta_i[c], kappa[c], 0, &f, &zi, &e);
        delta[row + r] = d;
        res80[row + r] = f;
        z[row + r] = zi;
        energy[row + r] = e;
        status_out[row + r] = st;
        if (st == ST_OK) {
            real rr;
            energy_direct[row + r] = s_direct(d, zi, nc, Nc, pc, &rr);
            res91[row + r] = rr;
        }
    }
}
#endif
