/* Vector helpers of the CPU (PoCL) kernels c_vec.cl and s_solve_vec.cl: one curve or
 * candidate per SIMD lane of realv (double8 / float16), masks, and for float64 inline
 * polynomial log/exp of the lanes (about 1 ulp; much faster in loops than the builtins under
 * PoCL); float32 takes log/exp from the builtins.  Include after dlac.h. */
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
    realv q = (realv)(2.0 / 23.0);
    q = fma(q, z, (realv)(2.0 / 21.0));
    q = fma(q, z, (realv)(2.0 / 19.0));
    q = fma(q, z, (realv)(2.0 / 17.0));
    q = fma(q, z, (realv)(2.0 / 15.0));
    q = fma(q, z, (realv)(2.0 / 13.0));
    q = fma(q, z, (realv)(2.0 / 11.0));
    q = fma(q, z, (realv)(2.0 / 9.0));
    q = fma(q, z, (realv)(2.0 / 7.0));
    q = fma(q, z, (realv)(2.0 / 5.0));
    q = fma(q, z, (realv)(2.0 / 3.0));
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
    realv p = (realv)(1.0 / 6227020800.0);
    p = fma(p, r, (realv)(1.0 / 479001600.0));
    p = fma(p, r, (realv)(1.0 / 39916800.0));
    p = fma(p, r, (realv)(1.0 / 3628800.0));
    p = fma(p, r, (realv)(1.0 / 362880.0));
    p = fma(p, r, (realv)(1.0 / 40320.0));
    p = fma(p, r, (realv)(1.0 / 5040.0));
    p = fma(p, r, (realv)(1.0 / 720.0));
    p = fma(p, r, (realv)(1.0 / 120.0));
    p = fma(p, r, (realv)(1.0 / 24.0));
    p = fma(p, r, (realv)(1.0 / 6.0));
    p = fma(p, r, (realv)0.5);
    p = fma(p, r, (realv)1.0);
    p = fma(p, r, (realv)1.0);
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
#define logv(x) log(x)
#define expv(x) exp(x)
#endif

#endif
