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

/* x = 2^e m, m in [1, 2), and p 2^n (n integral): on AVX-512 one instruction each (getexp,
 * getmant, scalef: exact; measured -4 % on s_evaluate_vec and c_solve_vec), else (or with
 * -DDLAC_PORTABLE_SPLIT) from the bits (x positive and normal, p 2^n normal); the same values */
#if defined(__AVX512F__) && defined(__has_builtin) && !defined(DLAC_PORTABLE_SPLIT)
#if __has_builtin(__builtin_ia32_getexppd512_mask) && __has_builtin(__builtin_ia32_getmantpd512_mask) \
    && __has_builtin(__builtin_ia32_scalefpd512_mask)
#define AVX512_SPLIT 1
#endif
#endif
#ifdef AVX512_SPLIT
typedef double v8df_ __attribute__((__vector_size__(64)));
#define AS_V8DF(x) __builtin_astype((x), v8df_)
#define AS_REALV(x) __builtin_astype((x), realv)
inline void split_exponent(realv x, realv *e, realv *m) {
    *e = AS_REALV(__builtin_ia32_getexppd512_mask(AS_V8DF(x), AS_V8DF(x), (unsigned char)0xFF, 4));
    *m = AS_REALV(__builtin_ia32_getmantpd512_mask(AS_V8DF(x), 0, AS_V8DF(x), (unsigned char)0xFF, 4));
}
inline realv scale_exponent(realv p, realv n) {
    return AS_REALV(__builtin_ia32_scalefpd512_mask(AS_V8DF(p), AS_V8DF(n), AS_V8DF(p), (unsigned char)0xFF, 4));
}
#else
inline void split_exponent(realv x, realv *e, realv *m) {
    long8 ix = as_long8(x);
    *m = as_double8((ix & 0x000FFFFFFFFFFFFFL) | 0x3FF0000000000000L);
    /* (double)(exponent) without a library call */
    *e = as_double8(((ix >> 52) - 1023) + as_long8((realv)MAGIC)) - MAGIC;
}
inline realv scale_exponent(realv p, realv n) {
    long8 ni = as_long8(n + MAGIC) - as_long8((realv)MAGIC);
    return p * as_double8((ni + 1023) << 52);
}
#endif

/* log of positive numbers: x = 2^e m, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh f (AVX-512:
 * subnormals, 0, inf and NaN as the builtin; else normal numbers only) */
inline realv logv(realv x) {
    realv ed, m;
    split_exponent(x, &ed, &m);
    maskv big = m > SQRT2;
    m = select(m, m * 0.5, big);
    ed = select(ed, ed + 1.0, big);
    realv f = (m - 1.0) / (m + 1.0);
    realv z = f * f;
    /* q(z) = (2 atanh f - 2 f) / (f z) by its degree-6 interpolant at the Chebyshev nodes of
     * z in [0, ((sqrt2 - 1) / (sqrt2 + 1))^2] (log's relative error from it below 5e-18),
     * Estrin's scheme */
    realv z2 = z * z, z4 = z2 * z2;
    realv q01 = fma(z, (realv)(0.39999999999899505), (realv)(0.666666666666667));
    realv q23 = fma(z, (realv)(0.2222221113479508), (realv)(0.28571428625975487));
    realv q45 = fma(z, (realv)(0.15331721600556042), (realv)(0.18182889125261723));
    realv q = fma(z4, fma(z2, (realv)(0.14616449685043406), q45), fma(z2, q23, q01));
    realv r = fma(f * z, q, ed * LN2_LO);
    return fma(ed, (realv)LN2_HI, 2.0 * f + r);
}

/* exp of x <= 0 (arguments below -708 give 2^-1021 e^r, i.e. about 0) */
inline realv expv(realv x) {
    x = fmax(x, (realv)(-708.0));
    realv t = x * LOG2E + MAGIC;                                   /* round to nearest, n in the low bits */
    realv n = t - MAGIC;
    realv r = fma(-n, (realv)LN2_HI, x);
    r = fma(-n, (realv)LN2_LO, r);
    /* e^r = 1 + r + r^2 Q(r), Q by its degree-9 interpolant at the Chebyshev nodes of
     * |r| <= ln2 / 2 (relative error from it below 2e-17), Estrin's scheme */
    realv r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;
    realv a0 = fma(r, (realv)(0.16666666666666669), (realv)(0.5000000000000001));
    realv a1 = fma(r, (realv)(0.008333333333330065), (realv)(0.041666666666624164));
    realv a2 = fma(r, (realv)(0.00019841269863040545), (realv)(0.0013888888917196719));
    realv a3 = fma(r, (realv)(2.7557268480310024e-06), (realv)(2.4801521322368692e-05));
    realv a4 = fma(r, (realv)(2.5100375832561234e-08), (realv)(2.7620075879983367e-07));
    realv Q = fma(r8, a4, fma(r4, fma(r2, a3, a2), fma(r2, a1, a0)));
    realv p = 1.0 + fma(r2, Q, r);
    return scale_exponent(p, n);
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

/* x = 2^e m, m in [1, 2), and p 2^n as for float64 above (x positive and normal, p 2^n normal) */
#if defined(__AVX512F__) && defined(__has_builtin) && !defined(DLAC_PORTABLE_SPLIT)
#if __has_builtin(__builtin_ia32_getexpps512_mask) && __has_builtin(__builtin_ia32_getmantps512_mask) \
    && __has_builtin(__builtin_ia32_scalefps512_mask)
#define AVX512_SPLIT 1
#endif
#endif
#ifdef AVX512_SPLIT
typedef float v16sf_ __attribute__((__vector_size__(64)));
#define AS_V16SF(x) __builtin_astype((x), v16sf_)
#define AS_REALV(x) __builtin_astype((x), realv)
inline void split_exponent(realv x, realv *e, realv *m) {
    *e = AS_REALV(__builtin_ia32_getexpps512_mask(AS_V16SF(x), AS_V16SF(x), (unsigned short)0xFFFF, 4));
    *m = AS_REALV(__builtin_ia32_getmantps512_mask(AS_V16SF(x), 0, AS_V16SF(x), (unsigned short)0xFFFF, 4));
}
inline realv scale_exponent(realv p, realv n) {
    return AS_REALV(__builtin_ia32_scalefps512_mask(AS_V16SF(p), AS_V16SF(n), AS_V16SF(p), (unsigned short)0xFFFF, 4));
}
#else
inline void split_exponent(realv x, realv *e, realv *m) {
    int16 ix = as_int16(x);
    *m = as_float16((ix & 0x007FFFFF) | 0x3F800000);
    *e = convert_float16((ix >> 23) - 127);
}
inline realv scale_exponent(realv p, realv n) {
    int16 ni = as_int16(n + MAGIC_F) - as_int16((realv)MAGIC_F);
    return p * as_float16((ni + 127) << 23);
}
#endif

/* log of positive normal floats: x = 2^e m, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh f,
 * q(z) = (2 atanh f - 2 f) / (f z) by its degree-2 interpolant at the Chebyshev nodes of z in
 * [0, ((sqrt2 - 1) / (sqrt2 + 1))^2] (log's relative error from it below 3e-9); NaN, inf and
 * x <= 0 as the builtin */
inline realv logv(realv x) {
    realv ed, m;
    split_exponent(x, &ed, &m);
    maskv big = m > SQRT2F;
    m = select(m, m * 0.5f, big);
    ed = select(ed, ed + 1.0f, big);
    realv f = (m - 1.0f) / (m + 1.0f);
    realv z = f * f;
    realv q = fma(z, fma(z, (realv)(0.29579949378967285f), (realv)(0.3998878002166748f)), (realv)(0.6666668653488159f));
    realv r = fma(f * z, q, ed * LN2_LO_F);
    realv y = fma(ed, (realv)LN2_HI_F, 2.0f * f + r);
    maskv special = !(x > 0.0f) || isinf(x) || x < FLT_MIN;
    if (any(special))                              /* the builtin only where a lane needs it */
        y = select(y, log(x), special);
    return y;
}

/* exp over the float range (below -87.3: about 0; above 88.7: inf; NaN kept): e^r = 1 + r +
 * r^2 Q(r), Q by its degree-4 interpolant at the Chebyshev nodes of |r| <= ln2 / 2 (relative
 * error from it below 1e-8) */
inline realv expv(realv x) {
    realv xc = clamp(x, (realv)(-87.0f), (realv)(88.0f));
    realv t = xc * 1.44269504f + MAGIC_F;
    realv n = t - MAGIC_F;
    realv r = fma(-n, (realv)LN2_HI_F, xc);
    r = fma(-n, (realv)LN2_LO_F, r);
    realv r2 = r * r, r4 = r2 * r2;
    realv a0 = fma(r, (realv)(0.16666577756404877f), (realv)(0.5f));
    realv a1 = fma(r, (realv)(0.008363173343241215f), (realv)(0.041666556149721146f));
    realv Q = fma(r4, (realv)(0.0013926175888627768f), fma(r2, a1, a0));
    realv p = 1.0f + fma(r2, Q, r);
    realv y = scale_exponent(p, n);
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

/* One coefficient more in the largest S^- over the signs of the untrusted coefficients
 * (docs/design_map.md (190)): an entry with |x| below tol may take either sign, the others
 * their own; *bp / *bm: the most sign changes of the sequence so far ending on a positive /
 * a negative entry (-1: none yet), on the lanes act.  max(*bp, *bm, 0) bounds S^- of the
 * true signs, and so the roots (s_root_bound), where a sine's sign is not trusted. */
inline void count_sign_max(realv x, maskv act, real tol, realv *bp, realv *bm) {
    maskv wild = fabs(x) < tol;
    maskv pos = act && (wild || x > R(0)), neg = act && (wild || x < R(0));
    realv np_ = fmax(fmax(*bp, *bm + R(1)), R(0)), nm_ = fmax(fmax(*bm, *bp + R(1)), R(0));
    *bp = select(*bp, np_, pos);
    *bm = select(*bm, nm_, neg);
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
