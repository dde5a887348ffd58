/* s_solve on vectors for CPU drivers (PoCL): the fused S-shaped solve (Sec. 7.2) of VW
 * candidates per work-item, one candidate per SIMD lane (double8 / float16), for the common
 * case p = 1/a < 0 (alpha < 1) with S^-(c) <= 1 and certified tails (s_solve_vec; for
 * p > 0, alpha > 1, see s_solve_pos_vec below).
 *
 * Grouping k = n - j and k = n + j, the scaled (80) is f(delta) = sum_j c_j ((j + delta)/delta)^p
 * with c_j = m_j sin(theta_I + j kappa) (78), m_j = 2 for 0 < j <= min(n, N - n), else 1,
 * j = 0..J = max(n, N - n).  Per lane:
 *  - one pass over j (angles by a rotation recurrence, re-anchored with sin/cos every TURN
 *    terms): S^-(c) with the SIGN_TOL test (reference.s_root_bound; a sine within it of 0
 *    may take either sign, and the largest S^- over those signs bounds the roots,
 *    docs/design_map.md (190): a design map's grid angles put many a sine at 0), and the sums of
 *    reference.s_tail_bounds for p < 0: H = sum_{j>0} m_j j^p (t_lo = log(|c_0| / 2H) / |p|),
 *    S0 = sum_j c_j and sum_j m_j j (t_hi).  Where both tails are certified, f at t_lo has
 *    the sign of its limit c_0 = sin(theta_I) and f at t_hi that of S0 (|f - limit| <= half
 *    the limit there), so with one sign change the root count of reference.s_bracket_roots
 *    is [sign(c_0) != sign(S0)]; S^-(c) = 0 gives no root;
 *  - the root in [t_lo, t_hi] (t = log delta) by safeguarded Halley iteration on
 *    H(t) = log P - log Q, P and Q the sums of (80) over the positive and the negative c_j
 *    (the same root; H is close to linear as delta -> 0), from the root of the small-delta
 *    asymptote of (80), bisection where a step leaves the bracket (about 2.4 steps per lane,
 *    3.7 per vector on the G1 benchmark);
 *  - at the root (the last pass): (80) (the residual), (79) for z, the closed-form energy
 *    (89), the status, and for status ok the direct energy (87) with lambda (92) and the
 *    (91) residual on the linear q_k^a = z^a (|k - n| + delta) (78), (90).
 * Lanes the kernel can't take (p > 0, p < -P_BIG (alpha near 1: reference._s_log_w), S^- > 1
 * for some signs of the untrusted sines, uncertified tails (c_0 = 0 among them), tail limits too close to the rounding noise, no
 * convergence) get count -1: the host solves them with the scalar s_solve.
 */
#include "dlac.h"
#include "vec_math.h"       /* realv, masks, logv / expv */

#ifdef DLAC_FP64
#define TURN 31             /* re-anchor the rotation every 32 terms */
#define TAIL_NOISE 1e-9     /* |S0| below this times sum |c_j|: the sign of f at t_hi is not trusted */
#define CONVI(x) convert_int8(x)
#define CONVM(x) convert_long8(x)
#else
#define TURN 3
#define TAIL_NOISE 1e-4f
#define CONVI(x) (x)
#define CONVM(x) (x)
#endif

/* How many k in 0..N have |k - n| = j (78), on the lanes act (else 0): 2 for
 * 0 < j <= min(n, N - n), else 1 */
inline realv term_weight_v(realv jf, maskv act, realv bothf) {
    return select((realv)(R(0)), select((realv)(R(1)), (realv)(R(2)), (jf > R(0)) && (jf <= bothf)), act);
}

/* One pass at t = log delta over j = 0..jv: P, Q (the scaled (80) over c_j > 0 / c_j < 0),
 * their t-moments P1 = sum w c sigma, P2 = sum w c sigma^2 (sigma = delta / (j + delta)), and
 * G = the scaled (79). */
inline void s_pass(realv t, realv th, realv kap, realv ckap, realv skap, realv Jf, realv bothf, realv p, int jv,
                   realv *P, realv *Q, realv *P1, realv *Q1, realv *P2, realv *Q2, realv *G) {
    realv d = exp(t);
    realv lgd = logv(d);
    realv sP = R(0), sQ = R(0), sP1 = R(0), sQ1 = R(0), sP2 = R(0), sQ2 = R(0), X = R(0);
    realv sn = R(0), cs = R(0);
    for (int j = 0; j <= jv; ++j) {
        realv jf = (realv)((real)j);
        if ((j & TURN) == 0) {
            realv phi = th + jf * kap;
            sn = sincos(phi, &cs);
        }
        maskv act = jf <= Jf;
        realv m = term_weight_v(jf, act, bothf);
        realv jd = jf + d;
        realv w = expv(p * (logv(jd) - lgd));              /* ((j + delta)/delta)^p <= 1 */
        realv sig = d / jd;
        realv c = m * sn;
        add_moments(w, c, sig, &sP, &sQ, &sP1, &sQ1, &sP2, &sQ2);
        X += w * (m * cs);
        realv sn1 = sn * ckap + cs * skap;                  /* theta_I + (j + 1) kappa */
        cs = cs * ckap - sn * skap;
        sn = sn1;
    }
    *P = sP; *Q = sQ; *P1 = sP1; *Q1 = sQ1; *P2 = sP2; *Q2 = sQ2; *G = X;
}

/* lane maximum of an int vector */
inline int vmax_i(intv v) {
    int x[VW];
    VSTORE(v, 0, x);
    int r = x[0];
    for (int l = 1; l < VW; ++l) r = max(r, x[l]);
    return r;
}

/* (87) and max |(91)| (k != n) on Q_k = |k - n| + delta (q_k^a / z^a, (90)); lambda (92)
 * times Q_0 Q_N is |Q_1 - Q_0|^2 = 1 */
inline void s_direct_vec(realv delta, realv nf, realv Nf, int Nv, realv *e_, realv *res_) {
    realv e = R(0), res = R(0);
    realv Qprev = nf + delta, ratio_prev = R(0);
    for (int k = 1; k <= Nv; ++k) {
        realv kf = (realv)((real)k);
        maskv act = kf <= Nf;
        realv Q = select((realv)(R(1)), fabs(kf - nf) + delta, act);
        realv inv = R(1) / Q;
        realv ua = Q / Qprev;
        realv term = ua + Qprev * inv + inv / Qprev;
        e += select((realv)(R(0)), term, act);
        realv ric = fabs(ua + ratio_prev - R(2));
        res = select(res, fmax(res, ric), act && (kf >= R(2)) && (kf - R(1) != nf));
        ratio_prev = Qprev * inv;
        Qprev = Q;
    }
    *e_ = e;
    *res_ = res;
}

/* At the root delta of the lanes one, with (80) f, z (79) and the scaled z zs = l / g there:
 * the closed-form energy (89), the status (st_in, else z_nonpositive or non_finite, from zs as
 * reference.s_evaluate), and for status ok (87) and (91) (s_direct_vec); into slot i of out
 * (delta, (80), z, energy, (87), (91): six rows of Bp) and of st_out, NaN and -1 on the other
 * lanes. */
inline void s_store_root(size_t i, int Bp, realv delta, realv f, realv z, realv zs, maskv one, intv st_in,
                         realv nf, realv Nf, int Nv, __global real *out, __global int *st_out) {
    realv energy = R(2) * Nf + R(2) * (R(2) / delta - R(1) / (nf + delta) - R(1) / ((Nf - nf) + delta));
    intv st = st_in;
    st = select(st, (intv)(ST_Z_NONPOSITIVE), CONVI(CONVM(st == ST_OK) && !(zs > R(0))));
    st = select(st, (intv)(ST_NON_FINITE), CONVI(CONVM(st == ST_OK) && !(isfinite(zs) && isfinite(energy))));
    maskv good = one && CONVM(st == ST_OK);
    realv e = R(0), res = R(0);
    if (any(good))
        s_direct_vec(delta, nf, Nf, Nv, &e, &res);
    realv nanv = (realv)(NAN);
    VSTORE(select(nanv, delta, one), i, out);
    VSTORE(select(nanv, f, one), i, out + Bp);
    VSTORE(select(nanv, z, one), i, out + 2 * (size_t)Bp);
    VSTORE(select(nanv, energy, one), i, out + 3 * (size_t)Bp);
    VSTORE(select(nanv, e, good), i, out + 4 * (size_t)Bp);
    VSTORE(select(nanv, res, good), i, out + 5 * (size_t)Bp);
    VSTORE(select((intv)(-1), st, CONVI(one)), i, st_out);
}

__kernel void s_solve_vec(__global const real *in, __global const int *iin, int Bp, real sign_tol, real tol,
                          int maxiter, real t_limit, __global real *out, __global int *iout) {
    size_t i = get_global_id(0);
    realv th = VLOAD(i, in), kap = VLOAD(i, in + Bp), p = VLOAD(i, in + 2 * Bp), ell = VLOAD(i, in + 3 * Bp);
    intv ni = VLOADI(i, iin), Ni = VLOADI(i, iin + Bp), st_in = VLOADI(i, iin + 2 * Bp);
    intv Ji = max(ni, Ni - ni), Bi = min(ni, Ni - ni);
    realv nf = CONVR(ni), Nf = CONVR(Ni), Jf = CONVR(Ji), bothf = CONVR(Bi);
    int jv = vmax_i(Ji), Nv = vmax_i(Ni);
    realv pa = fabs(p);
    realv ckap, skap = sincos(kap, &ckap);

    /* S^-(c) with SIGN_TOL (s_root_bound); the sums of s_tail_bounds (p < 0) */
    realv sn = R(0), cs = R(0), bp = R(-1), bm = R(-1);
    realv Hs = R(0), H1 = R(0), S0 = R(0), SA = R(0), Js = R(0), A = R(0);
    for (int j = 0; j <= jv; ++j) {
        realv jf = (realv)((real)j);
        if ((j & TURN) == 0) {
            realv phi = th + jf * kap;
            sn = sincos(phi, &cs);
        }
        maskv act = jf <= Jf;
        /* the recurrence's rounding must not flip a sign that the reference trusts: 4 sign_tol;
         * a sine below it may take either sign (the largest S^-, (190)) */
        count_sign_max(sn, act, R(4) * sign_tol, &bp, &bm);
        realv m = term_weight_v(jf, act, bothf);
        realv c = m * sn;
        S0 += c;
        SA += fabs(c);
        Js += m * jf;
        realv jp = expv(-pa * logv(fmax(jf, R(1))));          /* j^-|p| */
        Hs += select((realv)(R(0)), m * jp, jf > R(0));
        H1 += select((realv)(R(0)), m * jp / fmax(jf, R(1)), jf > R(0));     /* m_j j^(p-1) */
        A += select((realv)(R(0)), c * jp, jf > R(0));
        realv sn1 = sn * ckap + cs * skap;
        cs = cs * ckap - sn * skap;
        sn = sn1;
    }
    realv changes = fmax(fmax(bp, bm), R(0));               /* S^-(c) at most, whatever the untrusted signs */
    realv c0 = sin(th);
    /* tails (s_tail_bounds, p < 0): t_lo from |f - c_0| <= delta^|p| H, t_hi from
     * |f - S0| <= |p| sum_j m_j j / delta */
    realv t_a = log(fabs(c0) / (R(2) * Hs)) / pa;
    maskv lo_ok = (p < R(0)) && (t_a > -t_limit + R(1));       /* a margin: the reference must agree */
    realv t_lo = fmin(t_a, R(0));
    /* theta_I = 0 (c_0 = 0, a design map's grid angles): the unscaled f tends to f(0+) = A =
     * sum_{j>0} c_j j^p, |f - A| <= delta |p| sum_{j>0} m_j j^(p-1) (s_tail_bounds' t_b), so f
     * at t_lo has A's sign */
    maskv zero0 = c0 == R(0);
    realv t_b = fmin(R(0), log(fabs(A) / (R(4) * pa * H1)));
    lo_ok = select(lo_ok, (p < R(0)) && isfinite(t_b) && (t_b > -t_limit + R(1)), zero0);
    t_lo = select(t_lo, t_b, zero0);
    realv sign_lo = select(sign(c0), sign(A), zero0);          /* sign of f at t_lo */
    realv t_hi = log(fmax(fmax(Jf, R(1)), R(2) * pa * Js / fabs(S0)));
    maskv hi_ok = (fabs(S0) > TAIL_NOISE * SA) && (t_hi < t_limit - R(1));
    maskv grid = (changes > R(1)) || !(p < R(0)) || (pa > P_BIG) || ((changes == R(1)) && !(lo_ok && hi_ok));
    /* at most one root: one iff the certified signs of f at t_lo and at t_hi (S0's) differ */
    maskv one = (!grid) && (changes == R(1)) && (sign_lo != sign(S0));
    realv orient = sign(S0);                                   /* sign of f at t_hi */

    /* safeguarded Halley on H = log P - log Q in [t_lo, t_hi] */
    realv lo = select((realv)(R(-1)), t_lo, one), hi = select((realv)(R(1)), t_hi, one);
    /* start: the root of the small-delta asymptote c_0 + delta^|p| sum_{j>0} c_j j^p of the
     * scaled (80) where it has one, else delta = 1 */
    realv s0 = select((realv)(R(0)), log(-c0 / A) / pa, c0 * A < R(0));
    realv s = clamp(s0, lo, hi);
    realv prev = (realv)(INFINITY);
    maskv done = !one;
    realv P, Q, P1, Q1, P2, Q2, G;
    for (int it = 0; it <= maxiter; ++it) {
        s_pass(s, th, kap, ckap, skap, Jf, bothf, p, jv, &P, &Q, &P1, &Q1, &P2, &Q2, &G);
        if (!any(!done) || it == maxiter) break;
        realv H = log(P) - log(Q);
        realv m1 = p * (P1 / P - Q1 / Q);                    /* H' */
        realv pp = p * p - p;
        realv m2 = (pp * P2 + p * P1) / P - (p * P1 / P) * (p * P1 / P)
                   - ((pp * Q2 + p * Q1) / Q - (p * Q1 / Q) * (p * Q1 / Q));   /* H'' */
        maskv right = sign(H) == orient;                      /* the root lies left of s */
        hi = select(hi, s, right);
        lo = select(s, lo, right);
        realv den = R(2) * m1 * m1 - H * m2;
        realv step = H / m1;
        maskv hal = fabs(H * m2) < m1 * m1;                   /* Halley's correction is small */
        step = select(step, R(2) * H * m1 / den, hal);
        realv sc = fmax(R(1), fabs(s));
        realv d = fabs(step);
        /* converged on the raw step (a step that rounds to s must not fall back to bisection) */
        maskv conv = (H == R(0)) || (d < tol * sc) || (hi - lo < tol) || (d < NOISE * sc && d > R(0.25) * prev);
        realv sn_ = s - step;
        maskv bis = !(sn_ > lo && sn_ < hi);
        sn_ = select(sn_, R(0.5) * (lo + hi), bis);
        maskv stop = done || conv;
        s = select(sn_, s, stop);
        prev = select(select(d, (realv)(INFINITY), bis), prev, stop);     /* rounding floor: Newton steps only */
        done = stop;
    }
    grid = grid || !done;                                      /* no convergence: the scalar kernel */
    one = one && !grid;

    /* at the root: (80), z (79), (89), status, (87) and (91) */
    realv delta = exp(s);
    realv z = ell * exp(-p * log(delta)) / G;                  /* l / g with g unscaled */
    s_store_root(i, Bp, delta, P - Q, z, ell / G, one, st_in, nf, Nf, Nv, out, iout + Bp);
    intv cnt = select(select((intv)(0), (intv)(1), CONVI(one)), (intv)(-1), CONVI(grid));
    VSTORE(cnt, i, iout);
}

/* ------------------------------------------------------------------------------------------
 * s_solve_pos_vec: the fused S-shaped solve for 0 < p = 1/a <= P_MAX (alpha > 1) on vectors,
 * one candidate per SIMD lane, without a grid or a derivative cascade.  The kernel
 * (j + delta)^p of (80) has d^2 log / dj d delta = -p / (j + delta)^2 < 0: it is strictly
 * sign-regular of order 2, so where the c_j change sign once, with c_j >= 0 for j <= m and
 * <= 0 after it (or the reverse), every term of f(delta) / (m + delta)^p is monotone in delta
 * in the same direction, and (80) has at most one root (reference.s_root_bound;
 * kernels/opencl/cl/c_vec.cl has the same argument for (72)).  Per lane:
 *  - one pass over j: S^-(c) with the SIGN_TOL test and the sums of reference.s_tail_bounds
 *    for p > 0 (F0 = |sum_j m_j j^p c_j|, P1 = |p| sum_j m_j max(j^(p-1), (j+1)^(p-1)),
 *    S0, sum_j m_j j), the powers of j through one log and one exp a term;
 *  - (80) at t_lo and t_hi (s_level): one root in [t_lo, t_hi] iff their signs differ, none
 *    iff they agree (reference._bound_brackets), refined in t = log delta by s_refine_vec
 *    (reference.s_refine_roots: safeguarded Halley, Illinois false position, bisection);
 *  - at the root: (80) (the residual), (79) for z, (89), the status, and for status ok (87)
 *    and (91) (s_direct_vec).
 * Lanes the kernel can't take (S^- > 1 for some signs of the untrusted sines (190), uncertified tails, tail limits too close
 * to the rounding noise, (80) exactly 0 at t_lo or t_hi, p > P_MAX) get count -1: the host
 * solves them with the scalar s_solve.  Outputs: out[q Bp + c] for q = delta, (80), z,
 * energy, (87), (91); iout[c] = count, iout[Bp + c] = status.
 */
#define P_MAX 8             /* beyond it float32's (j + delta)^p runs out of range: the scalar kernel */

/* (80) with the exponent e (s_solve_pos_vec: e = p) at t = log delta: the sum
 * g = sum_j c_j (j + delta)^e scaled by rho^-e (rho = delta for e < 0, 1 + delta else, as
 * reference.s_residual), dg/dt and d2g/dt2 times the same scale (d sigma/dt = sigma (1 - sigma)
 * for sigma = delta / (j + delta)), and the scaled (79) G. */
inline void s_level(realv t, realv e, realv th, realv kap, realv ckap, realv skap, realv Jf, realv bothf, int jv,
                    realv *g, realv *dg, realv *d2g, realv *G) {
    realv d = exp(t);
    realv lrho = select(log1p(d), t, e < R(0));
    realv f = R(0), df = R(0), d2 = R(0), X = R(0), sn = R(0), cs = R(0);
    for (int j = 0; j <= jv; ++j) {
        realv jf = (realv)((real)j);
        if ((j & TURN) == 0) {
            realv phi = th + jf * kap;
            sn = sincos(phi, &cs);
        }
        maskv act = jf <= Jf;
        realv m = term_weight_v(jf, act, bothf);
        realv jd = jf + d;
        realv w = m * expv(e * (logv(jd) - lrho));
        realv c = w * sn;
        realv sig = d / jd;
        f += c;
        df += c * sig;
        d2 += c * sig * sig;
        X += w * cs;
        realv sn1 = sn * ckap + cs * skap;                  /* theta_I + (j + 1) kappa */
        cs = cs * ckap - sn * skap;
        sn = sn1;
    }
    *g = f;
    *dg = e * df;
    *d2g = e * ((e - R(1)) * d2 + df);
    *G = X;
}

/* reference.s_refine_roots on the lanes act: the zero in t of s_level's g with the exponent
 * e inside [a, b], where it has the values fa, fb; starts from the false-position
 * point and takes Halley's step where it stays inside (Newton's where Halley's correction
 * is large), else Illinois false position, else bisection.  Returns t. */
inline realv s_refine_vec(realv a, realv b, realv fa, realv fb, maskv act, realv e, realv th, realv kap,
                          realv ckap, realv skap, realv Jf, realv bothf, int jv, real tol, int maxiter) {
    realv x = R(0.5) * (a + b);
    realv xf = a - fa * (b - a) / (fb - fa);
    x = select(x, xf, isfinite(xf) && xf > fmin(a, b) && xf < fmax(a, b));
    maskv done = (!act) || (a == b);
    x = select(x, a, a == b);
    realv side = R(0);
    for (int it = 0; it < maxiter && any(!done); ++it) {
        realv f, df, d2f, G;
        s_level(x, e, th, kap, ckap, skap, Jf, bothf, jv, &f, &df, &d2f, &G);
        maskv same = (sign(f) == sign(fa)) && !done;
        maskv other = (sign(f) != sign(fa)) && !done;
        a = select(a, x, same);
        fa = select(fa, f, same);
        b = select(b, x, other);
        fb = select(fb, f, other);
        fb = select(fb, R(0.5) * fb, same && (side == R(1)));     /* an end kept twice: halve its value */
        fa = select(fa, R(0.5) * fa, other && (side == R(-1)));
        side = select(select(side, (realv)(R(-1)), other), (realv)(R(1)), same);
        realv lo = fmin(a, b), hi = fmax(a, b);                    /* newton_falsi_bisect */
        realv xn = R(0.5) * (a + b);
        realv xs = a - fa * (b - a) / (fb - fa);
        xn = select(xn, xs, isfinite(xs) && xs > lo && xs < hi);
        realv xt = x - f / df;
        realv xh = x - R(2) * f * df / (R(2) * df * df - f * d2f);
        xt = select(xt, xh, fabs(f * d2f) < df * df);
        xn = select(xn, xt, isfinite(xt) && xt > lo && xt < hi);
        xn = select(xn, x, f == R(0));
        realv step = fabs(xn - x);
        x = select(xn, x, done);
        done = done || (f == R(0)) || (step < tol * fmax(R(1), fabs(x))) || (fabs(b - a) < tol);
    }
    return x;
}

__kernel void s_solve_pos_vec(__global const real *in, __global const int *iin, int Bp, real sign_tol, real tol,
                              int maxiter, real t_limit, __global real *out, __global int *iout) {
    size_t i = get_global_id(0);
    realv th = VLOAD(i, in), kap = VLOAD(i, in + Bp), p = VLOAD(i, in + 2 * Bp), ell = VLOAD(i, in + 3 * Bp);
    intv ni = VLOADI(i, iin), Ni = VLOADI(i, iin + Bp), st_in = VLOADI(i, iin + 2 * Bp);
    intv Ji = max(ni, Ni - ni), Bi = min(ni, Ni - ni);
    realv nf = CONVR(ni), Nf = CONVR(Ni), Jf = CONVR(Ji), bothf = CONVR(Bi);
    int jv = vmax_i(Ji), Nv = vmax_i(Ni);
    realv pa = fabs(p);
    realv ckap, skap = sincos(kap, &ckap);

    /* S^-(c) with SIGN_TOL (s_root_bound); the sums of s_tail_bounds (p > 0) */
    realv sn = R(0), cs = R(0), bp = R(-1), bm = R(-1);
    realv S0 = R(0), SA = R(0), Js = R(0), F0 = R(0), P1 = R(0), ej = R(1);
    for (int j = 0; j <= jv; ++j) {
        realv jf = (realv)((real)j);
        if ((j & TURN) == 0) {
            realv phi = th + jf * kap;
            sn = sincos(phi, &cs);
        }
        maskv act = jf <= Jf;
        count_sign_max(sn, act, R(4) * sign_tol, &bp, &bm);     /* (190) */
        realv m = term_weight_v(jf, act, bothf);
        realv c = m * sn;
        S0 += c;
        SA += fabs(c);
        Js += m * jf;
        realv ej1 = expv((p - R(1)) * logv(jf + R(1)));     /* (j + 1)^(p - 1); ej = j^(p - 1) */
        maskv nz = act && (jf > R(0));
        F0 += select((realv)(R(0)), c * (jf * ej), nz);      /* j^p c_j */
        P1 += select((realv)(R(0)), m * fmax(ej, ej1), nz);
        ej = ej1;
        realv sn1 = sn * ckap + cs * skap;
        cs = cs * ckap - sn * skap;
        sn = sn1;
    }
    /* tails (s_tail_bounds, p > 0): t_lo from |f(delta) - f(0+)| <= delta^p |c_0| + delta P1,
     * t_hi from |(1 + x)^p - 1| <= |p| x max(1, 2^(p-1)) */
    F0 = fabs(F0);
    P1 = pa * P1;
    realv t_lo = fmin(fmin(R(0), log(F0 / (R(4) * P1))), log(F0 / R(4)) / p);
    maskv lo_ok = isfinite(t_lo) && (t_lo > -t_limit + R(1));  /* a margin: the reference must agree */
    t_lo = fmin(t_lo, R(0));
    realv cfac = fmax(R(1), exp((p - R(1)) * LOGE2));
    realv S0a = fabs(S0);
    realv t_hi = log(fmax(fmax(Jf, R(1)), R(2) * pa * cfac * Js / S0a));
    maskv hi_ok = (S0a > TAIL_NOISE * SA) && isfinite(t_hi) && (t_hi < t_limit - R(1));
    realv changes = fmax(fmax(bp, bm), R(0));               /* S^-(c) at most (190) */
    maskv take = (p > R(0)) && (p <= (real)P_MAX) && (changes <= R(1)) && lo_ok && hi_ok;

    /* at most one root: its bracket [t_lo, t_hi] where (80) changes sign between them */
    realv glo, ghi, dg, d2g, G;
    s_level(t_lo, p, th, kap, ckap, skap, Jf, bothf, jv, &glo, &dg, &d2g, &G);
    s_level(t_hi, p, th, kap, ckap, skap, Jf, bothf, jv, &ghi, &dg, &d2g, &G);
    realv sgn = sign(glo) * sign(ghi);
    take = take && (sgn != R(0));                             /* a zero at an end: the scalar kernel */
    maskv has = take && (sgn < R(0));
    realv t = t_lo;
    if (any(has))
        t = s_refine_vec(t_lo, t_hi, glo, ghi, has, p, th, kap, ckap, skap, Jf, bothf, jv, tol, maxiter);

    /* at the root: (80), z (79), (89), status, (87) and (91) */
    realv dl = exp(select(t_lo, t, has)), g = R(0), zz = R(0), zs = R(0);
    if (any(has)) {
        s_level(select(t_lo, t, has), p, th, kap, ckap, skap, Jf, bothf, jv, &g, &dg, &d2g, &G);
        zz = ell * exp(-p * log1p(dl)) / G;                   /* l / g with g unscaled */
        zs = ell / G;
    }
    s_store_root(i, Bp, dl, g, zz, zs, has, st_in, nf, Nf, Nv, out, iout + Bp);
    VSTORE(select((intv)(-1), CONVI(has) & (intv)(1), CONVI(take)), i, iout);
}
