/* Shared helpers of the dLAC OpenCL kernels (passed with -I).
 *
 * Built with -DDLAC_FP64 for float64 (needs cl_khr_fp64), otherwise float32 with
 * -cl-single-precision-constant.  Every kernel mirrors the numpy reference of the same name
 * in kernels/reference.py term by term; see kernels/warp_*.py for the same in Warp.
 */
#ifndef DLAC_H
#define DLAC_H

#ifdef DLAC_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
#else
typedef float real;
#endif

/* Keep a*b + c as two roundings, as numpy computes it. */
#pragma OPENCL FP_CONTRACT OFF

#define R(x) ((real)(x))

/* the address space of the angle tables the helpers read: __global, or __private where a
 * kernel keeps them per work-item (s_family.cl) */
#ifndef TABSPACE
#define TABSPACE __global
#endif
#define LOGE2 R(0.693147180559945309417232121458176568)
#define P_BIG R(32)          /* reference.P_BIG: |1/a| beyond it, the sums near alpha = 1 */

/* numpy.sign: -1, 0, +1, NaN for NaN */
inline real sign_(real f) {
    return f > R(0) ? R(1) : (f < R(0) ? R(-1) : f * R(0));
}

/* numpy.logaddexp for finite arguments */
inline real logaddexp_(real x, real y) {
    if (x == y) return x + LOGE2;
    real tmp = x - y;
    return tmp > R(0) ? x + log1p(exp(-tmp)) : y + log1p(exp(tmp));
}

/* lo + (hi - lo) * numpy.linspace(0, 1, num)[m] */
inline real grid_point(real lo, real hi, int m, int num) {
    real u = m < num - 1 ? (real)m * (R(1) / (real)(num - 1)) : R(1);
    return lo + (hi - lo) * u;
}

/* Insert [a, b] into a row sorted by lo (ties keep the order found); keep the R lowest. */
inline int insert_bracket(__global real *lo, __global real *hi, int cnt, int Rmax, real a, real b) {
    int i = cnt;
    while (i > 0 && lo[i - 1] > a) {
        if (i < Rmax) { lo[i] = lo[i - 1]; hi[i] = hi[i - 1]; }
        --i;
    }
    if (i < Rmax) { lo[i] = a; hi[i] = b; }
    return min(cnt + 1, Rmax);
}

/* reference.sign_changes of tab[0:count]: S^- (zeros skipped), -1 if some |entry| < sign_tol */
inline int sign_changes(TABSPACE const real *tab, int count, real sign_tol) {
    real last = R(0);
    int sc = 0, unsure = 0;
    for (int m = 0; m < count; ++m) {
        real v = tab[m], sv = sign_(v);
        if (fabs(v) < sign_tol) unsure = 1;
        if (sv * last < R(0)) ++sc;
        if (sv != R(0)) last = sv;
    }
    return unsure ? -1 : sc;
}

/* The largest S^- of tab[0:count] over the signs of its entries within sign_tol of 0, each of
 * which may be positive or negative (docs/design_map.md (190); vec_math.h's count_sign_max on
 * one lane): bp / bm the most sign changes of the sequence so far ending on a positive / a
 * negative entry (-1: none yet).  It bounds S^- of the true signs, and so the roots. */
inline int sign_changes_max(TABSPACE const real *tab, int count, real sign_tol) {
    int bp = -1, bm = -1;
    for (int m = 0; m < count; ++m) {
        real v = tab[m];
        int wild = fabs(v) < sign_tol;
        int np_ = max(max(bp, bm + 1), 0), nm_ = max(max(bm, bp + 1), 0);
        if (wild || v > R(0)) bp = np_;
        if (wild || v < R(0)) bm = nm_;
    }
    return max(max(bp, bm), 0);
}

/* reference._derivatives: ceil(p) for p > 0, else 0 */
inline int derivatives(real p) {
    return p > R(0) ? (int)ceil(p) : 0;
}

/* reference.s_root_bound / c_root_bound from S^- (reference._one_or_rolle): S^- where it is at
 * most 1 (every p), else + ceil(p) for p > 0; -1 if unknown */
inline int root_bound(int changes, real p) {
    return changes >= 2 ? changes + derivatives(p) : changes;
}

/* reference._newton_falsi_bisect: the Newton step inside (a, b) and at most limit long (the
 * midpoint where it is inside but longer), else the false-position point, else the midpoint */
inline real newton_falsi_bisect(real x, real f, real df, real a, real b, real fa, real fb, real limit) {
    real lo = fmin(a, b), hi = fmax(a, b);
    real xt = x - f / df, xf = a - fa * (b - a) / (fb - fa);
    if (isfinite(xt) && xt > lo && xt < hi) return fabs(xt - x) <= limit ? xt : R(0.5) * (a + b);
    if (isfinite(xf) && xf > lo && xf < hi) return xf;
    return R(0.5) * (a + b);
}

/* numpy.maximum: NaN wins */
inline real max_nan(real r, real x) { return (isnan(r) || isnan(x)) ? r + x : fmax(r, x); }

/* (91) left side at one interior vertex: (u_k)^a + 1/(u_{k-1})^a */
inline real riccati_(real Qm, real Q, real Qp) {
    return Qp / Q + R(1) / (Q / Qm);
}

#endif
