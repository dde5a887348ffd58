/* Vector helpers of the CPU (PoCL) kernels s_vec.cl, c_vec.cl and s_solve_vec.cl: one curve
 * or candidate per SIMD lane of realv (double8 / float16), masks, and for float64 inline
 * polynomial log/exp of the lanes (about 1 ulp, Estrin's scheme; much faster in loops than
 * the builtins under PoCL), float32 likewise (a few ulp); below them the pieces the vector
 * solves share (count_sign, add_moments).  Include
 * after dlac.h. */
#ifndef VEC_MATH_H
#define VEC_MATH_H

#ifdef DLAC_FP64
typedef double8 realv;
typedef long8 maskv;
typedef int8 intv;
#define VW 8
#define VLOAD vload8
#define VSTORE vstore8
#define VLOADI vload8
#define CONVR convert_double8
#define LN2_HI 6.93147180369123816490e-01
#define LN2_LO 1.90821492927058770002e-10
#define LOG2E 1.44269504088896338700e+00
#define SQRT2 1.41421356237309514547
#define NOISE 1e-9
#define MAGIC 6755399441055744.0       /* 1.5 * 2^52: t + MAGIC rounds t to an integer in the low bits */
#define TOI(m) convert_int8(m)

/* log of positive normal numbers: x = 2^e m, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh f */
inline realv logv(realv x) {
    long8 ix = as_long8(x);
    long8 e = (ix >> 52) - 1023;
    realv m = as_double8((ix & 0x000FFFFFFFFFFFFFL) | 0x3FF0000000000000L);
    maskv big = m > SQRT2;
    m = select(m, m * 0.5, big);
    e = e - big;
    realv f = (m - 1.0) / (m + 1.0);
    realv z = f * f;
    /* q = sum_i z^i 2/(2i+3), i = 0..10, by Estrin's scheme (a short dependency chain) */
    realv z2 = z * z, z4 = z2 * z2, z8 = z4 * z4;
    realv q01 = fma(z, (realv)(2.0 / 5.0), (realv)(2.0 / 3.0));
    realv q23 = fma(z, (realv)(2.0 / 9.0), (realv)(2.0 / 7.0));
    realv q45 = fma(z, (realv)(2.0 / 13.0), (realv)(2.0 / 11.0));
    realv q67 = fma(z, (realv)(2.0 / 17.0), (realv)(2.0 / 15.0));
    realv q89 = fma(z, (realv)(2.0 / 21.0), (realv)(2.0 / 19.0));
    realv q03 = fma(z2, q23, q01), q47 = fma(z2, q67, q45), q810 = fma(z2, (realv)(2.0 / 23.0), q89);
    realv q = fma(z8, q810, fma(z4, q47, q03));
    realv ed = as_double8(e + as_long8((realv)MAGIC)) - MAGIC;     /* (double)e without a library call */
    realv r = fma(f * z, q, ed * LN2_LO);
    return fma(ed, (realv)LN2_HI, 2.0 * f + r);
}

/* exp of x <= 0 (arguments below -708 give 2^-1021 e^r, i.e. about 0): Taylor of degree 13 */
inline realv expv(realv x) {
    x = fmax(x, (realv)(-708.0));
    realv t = x * LOG2E + MAGIC;                                   /* round to nearest, n in the low bits */
    realv n = t - MAGIC;
    realv r = fma(-n, (realv)LN2_HI, x);
    r = fma(-n, (realv)LN2_LO, r);
    /* sum_i r^i / i!, i = 0..13, by Estrin's scheme */
    realv r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;
    realv a0 = r + 1.0;
    realv a1 = fma(r, (realv)(1.0 / 6.0), (realv)0.5);
    realv a2 = fma(r, (realv)(1.0 / 120.0), (realv)(1.0 / 24.0));
    realv a3 = fma(r, (realv)(1.0 / 5040.0), (realv)(1.0 / 720.0));
    realv a4 = fma(r, (realv)(1.0 / 362880.0), (realv)(1.0 / 40320.0));
    realv a5 = fma(r, (realv)(1.0 / 39916800.0), (realv)(1.0 / 3628800.0));
    realv a6 = fma(r, (realv)(1.0 / 6227020800.0), (realv)(1.0 / 479001600.0));
    realv b0 = fma(r2, a1, a0), b1 = fma(r2, a3, a2), b2 = fma(r2, a5, a4);
    realv p = fma(r8, fma(r4, a6, b2), fma(r4, b1, b0));
    long8 ni = as_long8(t) - as_long8((realv)MAGIC);
    return p * as_double8((ni + 1023) << 52);
}
#else
typedef float16 realv;
typedef int16 maskv;
typedef int16 intv;
#define VW 16
#define VLOAD vload16
#define VSTORE vstore16
#define VLOADI vload16
#define CONVR convert_float16
#define NOISE 1e-4f
#define TOI(m) (m)
#define SQRT2F 1.41421356f
#define LN2_HI_F 0.693145751953125f
#define LN2_LO_F 1.42860676533018e-06f
#define MAGIC_F 12582912.0f             /* 1.5 * 2^23: t + MAGIC_F rounds t to an integer in the low bits */

/* log of positive normal floats: x = 2^e m, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh f,
 * the series to f^9 (|f| <= 0.172: truncation below 2e-9 relative); NaN, inf and x <= 0 as
 * the builtin */
inline realv logv(realv x) {
    int16 ix = as_int16(x);
    int16 e = (ix >> 23) - 127;
    realv m = as_float16((ix & 0x007FFFFF) | 0x3F800000);
    maskv big = m > SQRT2F;
    m = select(m, m * 0.5f, big);
    e = e - big;                                   /* big is -1 where m was halved */
    realv f = (m - 1.0f) / (m + 1.0f);
    realv z = f * f;
    realv z2 = z * z;                              /* Estrin's scheme */
    realv q = fma(z2, fma(z, (realv)(2.0f / 9.0f), (realv)(2.0f / 7.0f)), fma(z, (realv)(2.0f / 5.0f), (realv)(2.0f / 3.0f)));
    realv ed = convert_float16(e);
    realv r = fma(f * z, q, ed * LN2_LO_F);
    realv y = fma(ed, (realv)LN2_HI_F, 2.0f * f + r);
    maskv special = !(x > 0.0f) || isinf(x) || x < FLT_MIN;
    return select(y, log(x), special);
}

/* exp over the float range (below -87.3: about 0; above 88.7: inf; NaN kept): Taylor of
 * degree 7 on |r| <= ln2/2 */
inline realv expv(realv x) {
    realv xc = clamp(x, (realv)(-87.0f), (realv)(88.0f));
    realv t = xc * 1.44269504f + MAGIC_F;
    realv n = t - MAGIC_F;
    realv r = fma(-n, (realv)LN2_HI_F, xc);
    r = fma(-n, (realv)LN2_LO_F, r);
    realv r2 = r * r, r4 = r2 * r2;               /* Estrin's scheme */
    realv a0 = r + 1.0f;
    realv a1 = fma(r, (realv)(1.0f / 6.0f), (realv)0.5f);
    realv a2 = fma(r, (realv)(1.0f / 120.0f), (realv)(1.0f / 24.0f));
    realv a3 = fma(r, (realv)(1.0f / 5040.0f), (realv)(1.0f / 720.0f));
    realv p = fma(r4, fma(r2, a3, a2), fma(r2, a1, a0));
    int16 ni = as_int16(t) - as_int16((realv)MAGIC_F);
    realv y = p * as_float16((ni + 127) << 23);
    y = select(y, (realv)(0.0f), x < -87.3f);
    y = select(y, (realv)(INFINITY), x > 88.7f);
    return select(y, x, isnan(x));
}
#endif

/* ---- shared by the vector kernels (both float types) ---------------------------------- */

/* One coefficient more in S^- (c_root_bound, s_root_bound) on the lanes act: sign changes
 * against the last nonzero sign (zeros skipped); |x| below tol makes the lane unsure. */
inline void count_sign(realv x, maskv act, real tol, realv *changes, realv *unsure, realv *last) {
    realv sv = sign(x);
    *changes += select((realv)(R(0)), (realv)(R(1)), act && (sv * *last < R(0)));
    *unsure = select(*unsure, (realv)(R(1)), act && (fabs(x) < tol));
    *last = select(*last, sv, act && (sv != R(0)));
}

/* One term w c into the sums over the positive (P) and the negative (Q) c and their moments
 * P1 = sum w c sigma, P2 = sum w c sigma^2 (the Halley iteration on log P - log Q). */
inline void add_moments(realv w, realv c, realv sig, realv *P, realv *Q, realv *P1, realv *Q1, realv *P2,
                        realv *Q2) {
    realv wp = w * fmax(c, R(0)), wm = w * fmax(-c, R(0));
    *P += wp;
    *Q += wm;
    *P1 += wp * sig;
    *Q1 += wm * sig;
    *P2 += wp * sig * sig;
    *Q2 += wm * sig * sig;
}

#endif
