/* The Euler-Maclaurin tail of the sums (80)/(79) of long candidates, shared by s_evaluate_vec
 * (kernels/opencl/cl/s_vec.cl: VW deltas of one candidate on SIMD lanes) and the scalar s_evaluate
 * (kernels/opencl/cl/s_shape.cl: one delta a work-item).  Include after dlac.h with EMV the type of
 * the deltas (realv or real) and EM_EXP / EM_LOG its exp and log.
 *
 * A candidate is long where max(n, N - n) >= EM_MIN, |kappa| max(n, N - n) <= EM_MAX_TURN and
 * |p| <= EM_MAX_P (em_long): the terms j < EM_HEAD are summed directly by the kernel, the rest
 * by the Euler-Maclaurin formula (em_tail): its integral by Gauss-Legendre on panels that
 * double in length (and turn the angle by at most EM_ROT), its end corrections to B_2K.  The
 * nodes do not depend on delta; the cost grows with log N instead of N.  Measured against
 * long-double direct sums on 300 random candidates (N = 300 .. 3000, 1/a from -20 to 20,
 * |kappa| up to 10 / N, delta from e^-6 to e^6; 281 of them long): (80) within 1.1e-14, (79)
 * within 1.6e-14 of the sum of the terms' sizes, against 1.5e-15 for the direct sums. */
#ifndef S_TAIL_H
#define S_TAIL_H

#ifdef DLAC_FP64
typedef double8 em8;
#else
typedef float8 em8;
#endif

#define EM_HEAD 32          /* the terms j < EM_HEAD of a long candidate directly */
#define EM_MIN 160          /* a candidate is long from max(n, N - n) >= EM_MIN */
#define EM_K 5              /* end corrections B_2 .. B_2K */
#define EM_ROT R(2.0)       /* a panel turns the angle by at most this */
#define EM_MAX_TURN R(16.0) /* long candidates turn by at most this in all (else: the direct sum) */
#define EM_MAX_P R(20.0)    /* and have |1/a| <= this (the end corrections fall like ((|p| + 2K) / 2 pi J)^2K) */

/* the 10-point Gauss-Legendre rule on [-1, 1]: the positive abscissae and their weights */
__constant real EM_GX[5] = {R(0.14887433898163122), R(0.43339539412924721), R(0.67940956829902444),
                            R(0.86506336668898454), R(0.97390652851717174)};
__constant real EM_GW[5] = {R(0.29552422471475281), R(0.26926671930999652), R(0.21908636251598201),
                            R(0.14945134915058039), R(0.066671344308688138)};

/* ((x + delta) / rho)^p (of every lane) */
inline EMV em_weight(real x, EMV d, real p, EMV log_rho) {
    return EM_EXP(p * (EM_LOG(x + d) - log_rho));
}

/* wt times the integral over [A, B] of w(x) (sin, cos)(theta + x kappa) into F, G: Gauss-Legendre
 * on panels [a, min(2a, a + EM_ROT / |kappa|, B)] (the singularity of w at x = -delta lies a
 * panel's length or more from its left end); the nodes' angles from the panel's middle one,
 * turned by the sines of the five offsets (one vector sincos) */
inline void em_integral(real A, real B, real wt, real th, real kc, EMV d, real p, EMV log_rho, EMV *F,
                        EMV *G) {
    real span = EM_ROT / fmax(fabs(kc), R(1e-30));
    em8 gx = (em8)(R(0));
    for (int q = 0; q < 5; ++q)
        gx[q] = EM_GX[q];
    for (real a = A; a < B;) {
        real b = fmin(fmin(R(2) * a, a + span), B);
        real h = R(0.5) * (b - a), mid = R(0.5) * (a + b);
        real cm, sm = sincos(th + mid * kc, &cm);
        em8 cu, su = sincos(gx * (h * kc), &cu);
        real sus[8], cus[8];
        vstore8(su, 0, sus);
        vstore8(cu, 0, cus);
        for (int q = 0; q < 5; ++q) {
            real hw = wt * h * EM_GW[q];
            for (int side = -1; side <= 1; side += 2) {
                real x = mid + (real)side * h * EM_GX[q];
                real sn = sm * cus[q] + (real)side * cm * sus[q];
                real c = cm * cus[q] - (real)side * sm * sus[q];
                EMV w = em_weight(x, d, p, log_rho) * hw;
                *F += w * sn;
                *G += w * c;
            }
        }
        a = b;
    }
}

/* The end terms of the Euler-Maclaurin formula at x: fw f(x) + corr D(x), f(x) = w(x) e^(i phi),
 * phi = theta + x kappa, D = sum_k B_2k / (2k)! f^(2k-1)(x) = e^(i phi) sum_i g_i c_i with
 * g_i = p (p - 1) .. (p - i + 1) (x + delta)^-i w(x) and c_i = cr_i + i ci_i (em_coefficients),
 * into F (the imaginary part) and G (the real part) */
inline void em_end(real x, real fw, real corr, real th, real kc, EMV d, real p, EMV log_rho, const real *cr,
                   const real *ci, EMV *F, EMV *G) {
    EMV g = em_weight(x, d, p, log_rho), f0 = g, it = R(1) / (x + d);
    EMV Cr = g * cr[0], Ci = g * ci[0];
    for (int i = 1; i < 2 * EM_K; ++i) {
        g *= (p - (real)(i - 1)) * it;
        Cr += g * cr[i];
        Ci += g * ci[i];
    }
    real c, sn = sincos(th + x * kc, &c);
    *F += fw * f0 * sn + corr * (sn * Cr + c * Ci);
    *G += fw * f0 * c + corr * (c * Cr - sn * Ci);
}

/* c_i = sum_k B_2k / (2k)! C(2k - 1, i) (i kappa)^(2k - 1 - i), i = 0 .. 2K - 1 (Leibniz's rule
 * for f^(2k-1) = (w e^(i kappa x))^(2k-1)), as cr_i + i ci_i */
inline void em_coefficients(real kc, real *cr, real *ci) {
    const real bk[EM_K] = {R(1.0) / R(12.0), R(-1.0) / R(720.0), R(1.0) / R(30240.0), R(-1.0) / R(1209600.0),
                           R(1.0) / R(47900160.0)};
    for (int i = 0; i < 2 * EM_K; ++i)
        cr[i] = ci[i] = R(0);
    real kp[2 * EM_K];                                       /* kappa^m */
    kp[0] = R(1);
    for (int m = 1; m < 2 * EM_K; ++m)
        kp[m] = kp[m - 1] * kc;
    for (int k = 0; k < EM_K; ++k) {
        int r = 2 * k + 1;
        real binom = R(1);                                   /* C(r, i) */
        for (int i = 0; i <= r; ++i) {
            int m = r - i;
            real km = kp[m] * bk[k] * binom;                  /* i^m: 1, i, -1, -i */
            if (m % 4 == 0) cr[i] += km;
            else if (m % 4 == 1) ci[i] += km;
            else if (m % 4 == 2) cr[i] -= km;
            else ci[i] -= km;
            binom = binom * (real)(r - i) / (real)(i + 1);
        }
    }
}

/* The terms j >= EM_HEAD of the sums, each weighted 2 where j <= both and 1 up to last (last >=
 * EM_HEAD): sum_J^last + sum_J^both (the second where both >= J), each by Euler-Maclaurin,
 * sum_A^B f = int_A^B f + (f(A) + f(B)) / 2 + D(B) - D(A) */
inline void em_tail(int both, int last, real th, real kc, EMV d, real p, EMV log_rho, EMV *F, EMV *G) {
    real cr[2 * EM_K], ci[2 * EM_K];
    em_coefficients(kc, cr, ci);
    real J = (real)EM_HEAD, Bo = (real)both, La = (real)last;
    if (both >= EM_HEAD) {
        em_integral(J, Bo, R(2), th, kc, d, p, log_rho, F, G);
        em_integral(Bo, La, R(1), th, kc, d, p, log_rho, F, G);
        em_end(J, R(1), R(-2), th, kc, d, p, log_rho, cr, ci, F, G);
        em_end(Bo, R(0.5), R(1), th, kc, d, p, log_rho, cr, ci, F, G);
    } else {
        em_integral(J, La, R(1), th, kc, d, p, log_rho, F, G);
        em_end(J, R(0.5), R(-1), th, kc, d, p, log_rho, cr, ci, F, G);
    }
    em_end(La, R(0.5), R(1), th, kc, d, p, log_rho, cr, ci, F, G);
}

/* whether a candidate is long: its tail by em_tail */
inline int em_long(int last, real kc, real p) {
    return last >= EM_MIN && fabs(kc) * (real)last <= EM_MAX_TURN && fabs(p) <= EM_MAX_P;
}

#endif
