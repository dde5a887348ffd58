/* s_evaluate on vectors for CPU drivers (PoCL): one work-item evaluates VW deltas of one
 * candidate (double8 / float16), so the inner loop over the terms runs on SIMD lanes.  Terms
 * k = n - j and k = n + j share (j + delta)^p and the angle theta_I + j kappa (78): the sums
 * (80)/(79) run over j = 0..max(n, N - n) with weight 2 where both k exist.  Both float types
 * take the power through the log/exp polynomials of vec_math.h.  The angles theta_I + j kappa
 * are turned by a rotation recurrence (one sincos per TURN_RESET terms, the same for every
 * lane), so no table is needed: the kernel reads theta_I and kappa where the scalar
 * s_evaluate reads sin/cos tables.  delta > 0 (normal numbers), as everywhere in (78)-(80).
 *
 * Long candidates (s_tail.h): the terms j < EM_HEAD directly, the rest of the sums by the
 * Euler-Maclaurin formula (em_tail); the nodes' angles are shared by the lanes.  Candidates
 * with |p| > P_BIG (alpha near 1) take the terms through log1p (reference._s_log_w). */
#include "dlac.h"

/* the sums may fuse multiply-adds (they differ from numpy by rounding only) */
#pragma OPENCL FP_CONTRACT ON

#include "vec_math.h"

#ifdef DLAC_FP64
/* the inline vector polynomials of vec_math.h (about 1 ulp), with exp's full range: inf above
 * the double range, NaN kept */
inline realv exp_full(realv x) {
    realv y = expv(select(x, (realv)(R(709.0)), x > R(709.0)));
    y = select(y, (realv)(INFINITY), x > R(709.78));
    return select(y, x, isnan(x));
}
#define LOGV(x) logv(x)
#define EXPV(x) exp_full(x)
#define TURN_RESET 32
#else
#define LOGV(x) logv(x)
#define EXPV(x) expv(x)
#define TURN_RESET 4
#endif

/* sin/cos(theta + j kappa) as s_angle_table computes them */
inline void angle_at(real theta, real kappa, int j, real *s, real *c) {
    real phi = theta + (real)j * kappa;
    *s = sincos(phi, c);
}

/* (s, c) turned by kappa: sin/cos of the next angle */
inline void turn(real sk, real ck, real *s, real *c) {
    real s1 = *s * ck + *c * sk;
    *c = *c * ck - *s * sk;
    *s = s1;
}

#define EMV realv
#define EM_EXP EXPV
#define EM_LOG LOGV
#include "s_tail.h"

/* reference.s_evaluate for VW deltas of one candidate (M, the deltas per candidate, is a
 * multiple of VW) */
__kernel void s_evaluate_vec(__global const real *delta, __global const int *n, __global const int *N,
                             __global const real *p, __global const real *ell, __global const int *status,
                             __global const real *theta_i, __global const real *kappa, int J, int M,
                             __global real *f, __global real *z, __global real *energy,
                             __global int *status_out) {
    size_t i = get_global_id(0);
    size_t c = (i * VW) / M;
    int nc = n[c], Nc = N[c];
    real pc = p[c];
    realv d = VLOAD(i, delta);
    int both = min(nc, Nc - nc), last = max(nc, Nc - nc);
    int big = fabs(pc) > P_BIG;
    realv log_rho = pc < R(0) ? log(d) : (pc > P_BIG ? log((real)last + d) : log1p(d));
    real th = theta_i[c], kc = kappa[c], ck, sk = sincos(kc, &ck), sj, cj;
    /* long candidates: the head directly, the tail by Euler-Maclaurin */
    int series = em_long(last, kc, pc);
    int direct = series ? EM_HEAD - 1 : last;
    realv F = (realv)(R(0)), G = (realv)(R(0));
    if (big) {                                        /* reference._s_log_w */
        realv id = R(1) / d, iJd = R(1) / ((real)last + d);
        for (int j = 0; j <= last; ++j) {
            if (j % TURN_RESET == 0) angle_at(th, kc, j, &sj, &cj);
            else turn(sk, ck, &sj, &cj);
            realv w = EXPV(pc * log1p(pc < R(0) ? (real)j * id : (real)(j - last) * iJd));
            real m = (j > 0 && j <= both) ? R(2) : R(1);
            F += w * (m * sj);
            G += w * (m * cj);
        }
    } else
    for (int j = 0; j <= direct; ++j) {
        if (j % TURN_RESET == 0) angle_at(th, kc, j, &sj, &cj);
        else turn(sk, ck, &sj, &cj);
        realv w = EXPV(pc * (LOGV((real)j + d) - log_rho));
        real m = (j > 0 && j <= both) ? R(2) : R(1);
        F += w * (m * sj);
        G += w * (m * cj);
    }
    if (series)
        em_tail(both, last, th, kc, d, pc, log_rho, &F, &G);
    realv zs = ell[c] / G;                                          /* l / g: the scaled z */
    realv zi = ell[c] * EXPV(-pc * log_rho) / G;                     /* l / g with g unscaled */
    if (big) zi = sign(zs) * EXPV(log(fabs(zs)) - pc * log_rho);    /* out of range: inf or 0 */
    realv e = R(2) * (real)Nc + R(2) * (R(2) / d - R(1) / ((real)nc + d) - R(1) / ((real)(Nc - nc) + d));
    VSTORE(F, i, f);
    VSTORE(zi, i, z);
    VSTORE(e, i, energy);
    int s0 = status[c];
    intv sl = (intv)(s0);
    if (s0 == 0) {
        sl = select(sl, (intv)(ST_NON_FINITE), TOI(!(isfinite(zs) && isfinite(e))));
        sl = select(sl, (intv)(ST_Z_NONPOSITIVE), TOI(!(zs > R(0))));       /* z_nonpositive first */
    }
    VSTORE(sl, i, status_out);
}
