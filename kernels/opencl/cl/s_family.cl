/* S family solve for GPUs (kernels/opencl/s_shape.py s_family_device): one work-item per
 * S-shaped problem runs every n in 1..N-1 -- the candidate (82), its constraints (83)/(84), and
 * for a solvable one the fused pipeline of s_solve (tail bounds, brackets, roots, z, energies),
 * q_0 and the collapse check of each root (s_extras) -- and chooses the minimum-energy ok root,
 * as reference.s_family_solve composes s_candidates, s_solve, s_root_extras and s_choose.  The angle tables of a candidate live in the work-item's
 * private memory (on GPUs: per-thread memory, interleaved across the threads of a warp), so
 * nothing but the problems goes in and nothing but the roots comes out.  The roots of problem
 * q are kept in slots 0..cap-1 of the scratch arrays, field-major (slot * P + q: coalesced);
 * nroots[q] counts them all (more than cap: the host solves that problem again by the
 * composition); s_family_gather copies them to the compact output at the host's offsets. */
#define TABSPACE __private
#define S_HELPERS_ONLY
#include "s_shape.cl"

#define FAM_JMAX 64          /* tables of max(n, N - n) + 1 <= N entries: problems with N <= FAM_JMAX */

/* reference.s_candidates for one (theta0, theta_N, N, n): writes kappa (82) and theta_I and
 * returns the status.  float64 as the reference computes it; float32 from theta0, theta_N
 * given as pairs hi + lo of the float64 values, in pair arithmetic (Dekker), so that kappa and
 * theta_I are the reference's values rounded once to float32 and the constraints (83)/(84) are
 * decided on them as in float64 (the thresholds tol84, tol83 pairs too).  FP_CONTRACT is off
 * (dlac.h): the error terms are not fused away. */
inline int s_cand(real t0h, real t0l, real t1h, real t1l, int nc, int Nq, real tol84h, real tol84l, real tol83h,
                  real tol83l, real *kc, real *ti) {
    int denom = Nq - 2 * nc;
    int st = ST_OK;
#ifdef DLAC_FP64
    real k = denom != 0 ? (t1h - t0h) / (real)denom : R(0);
    real t = t0h - (real)nc * k;
    if (t > tol84h) st = ST_VIOLATES_84;
    if (t < tol83h) st = ST_VIOLATES_83;
#else
    real k = R(0), t = t0h, tl = t0l;
    if (denom != 0) {
        real s = t1h - t0h, bb = s - t1h;                         /* theta_N - theta0, a pair */
        real e = ((t1h - (s - bb)) + (-t0h - bb)) + (t1l - t0l);
        real dh = s + e, dl = e - (dh - s);
        real D = (real)denom, q1 = dh / D;                        /* over N - 2n */
        real q2 = (fma(-q1, D, dh) + dl) / D;
        real kh = q1 + q2, kl = q2 - (kh - q1);
        real nr = (real)nc, ph = nr * kh;                         /* n kappa */
        real pl = fma(nr, kh, -ph) + nr * kl;
        real s2 = t0h - ph, b2 = s2 - t0h;                        /* theta0 - n kappa */
        real e2 = ((t0h - (s2 - b2)) + (-ph - b2)) + (t0l - pl);
        t = s2 + e2;
        tl = e2 - (t - s2);
        k = kh;
    }
    if ((t - tol84h) + (tl - tol84l) > R(0)) st = ST_VIOLATES_84;
    if ((t - tol83h) + (tl - tol83l) < R(0)) st = ST_VIOLATES_83;
#endif
    if (k <= R(0)) st = ST_KAPPA_NONPOSITIVE;
    if (denom == 0) st = ST_N_EQUALS_N_OVER_2;
    *kc = k;
    *ti = t;
    return st;
}

/* reference.s_root_extras for one root: q_0 (78), the excess (89) - 2N, the status (an ok root
 * whose shortest segment is below min_seg: non_finite) and check (an ok root that its end
 * segments j = 0, J cannot clear of collapsing, or whose lengths are not exact in logs). */
inline int s_extras(real d, int nc, int Nq, real pq, real zi, int rs, real org, real min_seg, real clear_eps,
                    real *q0, real *excess, int *check) {
    int J = max(nc, Nq - nc);
    real lz = log(zi);
    real q = exp(lz + pq * log((real)nc + d));
    real qa = exp(lz + pq * log(d)), qb = exp(lz + pq * log((real)J + d));
    real qmin = fmin(qa, qb), qmax = fmax(qa, qb);
    int exact = isfinite(q) && isfinite(qmin) && isfinite(qmax) && q > R(0) && fabs(pq) <= P_BIG;
    if (rs == ST_OK && exact && !(qmin >= min_seg)) rs = ST_NON_FINITE;
    real bound = org + (real)(Nq + 1) * qmax;
    int clear = isfinite(bound) && qmin > R(0) && qmin > clear_eps * bound;
    *check = rs == ST_OK && !(exact && clear);
    *q0 = q;
    *excess = R(2) * ((real)nc / (d * ((real)nc + d)) + (real)(Nq - nc) / (d * ((real)(Nq - nc) + d)));
    return rs;
}

__kernel void s_family(int P, __global const real *theta0, __global const real *theta0_lo,
                       __global const real *theta1, __global const real *theta1_lo, __global const int *N,
                       __global const real *p, __global const real *ell, __global const real *origin,
                       int solve_all, real min_seg, real clear_eps, real tol84h, real tol84l,
                       real tol83h, real tol83l,
                       int grid, int Rmax, real t_limit, real dip_tol, real sign_tol, real tol, int maxiter,
                       int cap, __global real *lo, __global real *hi, __global int *nroots, __global int *choice,
                       __global int *r_n, __global int *r_slot, __global real *r_delta, __global real *r_res80,
                       __global real *r_z, __global real *r_energy, __global int *r_status,
                       __global real *r_edir, __global real *r_res91, __global real *r_q0,
                       __global real *r_excess, __global int *r_check, __global int *solved) {
    size_t q = get_global_id(0);
    int Nq = N[q], ns = 0;
    real t0h = theta0[q], t0l = theta0_lo[q], t1h = theta1[q], t1l = theta1_lo[q], pq = p[q], lq = ell[q];
    real oq = origin[q];
    real sin_t[FAM_JMAX], cos_t[FAM_JMAX];
    __global real *lo_c = lo + q * Rmax, *hi_c = hi + q * Rmax;
    int k = 0, best_k = -1;
    real best = INFINITY;
    for (int nc = 1; nc < Nq; ++nc) {
        real kc, ti;
        int st = s_cand(t0h, t0l, t1h, t1l, nc, Nq, tol84h, tol84l, tol83h, tol83l, &kc, &ti);
        if (!(st == ST_OK || (solve_all && (st == ST_VIOLATES_83 || st == ST_VIOLATES_84)))) continue;
        ++ns;
        int J = max(nc, Nq - nc) + 1;
        for (int j = 0; j < J; ++j) {                               /* s_angle_table */
            real phi = ti + (real)j * kc;
            sin_t[j] = sin(phi);
            cos_t[j] = cos(phi);
        }
        real t_lo, t_hi;
        s_tail(nc, Nq, ti, kc, pq, t_limit, &t_lo, &t_hi);
        int cnt = s_scan(nc, Nq, pq, t_lo, t_hi, sin_t, grid, Rmax, dip_tol, sign_tol, tol, maxiter, lo_c, hi_c, 1);
        for (int r = 0; r < cnt; ++r) {
            real d = s_refine(lo_c[r], hi_c[r], nc, Nq, pq, sin_t, tol, maxiter);
            if (!isfinite(d)) continue;
            real f, zi, e, e_dir = NAN, rr = NAN;
            int rs = s_eval(d, nc, Nq, pq, lq, st, sin_t, cos_t, ti, kc, 0, &f, &zi, &e);
            if (rs == 0) e_dir = s_direct(d, zi, nc, Nq, pq, &rr);
            real q0r, ex;
            int chk;
            rs = s_extras(d, nc, Nq, pq, zi, rs, oq, min_seg, clear_eps, &q0r, &ex, &chk);
            real key = isfinite(ex) ? ex : e;                       /* reference.choice_key */
            if (rs == 0 && isfinite(key) && key < best) {           /* s_choose: ties keep the first */
                best = key;
                best_k = k;
            }
            if (k < cap) {
                size_t o = (size_t)k * P + q;
                r_n[o] = nc;
                r_slot[o] = r;
                r_delta[o] = d;
                r_res80[o] = f;
                r_z[o] = zi;
                r_energy[o] = e;
                r_status[o] = rs;
                r_edir[o] = e_dir;
                r_res91[o] = rr;
                r_q0[o] = q0r;
                r_excess[o] = ex;
                r_check[o] = chk;
            }
            ++k;
        }
    }
    nroots[q] = k;
    choice[q] = best_k;
    solved[q] = ns;
}

/* The roots of problem q (nroots[q] <= cap; offset[q] < 0: skipped) to the compact output at
 * offset[q]; choice to the index there. */
__kernel void s_family_gather(int P, int cap, __global const int *nroots, __global const long *offset,
                              __global const int *choice_in, __global long *choice_out,
                              __global const int *r_n, __global const int *r_slot, __global const real *r_delta,
                              __global const real *r_res80, __global const real *r_z,
                              __global const real *r_energy, __global const int *r_status,
                              __global const real *r_edir, __global const real *r_res91,
                              __global const real *r_q0, __global const real *r_excess, __global const int *r_check,
                              __global int *o_n, __global int *o_slot, __global real *o_delta,
                              __global real *o_res80, __global real *o_z, __global real *o_energy,
                              __global int *o_status, __global real *o_edir, __global real *o_res91,
                              __global real *o_q0, __global real *o_excess, __global int *o_check) {
    size_t q = get_global_id(0);
    long off = offset[q];
    if (off < 0) return;
    int K = nroots[q];
    choice_out[q] = choice_in[q] >= 0 ? off + choice_in[q] : -1;
    for (int k = 0; k < K; ++k) {
        size_t i = (size_t)k * P + q, o = (size_t)(off + k);
        o_n[o] = r_n[i];
        o_slot[o] = r_slot[i];
        o_delta[o] = r_delta[i];
        o_res80[o] = r_res80[i];
        o_z[o] = r_z[i];
        o_energy[o] = r_energy[i];
        o_status[o] = r_status[i];
        o_edir[o] = r_edir[i];
        o_res91[o] = r_res91[i];
        o_q0[o] = r_q0[i];
        o_excess[o] = r_excess[i];
        o_check[o] = r_check[i];
    }
}

/* reference.s_family_cells on the roots s_family keeps: the summary of problem q (its ok roots
 * counted, the chosen root's energy, excess and n, the first root's status, the largest q_0 of
 * the ok roots with NaN as infinity, whether a root is flagged for the host's checks), P values
 * a field instead of every root (the design map's fetch).  A problem of more than cap roots gets
 * count -2: the host solves it again by the composition. */
__kernel void s_family_cells(int P, int cap, __global const int *nroots, __global const int *choice,
                             __global const int *r_n, __global const real *r_energy, __global const int *r_status,
                             __global const real *r_q0, __global const real *r_excess, __global const int *r_check,
                             __global int *o_count, __global real *o_energy, __global real *o_excess,
                             __global int *o_n, __global int *o_first, __global real *o_q0max,
                             __global int *o_check) {
    size_t q = get_global_id(0);
    int K = nroots[q];
    if (K > cap) {
        o_count[q] = -2;
        return;
    }
    int cnt = 0, chk = 0;
    real qm = R(0);
    for (int k = 0; k < K; ++k) {
        size_t i = (size_t)k * P + q;
        if (r_check[i]) chk = 1;
        if (r_status[i] == ST_OK) {
            ++cnt;
            real v = r_q0[i];
            v = isnan(v) ? INFINITY : v;
            qm = fmax(qm, v);
        }
    }
    int c = choice[q];
    size_t ci = (size_t)(c >= 0 ? c : 0) * P + q;
    o_count[q] = cnt;
    o_energy[q] = c >= 0 ? r_energy[ci] : NAN;
    o_excess[q] = c >= 0 ? r_excess[ci] : NAN;
    o_n[q] = c >= 0 ? r_n[ci] : -1;
    o_first[q] = K > 0 ? r_status[q] : -1;
    o_q0max[q] = qm;
    o_check[q] = chk;
}

/* reference.s_cells_of_rows: problem b's summary of the s_solve rows start[b]:start[b+1] (Rmax
 * slots each, delta NaN where a slot has no root): s_extras per root, the ok roots counted,
 * the largest q_0 of them (NaN as inf), the first root's status, check, and the minimum
 * choice_key (the excess where finite, else the energy) of the ok roots, ties to the first in
 * (n, slot) order: its candidate, slot, delta and energy. */
__kernel void s_cells_of_rows(__global const int *start, __global const int *n, __global const int *N,
                              __global const real *p, __global const real *origin, __global const real *delta,
                              __global const real *z, __global const real *energy, __global const int *status,
                              int Rmax, real min_seg, real clear_eps, __global int *count, __global int *choice_c,
                              __global int *choice_r, __global int *first_status, __global real *q0_max,
                              __global int *check, __global real *delta_c, __global real *energy_c) {
    size_t b = get_global_id(0);
    int cnt = 0, cc = -1, cr = -1, first = -1, chk = 0;
    real qmx = R(0), best = INFINITY;
    for (int c = start[b]; c < start[b + 1]; ++c) {
        for (int r = 0; r < Rmax; ++r) {
            size_t i = (size_t)c * Rmax + r;
            real d = delta[i];
            if (!isfinite(d)) continue;
            real q0, ex;
            int ck;
            int st = s_extras(d, n[c], N[c], p[c], z[i], status[i], origin[c], min_seg, clear_eps, &q0, &ex, &ck);
            chk |= ck;
            if (first < 0) first = st;
            if (st != ST_OK) continue;
            ++cnt;
            qmx = fmax(qmx, isnan(q0) ? INFINITY : q0);
            real key = isfinite(ex) ? ex : energy[i];
            if (key < best) { best = key; cc = c; cr = r; }
        }
    }
    count[b] = cnt;
    choice_c[b] = cc;
    choice_r[b] = cr;
    first_status[b] = first;
    q0_max[b] = qmx;
    check[b] = chk;
    delta_c[b] = cc >= 0 ? delta[(size_t)cc * Rmax + cr] : NAN;
    energy_c[b] = cc >= 0 ? energy[(size_t)cc * Rmax + cr] : NAN;
}
