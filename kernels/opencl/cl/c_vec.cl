/* c_solve on vectors for CPU drivers (PoCL): the fused C-shaped solve (Sec. 7.1) of VW curves
 * per work-item, one curve per SIMD lane (double8 / float16), for the curves whose sines
 * c_k = sin(theta0 - k kappa) change sign at most once, S^-(c) <= 1, for every a != 0.
 *
 * At most one root then, for alpha > 1 too (reference.c_root_bound):
 * (72) is F(x) = sum_k c_k K(u_k, x), x = e^s, u_k = k/N, K(u, x) = (1 + u (x - 1))^p, and
 * d^2 log K / du dx = p / (1 + u (x - 1))^2 has the sign of p, so K is strictly sign-regular of
 * order 2.  With c_k >= 0 for k <= m and c_k <= 0 for k > m (or the reverse), every term of
 * F(x) / K(u_m, x) = sum_k c_k K(u_k, x) / K(u_m, x) is monotone in x in the same direction,
 * strictly where c_k != 0, k != m (Karlin's variation diminishing for S^- <= 1); so are
 * log P - log Q (H below) and the count is 1 iff the signs of (72) at -S and S differ
 * (c_end_signs).  tests/test_c_solve.py checks this against the derivative cascade of
 * reference._c_bracket_cascade, which brackets without it.
 *
 * The host (kernels/opencl/c_shape.py) counts the sign changes S^-(c) in float64 and hands the
 * curves with more, or with an untrusted sine, to the grid (c_bracket_roots / c_refine_roots
 * / c_evaluate).  Two kernels, VW curves a work-item:
 *  - c_exist_vec (a > 0): the signs of (72) at -S and S (c_end_signs), hence the root count;
 *    for a < 0 they are those of c_N and c_0, which the host has;
 *  - c_solve_vec on the curves with one root, the host's vrow placing each one's vertices at
 *    its row of the output (the roots by curve, then root), so nothing is copied afterwards.
 * Per lane of c_solve_vec:
 *  - the start: the root of a quadrature model of (72) (c_model_nodes: about 50 terms instead
 *    of N + 1), by the Halley iteration below;
 *  - the root in [-S, S] by safeguarded Halley iteration on H(s) = log P(s) - log Q(s), where
 *    P and Q are the sums of (72) over the positive and the negative c_k: H has the root of
 *    (72) and is monotone (above).  From the model's root one pass over (72) usually
 *    suffices: its Halley step (below ACCEPT) is taken, and the vertices and G move to the new
 *    s to first order (the error is of the order of the step squared for them, cubed for s);
 *  - in each pass (c_pass): the sines c_k by a rotation recurrence (re-anchored with sin/cos
 *    every 32 terms); the prefix sums of the vertices (73);
 *  - at the root: (71) for q_0, beta, the closed-form energy, the direct energy (87) with
 *    lambda (92) and the (91) residual on (q_k)^a = q_0^a (N - k + k e^s)/N (74).
 *
 * Terms: u_k = (N - k) + k e^s (s <= 0) or (N - k) e^-s + k (s > 0), so that
 * log b_k = log u_k + max(s, 0) - log N never overflows; w_k = exp(p log b_k - max(0, p s))
 * (scaled by 1 / max_k w_k as reference.c_residual), log/exp from the inline polynomials of
 * vec_math.h (vectorised).
 */
#include "dlac.h"
#include "vec_math.h"       /* realv, masks, logv / expv */

/* term k of c_pass (sines sn_, cs_ of theta0 - k kappa); terms beyond maxN add nothing */
#define C_TERM(k_, sn_, cs_) do {                                                         \
        realv kf = (realv)((real)(k_));                                                   \
        maskv act = kf <= Nf;                                                             \
        realv nk = Nf - kf;                                                               \
        realv u = select(nk + kf * ex, nk * ex + kf, pos);                                \
        u = select((realv)(R(1)), u, act);                                                \
        realv w = expv(p * (logv(u) + shift) - lmax);                                     \
        realv sig = kf * xk / u;                                                          \
        realv c = select((realv)(R(0)), sn_, act);                                        \
        realv cc = select((realv)(R(0)), cs_, act);                                       \
        add_moments(w, c, sig, &sP, &sQ, &sP1, &sQ1, &sP2, &sQ2);                         \
        realv ws = w * sig;                                                               \
        X += w * cc;                                                                      \
        Y += w * c;                                                                       \
        X1 += ws * cc;                                                                    \
        Y1 += ws * c;                                                                     \
        if ((k_) <= maxN) {                                                               \
            VSTORE(X, 4 * (k_) + 4, scr);                                                 \
            VSTORE(Y, 4 * (k_) + 5, scr);                                                 \
            VSTORE(X1, 4 * (k_) + 6, scr);                                                \
            VSTORE(Y1, 4 * (k_) + 7, scr);                                                \
        }                                                                                 \
    } while (0)

/* One pass over the terms at s (VW lanes): writes the scaled sums of (72) over c_k > 0 (P)
 * and c_k < 0 (Q) with their first two s-derivative moments, (71) (G) and its moment G1, and
 * the prefix sums of w_k (cos, sin)(theta0 - k kappa) and of sigma_k w_k (cos, sin) (their
 * s-derivatives over p) into the work-item's interleaved scratch rows. */
inline void c_pass(realv s, realv th0, realv kap, realv ckap, realv skap, realv Nf, realv logN, realv p,
                   int maxN, __local real *scr, realv *P, realv *Q, realv *P1, realv *Q1, realv *P2, realv *Q2,
                   realv *G, realv *G1) {
    maskv pos = s > R(0);
    realv ex = expv(-fabs(s));                 /* e^s (s <= 0) or e^-s (s > 0) */
    realv shift = fmax(s, R(0)) - logN;
    realv lmax = fmax(R(0), p * s);
    realv xk = select(ex, (realv)(R(1)), pos);  /* sigma_k = k xk / u_k */
    realv sP = R(0), sQ = R(0), sP1 = R(0), sQ1 = R(0), sP2 = R(0), sQ2 = R(0), X = R(0), Y = R(0);
    realv X1 = R(0), Y1 = R(0);
    realv sn = R(0), cs = R(0);
    for (int r = 0; r < 4; ++r)
        VSTORE((realv)(R(0)), r, scr);
    for (int k = 0; k <= maxN; ++k) {
        if ((k & 31) == 0) {
            realv phi = th0 - (realv)((real)k) * kap;
            sn = sincos(phi, &cs);
        }
        C_TERM(k, sn, cs);
        realv sn1 = sn * ckap - cs * skap;
        cs = cs * ckap + sn * skap;
        sn = sn1;
    }
    *P = sP; *Q = sQ; *P1 = sP1; *Q1 = sQ1; *P2 = sP2; *Q2 = sQ2; *G = X; *G1 = X1;
}

/* The quadrature model of (72) that gives the Halley iteration its start: the first and the
 * last MODEL_K terms of the sum exactly, the terms MODEL_K..N - MODEL_K by the Euler-Maclaurin
 * formula to its first correction (the integral by MODEL_M-point Gauss-Legendre, the end
 * derivatives by fourth-order central differences).  Its root is within about 1e-7 of the
 * root of (72) for the bench's N = 300 curves (about MODEL_NODES terms instead of N + 1).
 * Nodes t_j and weight-times-sine  mwc_j = omega_j sin(theta0 - t_j kappa) per lane; gl holds
 * the Gauss-Legendre abscissae and weights on [-1, 1]. */
#define MODEL_K 8
#define MODEL_M 24
#define MODEL_NODES (2 * MODEL_K + MODEL_M + 10)
#define MODEL_MIN_N (4 * MODEL_K + MODEL_M)
#define MODEL_TOL 1e-9
#define SIGN_CLEAR 1e-4   /* c_end_signs: the model's sign stands where |P - Q| > SIGN_CLEAR (P + Q) */
#ifdef DLAC_FP64
#define ACCEPT 1e-6       /* c_halley: a Halley step below this ends the iteration */
#define MODEL_ACCEPT 1e-4 /* the same on the model */
#define END_TOL 1e-12     /* (72) at -S or S within this of 0 (relative): no trusted sign */
#else
#define ACCEPT 1e-3
#define MODEL_ACCEPT 1e-2
#define END_TOL 1e-5
#endif

inline void c_model_nodes(realv th0, realv kap, realv ckap, realv skap, realv Nf, __global const real *gl,
                          realv *mt, realv *mwc) {
    /* the sines at the integer nodes k = 0 .. K + 2 and N - K - 2 .. N by rotation from
     * theta0 and from theta0 - N kappa; sin only at the Gauss-Legendre nodes */
    realv sh[MODEL_K + 3], st[MODEL_K + 3];
    realv cs, cs2, phN = th0 - Nf * kap;
    realv sn = sincos(th0, &cs), sn2 = sincos(phN, &cs2);
    for (int q = 0; q < MODEL_K + 3; ++q) {
        sh[q] = sn;                                /* sin(theta0 - q kappa) */
        st[q] = sn2;                               /* sin(theta0 - (N - q) kappa) */
        realv s1 = sn * ckap - cs * skap;
        cs = cs * ckap + sn * skap;
        sn = s1;
        realv s2 = sn2 * ckap + cs2 * skap;
        cs2 = cs2 * ckap - sn2 * skap;
        sn2 = s2;
    }
    int j = 0;
    for (int k = 0; k < MODEL_K; ++k) {
        mt[j] = (realv)((real)k); mwc[j++] = sh[k];
        mt[j] = Nf - (real)k; mwc[j++] = st[k];
    }
    realv A = (realv)((real)MODEL_K), B = Nf - (real)MODEL_K;
    realv hw = R(0.5) * (B - A), tm = R(0.5) * (A + B);
    for (int i = 0; i < MODEL_M; ++i) {
        mt[j] = tm + hw * gl[i];
        mwc[j] = hw * gl[MODEL_M + i] * sin(th0 - mt[j] * kap);
        j++;
    }
    mt[j] = A; mwc[j++] = R(0.5) * sh[MODEL_K];
    mt[j] = B; mwc[j++] = R(0.5) * st[MODEL_K];
    const real fd[4] = {R(-1) / R(12), R(8) / R(12), R(-8) / R(12), R(1) / R(12)};   /* f'(t) at t + 2, 1, -1, -2 */
    const int off[4] = {2, 1, -1, -2};
    for (int i = 0; i < 4; ++i) {                 /* + (f'(B) - f'(A)) / 12 */
        mt[j] = B + (real)off[i]; mwc[j++] = (fd[i] / R(12)) * st[MODEL_K - off[i]];
        mt[j] = A + (real)off[i]; mwc[j++] = (-fd[i] / R(12)) * sh[MODEL_K + off[i]];
    }
}

/* c_pass on the model: the sums P, Q (over the nodes with omega_j c_j > 0 and < 0) and their
 * s-derivative moments, as c_pass computes them on the terms of (72). */
inline void c_model_pass(realv s, realv Nf, realv logN, realv p, const realv *mt, const realv *mwc,
                         realv *P, realv *Q, realv *P1, realv *Q1, realv *P2, realv *Q2) {
    maskv pos = s > R(0);
    realv ex = expv(-fabs(s));
    realv shift = fmax(s, R(0)) - logN;
    realv lmax = fmax(R(0), p * s);
    realv xk = select(ex, (realv)(R(1)), pos);
    realv sP = R(0), sQ = R(0), sP1 = R(0), sQ1 = R(0), sP2 = R(0), sQ2 = R(0);
    for (int j = 0; j < MODEL_NODES; ++j) {
        realv t = mt[j];
        realv nt = Nf - t;
        realv u = select(nt + t * ex, nt * ex + t, pos);
        realv w = expv(p * (logv(u) + shift) - lmax);
        realv sig = t * xk / u;
        add_moments(w, mwc[j], sig, &sP, &sQ, &sP1, &sQ1, &sP2, &sQ2);
    }
    *P = sP; *Q = sQ; *P1 = sP1; *Q1 = sQ1; *P2 = sP2; *Q2 = sQ2;
}

/* One safeguarded Halley step on H = log P - log Q (H' and H'' from the moments) for the
 * lanes not done: the bracket [lo, hi] shrinks by the sign of H (orient = its sign at s = S),
 * a step leaving it bisects, as does a NaN H (P and Q both under- or overflowed); a lane is
 * done when H = 0, the step is below tol (relative to max(1, |s|)), the bracket is below tol,
 * or the steps stall at the rounding floor; it is
 * also done, after taking the step, when a Halley step (not Newton's, not a bisection) is
 * below accept: the error after it is of the order of the step cubed. */
inline void c_halley(realv P, realv Q, realv P1, realv Q1, realv P2, realv Q2, realv p, realv orient, real tol,
                     real accept, realv *s_, realv *lo_, realv *hi_, realv *prev_, maskv *done_, realv *niter) {
    realv s = *s_, lo = *lo_, hi = *hi_, prev = *prev_;
    maskv done = *done_;
    realv H = log(P) - log(Q);
    realv m1 = p * (P1 / P - Q1 / Q);                    /* H' */
    realv pp = p * p - p;
    realv m2 = (pp * P2 + p * P1) / P - (p * P1 / P) * (p * P1 / P)
               - ((pp * Q2 + p * Q1) / Q - (p * Q1 / Q) * (p * Q1 / Q));   /* H'' */
    maskv bad = isnan(H);                                 /* P, Q under/overflowed: no side known */
    maskv right = sign(H) == orient;                      /* the root lies left of s */
    hi = select(hi, s, right && !bad);
    lo = select(s, lo, right || bad);
    realv den = R(2) * m1 * m1 - H * m2;
    realv step = H / m1;
    maskv hal = fabs(H * m2) < m1 * m1;                   /* Halley's correction is small */
    step = select(step, R(2) * H * m1 / den, hal);
    realv sc = fmax(R(1), fabs(s));
    realv d = fabs(step);
    /* converged on the raw step (a step that rounds to s must not fall back to bisection) */
    maskv conv = (H == R(0)) || (d < tol * sc) || (hi - lo < tol) || (d < NOISE * sc && d > R(0.25) * prev);
    realv sn_ = s - step;
    maskv bis = !(sn_ > lo && sn_ < hi) || bad;           /* bisect where no step is known */
    sn_ = select(sn_, R(0.5) * (lo + hi), bis);
    maskv stop = done || conv;
    maskv take = (!stop) && hal && (!bis) && (d < accept * sc);
    *s_ = select(sn_, s, stop);
    *prev_ = select(select(d, (realv)(INFINITY), bis), prev, stop);     /* rounding floor: Newton steps only */
    *lo_ = lo;
    *hi_ = hi;
    *done_ = stop || take;
    *niter += select((realv)(R(1)), (realv)(R(0)), stop);
}

/* The exact stage on the lanes not done: safeguarded Halley on H = log P - log Q over (72)
 * itself from s in [lo, hi] (orient: the sign of (72) at hi), one c_pass an iteration (at
 * least one: its prefix sums are the vertices); a lane whose last step came after its last
 * pass (taken below ACCEPT) has G moved to the new s to first order (also where other lanes
 * go on: it repeats that pass, see the loop): d/ds of w_k is
 * p sigma_k w_k, so X(s + ds) = X + ds p X1 (dsp = (s - s_pass) p; c_finish moves the
 * vertices alike). */
inline void c_polish(realv *s_, realv lo, realv hi, realv orient, maskv done, realv th0, realv kap, realv ckap,
                     realv skap, realv Nf, realv logN, realv p, int maxN, real tol, int maxiter, __local real *scr,
                     realv *s_pass, realv *G_, realv *dsp) {
    realv s = *s_, prev = (realv)(INFINITY), niter = R(0), sp = s;
    realv P, Q, P1, Q1, P2, Q2, G, G1;
    for (int it = 0; it < maxiter; ++it) {
        /* a lane done before this pass repeats its last one (at sp: the same bits, its sums and
         * prefix rows unchanged), so that its outputs are those of its own steps whatever its
         * neighbours in the vector still need: a curve's row does not depend on its batch */
        realv at = select(s, sp, done);
        c_pass(at, th0, kap, ckap, skap, Nf, logN, p, maxN, scr, &P, &Q, &P1, &Q1, &P2, &Q2, &G, &G1);
        sp = at;
        c_halley(P, Q, P1, Q1, P2, Q2, p, orient, tol, R(ACCEPT), &s, &lo, &hi, &prev, &done, &niter);
        if (!any(!done)) break;
    }
    *s_ = s;
    *s_pass = sp;
    *dsp = (s - sp) * p;
    *G_ = G + *dsp * G1;
}

/* vertex k of every lane (73): the prefix sums of the last pass moved to s (dsp) over G */
inline void c_vertex(int k, __local const real *scr, realv dsp, realv ig, realv nl, realv *vx, realv *vy) {
    maskv in_ = (realv)((real)k) <= nl + R(1);
    *vx = select((realv)(NAN), (VLOAD(4 * k, scr) + dsp * VLOAD(4 * k + 2, scr)) * ig, in_);
    *vy = select((realv)(NAN), (VLOAD(4 * k + 1, scr) + dsp * VLOAD(4 * k + 3, scr)) * ig, in_);
}

/* float64: the vertices go past the caches where the compiler has clang's non-temporal store
 * (PoCL): a batch's vertices (about 5 KB a curve) are not read again by the kernel, and a plain
 * store first reads each line it writes.  It needs 64-byte aligned lines: the host pads the rows
 * of vert to whole lines (measured, padded rows and these stores together: 2.69 -> 2.41
 * us/curve, 10^4 curves, N = 300).  An sfence after them where there is one (x86): streaming
 * stores are weakly ordered. */
#if defined(__has_builtin)
#if __has_builtin(__builtin_nontemporal_store)
#define STREAM_STORE 1
#if __has_builtin(__builtin_ia32_sfence)
#define STREAM_FENCE() __builtin_ia32_sfence()
#endif
#endif
#endif
#ifndef STREAM_FENCE
#define STREAM_FENCE()
#endif

/* Term k of the direct energy (87) on (q_k)^a = q_0^a u_k / N (74), u_k = N - k + k e^s (or
 * that times e^-s), and of the (91) residual, from u_k, 1 / u_k and the previous term's */
inline void c_energy_term(realv kf, realv u, realv inv, realv Nf, realv d2, realv *u_prev, realv *inv_prev,
                          realv *ratio_prev, realv *e, realv *res91) {
    maskv act = kf <= Nf;
    realv ua = u * *inv_prev;                                 /* (u_k)^a = Q_k / Q_{k-1} */
    realv term = ua + *u_prev * inv + d2 * *inv_prev * inv;
    *e += select((realv)(R(0)), term, act);
    realv ric = fabs(ua + *ratio_prev - R(2));               /* (91): (u_k)^a + 1/(u_{k-1})^a */
    *res91 = select(*res91, fmax(*res91, ric), act && (kf >= R(2)));
    *ratio_prev = *u_prev * inv;
    *u_prev = u;
    *inv_prev = inv;
}

#ifdef DLAC_FP64
/* r[i][l] -> r[l][i] for 8 x 8 doubles, in three rounds of shuffles */
inline void transpose8(realv *r) {
    const ulong8 ev = (ulong8)(0, 8, 2, 10, 4, 12, 6, 14), od = (ulong8)(1, 9, 3, 11, 5, 13, 7, 15);
    const ulong8 lo2 = (ulong8)(0, 1, 8, 9, 4, 5, 12, 13), hi2 = (ulong8)(2, 3, 10, 11, 6, 7, 14, 15);
    const ulong8 lo4 = (ulong8)(0, 1, 2, 3, 8, 9, 10, 11), hi4 = (ulong8)(4, 5, 6, 7, 12, 13, 14, 15);
    realv a[8], b[8];
    for (int q = 0; q < 8; q += 2) {
        a[q] = shuffle2(r[q], r[q + 1], ev);          /* lanes 0 2 4 6 of rows q, q + 1 */
        a[q + 1] = shuffle2(r[q], r[q + 1], od);      /* lanes 1 3 5 7 */
    }
    for (int q = 0; q < 8; q += 4) {
        for (int h = 0; h < 2; ++h) {
            b[q + h] = shuffle2(a[q + h], a[q + h + 2], lo2);      /* lanes h, h + 4 of rows q .. q + 3 */
            b[q + h + 2] = shuffle2(a[q + h], a[q + h + 2], hi2);  /* lanes h + 2, h + 6 */
        }
    }
    for (int l = 0; l < 4; ++l) {
        r[l] = shuffle2(b[l], b[l + 4], lo4);         /* lane l of rows 0 .. 7 */
        r[l + 4] = shuffle2(b[l], b[l + 4], hi4);     /* lane l + 4 */
    }
}
#endif

/* At the root s of the lanes one, from the last pass (at s_pass: its prefix sums in scr, G
 * already moved to s, dsp = (s - s_pass) p): (71) for q_0, beta, the closed-form energy, the
 * direct energy (87) and the (91) residual on (q_k)^a = q_0^a (N - k + k e^s)/N (74), the
 * status, into the row crow[c] of lane c (-1: none) of res (six arrays of B x slots reals: slot 0
 * the root, NaN in the others) and of ist (B x slots, -1 beyond slot 0); the vertices (73) into
 * vert (rows of vstride reals; k = 0 .. maxN + 1 of each written, NaN beyond the lane's N + 1). */
inline void c_finish(size_t i, realv s, realv s_pass, realv G, realv dsp, maskv one, realv Nf, realv p, realv a,
                     realv ell, int maxN, __local const real *scr, int vstride, __global const int *crow, int B,
                     int slots, __global real *res, __global int *ist, __global const int *vrow, __global real *vert) {
    realv lmax = fmax(R(0), p * s_pass);
    realv q0 = ell * expv(-lmax) / G;                        /* G unscaled = G e^lmax */
    realv r = s / a;
    realv beta = select((realv)(INFINITY), exp(fmin(r, R(700))), fabs(r) < R(700));
    realv sh = sinh(R(0.5) * s);
    realv energy = R(2) * Nf + R(8) / Nf * sh * sh;
    realv qN = q0 * exp(fmin(r, R(700)));
    maskv okq = q0 > R(0);
    maskv fin = isfinite(beta) && isfinite(qN) && (qN > R(0)) && isfinite(q0);
    maskv pos = s > R(0);
    realv ex = expv(-fabs(s));
    realv u_prev = select(Nf, Nf * ex, pos);                  /* u_0 */
    realv u1 = select((Nf - R(1)) + ex, (Nf - R(1)) * ex + R(1), pos);
    realv d2 = (u1 - u_prev) * (u1 - u_prev);
    realv inv_prev = R(1) / u_prev;
    realv e = R(0), res91 = R(0), ratio_prev = R(0);
    for (int k = 1; k <= maxN; k += 2) {
        /* u_k and u_{k+1}, their reciprocals from one division */
        realv kf = (realv)((real)k), kf1 = kf + R(1);
        realv u = select((Nf - kf) + kf * ex, (Nf - kf) * ex + kf, pos);
        realv u_next = select((Nf - kf1) + kf1 * ex, (Nf - kf1) * ex + kf1, pos);
        u = select((realv)(R(1)), u, kf <= Nf);
        u_next = select((realv)(R(1)), u_next, kf1 <= Nf);
        realv r2 = R(1) / (u * u_next);
        realv inv = u_next * r2, inv_next = u * r2;
        c_energy_term(kf, u, inv, Nf, d2, &u_prev, &inv_prev, &ratio_prev, &e, &res91);
        if (k + 1 <= maxN)
            c_energy_term(kf1, u_next, inv_next, Nf, d2, &u_prev, &inv_prev, &ratio_prev, &e, &res91);
    }
    intv st = select((intv)(ST_OK), (intv)(ST_NON_FINITE), TOI(!fin));
    st = select(st, (intv)(ST_Q0_NONPOSITIVE), TOI(!okq));
    maskv good = one && (fin && okq);
    realv nanv = (realv)(NAN);
    real outs[6 * VW];
    VSTORE(select(nanv, s, one), 0, outs);
    VSTORE(select(nanv, beta, one), 1, outs);
    VSTORE(select(nanv, q0, one), 2, outs);
    VSTORE(select(nanv, energy, one), 3, outs);
    VSTORE(select(nanv, e, good), 4, outs);
    VSTORE(select(nanv, res91, good), 5, outs);
    int sts[VW], cr[VW];
    VSTORE(select((intv)(-1), st, TOI(one)), 0, sts);
    VSTORE(VLOADI(i, crow), 0, cr);
    size_t plane = (size_t)B * (size_t)slots;
    for (int l = 0; l < VW; ++l) {
        if (cr[l] < 0) continue;
        size_t o = (size_t)cr[l] * (size_t)slots;
        for (int j = 0; j < 6; ++j) {
            __global real *dst = res + j * plane + o;
            dst[0] = outs[j * VW + l];
            for (int m = 1; m < slots; ++m)
                dst[m] = NAN;
        }
        ist[o] = sts[l];
        for (int m = 1; m < slots; ++m)
            ist[o + m] = -1;
    }

    /* the vertices (73), unit chord: prefix sums / G, NaN beyond N + 1 and where no root */
    realv ig = R(1) / G;
    realv nl = select((realv)(R(-2)), Nf, one);
    size_t row = (size_t)vstride;
    int vr[VW];                                   /* each lane's row of vert, -1: none */
    VSTORE(VLOADI(i, vrow), 0, vr);
    int any_row = 0;
    for (int l = 0; l < VW; ++l) any_row |= vr[l] >= 0;
    if (!any_row) return;                         /* no vertices wanted (reference.c_solve_cells) */
    int k = 0;
#ifdef DLAC_FP64
#ifdef STREAM_STORE
    /* whole aligned lines: a row of vstride (a multiple of 8) doubles from a 64-byte aligned vert */
    const int stream = (vstride % 8 == 0) && ((size_t)vert % 64 == 0);
#endif
    for (; k + 3 <= maxN + 1; k += 4) {           /* four vertices of every lane: one store a lane */
        realv r[8];
        for (int q = 0; q < 4; ++q)
            c_vertex(k + q, scr, dsp, ig, nl, &r[2 * q], &r[2 * q + 1]);
        transpose8(r);
        for (int l = 0; l < VW; ++l) {
            if (vr[l] < 0) continue;
            __global real *dst = vert + vr[l] * row + 2 * k;
#ifdef STREAM_STORE
            if (stream) {
                __builtin_nontemporal_store(r[l], (__global realv *)dst);
                continue;
            }
#endif
            vstore8(r[l], 0, dst);
        }
    }
#ifdef STREAM_STORE
    if (stream)
        STREAM_FENCE();
#endif
#endif
    for (; k <= maxN + 1; ++k) {
        realv vx, vy;
        c_vertex(k, scr, dsp, ig, nl, &vx, &vy);
        real xs[VW], ys[VW];
        VSTORE(vx, 0, xs);
        VSTORE(vy, 0, ys);
        for (int l = 0; l < VW; ++l) {
            if (vr[l] < 0) continue;
            vert[vr[l] * row + 2 * k] = xs[l];
            vert[vr[l] * row + 2 * k + 1] = ys[l];
        }
    }
}

/* For a > 0: the sign of (72) at s = S where it differs from that at -S (the root's bracket
 * [-S, S] is then oriented by it), else 0.  The sums of c_k u_k^p (k >= 1) and of
 * c_k (1 - u_k)^p (k < N) dominate there (by e^-36, c_span), evaluated by the model where its
 * sign is clear (SIGN_CLEAR), else by c_pass (scr is overwritten); end_unsure where even that
 * is within END_TOL of 0.  (For a < 0 the signs are those of c_0 and c_N: the host has them.) */
inline realv c_end_signs(realv S, realv th0, realv kap, realv ckap, realv skap, realv Nf, realv logN, realv p,
                         int maxN, __global const real *gl, __local real *scr, maskv *end_unsure) {
    maskv big = Nf >= (realv)(R(MODEL_MIN_N));                /* the quadrature model applies */
    realv mt[MODEL_NODES], mwc[MODEL_NODES];
    c_model_nodes(th0, kap, ckap, skap, Nf, gl, mt, mwc);
    realv sg[2];
    maskv uns = (maskv)(0);
    for (int e = 0; e < 2; ++e) {
        realv t = e ? S : -S;
        realv P, Q, P1, Q1, P2, Q2, G, G1;
        c_model_pass(t, Nf, logN, p, mt, mwc, &P, &Q, &P1, &Q1, &P2, &Q2);
        maskv exact = !(big && (fabs(P - Q) > R(SIGN_CLEAR) * (P + Q)));
        if (any(exact)) {
            realv Pe, Qe;
            c_pass(t, th0, kap, ckap, skap, Nf, logN, p, maxN, scr, &Pe, &Qe, &P1, &Q1, &P2, &Q2, &G, &G1);
            P = select(P, Pe, exact);
            Q = select(Q, Qe, exact);
            uns = uns || (exact && !(fabs(P - Q) > R(END_TOL) * (P + Q)));
        }
        sg[e] = sign(P - Q);
    }
    *end_unsure = uns;
    return select((realv)(R(0)), sg[1], sg[0] * sg[1] < R(0));
}

/* The signs of (72) at -S and S of the curves with a > 0 and S^-(c) <= 1 (the host counts
 * the sign changes): orient, the sign at s = S where they differ (one root) else 0, and
 * unsure where one is within END_TOL of 0 (the grid decides). */
__kernel void c_exist_vec(__global const real *in, __global const int *N_in, int Bp, int maxN,
                          __global const real *gl, __local real *scratch, __global real *orient_out,
                          __global int *unsure_out) {
    size_t i = get_global_id(0);
    realv th0 = VLOAD(i, in), kap = VLOAD(i, in + Bp), a = VLOAD(i, in + 2 * Bp);
    realv Nf = CONVR(VLOADI(i, N_in));
    realv p = R(1) / a, logN = log(Nf);
    realv ckap, skap = sincos(kap, &ckap);
    __local real *scr = scratch;
    realv S = fmax(R(1), fabs(a)) * (R(36) + logN);           /* c_span */
    maskv end_unsure;
    realv orient = c_end_signs(S, th0, kap, ckap, skap, Nf, logN, p, maxN, gl, scr, &end_unsure);
    VSTORE(orient, i, orient_out);
    VSTORE(TOI(end_unsure), i, unsure_out);
}

/* c_solve on the lanes with one root (c_exist_vec): the curves (theta0, kappa, a, ell) and the
 * sign of (72) at s = S (orient) in five rows of in; the outputs into row crow[c] of res (six
 * arrays of B x slots: s, beta, q_0, energy, direct energy, (91) residual) and ist (the status), the
 * vertices (73) of lane c into row vrow[c] of vert (-1: none; a padding lane).  scratch: the
 * work-group's (one work-item) prefix-sum rows, VW * 4 * (maxN + 2) reals of local memory, so
 * they stay in the executing core's cache instead of taking a region of a batch-sized buffer. */
__kernel void c_solve_vec(__global const real *in, __global const int *N_in, int Bp, int maxN, int vstride,
                          real tol, int maxiter, __global const real *gl, __local real *scratch,
                          __global const int *vrow, __global const int *crow, int B, int slots, __global real *res,
                          __global int *ist, __global real *vert) {
    size_t i = get_global_id(0);
    realv th0 = VLOAD(i, in), kap = VLOAD(i, in + Bp), a = VLOAD(i, in + 2 * Bp), ell = VLOAD(i, in + 3 * Bp);
    realv orient = VLOAD(i, in + 4 * Bp);
    realv Nf = CONVR(VLOADI(i, N_in));
    realv p = R(1) / a, logN = log(Nf);
    realv ckap, skap = sincos(kap, &ckap);
    __local real *scr = scratch;
    realv S = fmax(R(1), fabs(a)) * (R(36) + logN);           /* c_span */
    maskv one = orient != R(0);

    /* the start: the root of the quadrature model of (72) (c_model_pass) where N is large */
    maskv model = one && (Nf >= (realv)(R(MODEL_MIN_N)));
    realv mt[MODEL_NODES], mwc[MODEL_NODES];
    c_model_nodes(th0, kap, ckap, skap, Nf, gl, mt, mwc);
    /* from s = -4 a log|c_N / c_0|: the root follows the end sines' ratio (least squares on the
     * bench's curves: s / log|c_N / c_0| from 3.2 |a| to 5.8 |a| over alpha = -0.9 .. 6, the
     * roots' rms distance from this start 0.1-1.7 against 1.2-7.8 from 0; measured: 2.4 model
     * steps a lane instead of 3.4, 3.8 a vector instead of 5) */
    realv x0 = log(fabs(sin(th0 - Nf * kap)) / fabs(sin(th0)));
    realv s = clamp(R(-4) * a * x0, R(-0.5) * S, R(0.5) * S), lo = -S, hi = S, prev = (realv)(INFINITY);
    s = select(R(0), s, isfinite(s));
    maskv done = !model;
    realv niter = R(0);
    realv P, Q, P1, Q1, P2, Q2, G;
    for (int it = 0; it < maxiter && any(!done); ++it) {
        c_model_pass(s, Nf, logN, p, mt, mwc, &P, &Q, &P1, &Q1, &P2, &Q2);
        c_halley(P, Q, P1, Q1, P2, Q2, p, orient, fmax(R(MODEL_TOL), tol), R(MODEL_ACCEPT), &s, &lo, &hi, &prev, &done, &niter);
    }
    s = select(R(0), s, model && isfinite(s) && fabs(s) < S);

    /* the root of (72) itself in [-S, S] from there */
    realv s_pass, dsp;
    c_polish(&s, -S, S, orient, !one, th0, kap, ckap, skap, Nf, logN, p, maxN, tol, maxiter, scr, &s_pass, &G, &dsp);
    c_finish(i, s, s_pass, G, dsp, one, Nf, p, a, ell, maxN, scr, vstride, crow, B, slots, res, ist, vrow, vert);
}
