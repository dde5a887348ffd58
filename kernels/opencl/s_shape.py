"""Host side of the fused S-shaped solve on OpenCL CPU drivers (kernels/opencl/cl/s_solve_vec.cl), and
of the S family solve on GPUs (kernels/opencl/cl/s_family.cl: s_family_device, end of this file).

s_solve_vec(backend, n, N, theta_i, kappa, p, ell, status, grid, max_roots) returns
reference.s_solve's outputs, VW candidates per work-item, one per SIMD lane:
- p < 0 (alpha < 1): the vector kernel s_solve_vec (one root at most), lanes sorted by
  J = max(n, N - n) so that the lanes of a vector run loops of about the same length;
- 0 < p <= 8 (alpha > 1): the vector kernel s_solve_pos_vec (one root at most where the c_j
  change sign once, for p > 0 too: see the kernel), lanes sorted by J as well.
The candidates a kernel returns with count -1 (S^-(c) > 1, unsure signs, uncertified tails, no
convergence, p > 8), those with p = 0 and those with p < -P_BIG (alpha near 1, where the sums
take the form of reference._s_log_w) are solved by the backend's scalar fused kernel
(KernelBackend._s_solve).
"""
from __future__ import annotations

import numpy as np

from .. import reference as ref
from ..host import DIP_TOL, REFINE_TOL, SIGN_TOL, T_LIMIT, s_cells_composed

MAXITER = 60


def s_solve_vec(be, n, N, theta_i, kappa, p, ell, status, grid=384, max_roots=8):
    n, N, status = be._i(n), be._i(N), be._i(status)
    C, R = len(n), int(max_roots)
    if C == 0 or R < 1:
        return be._s_solve(n, N, theta_i, kappa, p, ell, status, grid=grid, max_roots=max_roots)
    theta_i, kappa, p, ell = (np.asarray(v, be.real) for v in (theta_i, kappa, p, ell))
    vw = be._vector_width()
    nan = np.full((C, R), np.nan, be.real)
    delta, res80, z, energy, e_dir, res91 = (nan.copy() for _ in range(6))
    st_out = np.full((C, R), -1, np.int32)
    count = np.zeros(C, np.int32)
    neg = np.nonzero((p < 0) & (p >= -ref.P_BIG))[0]
    pos = np.nonzero(p > 0)[0]
    fb = [np.nonzero((p == 0) | (p < -ref.P_BIG) | np.isnan(p))[0]]      # the scalar kernel's
    for kernel, lanes, maxiter in (("s_solve_vec", neg, MAXITER), ("s_solve_pos_vec", pos, ref.REFINE_MAXITER)):
        if not len(lanes):
            continue
        J = np.maximum(n[lanes], N[lanes] - n[lanes])   # lanes sorted by J run loops of about one length
        idx = lanes[np.argsort(J, kind="stable")]
        nf = len(idx)
        Bp = -(-nf // vw) * vw
        take = idx if Bp == nf else np.concatenate([idx, np.full(Bp - nf, idx[-1])])
        pack = np.stack([theta_i[take], kappa[take], p[take], ell[take]])
        ipack = np.stack([n[take], N[take], status[take]])
        out, iout = be._empty(6 * Bp, be.real), be._empty(2 * Bp, np.int32)
        be._launch(kernel, Bp // vw, [be._put(pack.ravel()), be._put(ipack.ravel()), np.int32(Bp),
                                      be._scalar(SIGN_TOL[be.real]), be._scalar(REFINE_TOL[be.real]),
                                      np.int32(maxiter), be._scalar(T_LIMIT[be.real]), out, iout])
        o = be._get(out, 6 * Bp).reshape(6, Bp)[:, :nf]
        io = be._get(iout, 2 * Bp).reshape(2, Bp)[:, :nf]
        ok = io[0] >= 0
        every = bool(ok.all())                          # the common case: no boolean copies
        took = idx if every else idx[ok]
        for arr, v in zip((delta, res80, z, energy, e_dir, res91), o):
            arr[took, 0] = v if every else v[ok]
        st_out[took, 0] = io[1] if every else io[1][ok]
        count[took] = io[0] if every else io[0][ok]
        fb.append(idx[~ok])
    fb = np.sort(np.concatenate(fb))
    if len(fb):
        out_fb = be._s_solve(n[fb], N[fb], theta_i[fb], kappa[fb], p[fb], ell[fb], status[fb], grid=grid,
                             max_roots=R)
        count[fb] = out_fb[0]
        for arr, v in zip((delta, res80, z, energy, st_out, e_dir, res91), out_fb[1:]):
            arr[fb] = v
    return count, delta, res80, z, energy, st_out, e_dir, res91


# ---------------------------------------------------------------------------------------------
# the S family solve on GPUs (kernels/opencl/cl/s_family.cl)
# ---------------------------------------------------------------------------------------------

FAM_JMAX = 64                 # s_family.cl's private tables: problems with N <= FAM_JMAX
FAMILY_CAP = 32               # roots a problem keeps on the device (more: solved again by the composition)
FAMILY_SLICE = 1 << 18        # problems per launch (about one wave of an H100's threads)
_FAM_KINDS = ("i", "i", "r", "r", "r", "r", "i", "r", "r", "r", "r", "i")   # the roots' fields after problem


def _split(be, v):
    """float64 values as hi + lo in the backend's float type (lo = 0 in float64)."""
    v = np.asarray(v, np.float64)
    hi = be._r(v)
    return hi, be._r(v - hi.astype(np.float64))


def _family_launch(be, q, theta0, theta1, N, p, ell, origin, grid, R, solve_all, cap):
    """s_family on the problems q: the device buffers (nroots, choice, solved, scratch)."""
    P = len(q)
    real = be.real
    ins = []
    for v in (theta0, theta1):                         # hi + lo pairs (float32: s_cand's pair arithmetic)
        hi_, lo_ = _split(be, v[q])
        ins += [be._put(hi_), be._put(lo_)]
    ins += [be._put(be._i(N[q]))] + [be._put(be._r(v[q])) for v in (p, ell, origin)]
    lo, hi = be._empty(P * R, real), be._empty(P * R, real)
    nroots, choice, solved = be._empty(P, np.int32), be._empty(P, np.int32), be._empty(P, np.int32)
    kinds = [np.int32 if k == "i" else real for k in _FAM_KINDS]
    scratch = [be._empty(P * cap, k) for k in kinds]
    be._launch("s_family", P, [np.int32(P)] + ins + [
        np.int32(bool(solve_all)), be._scalar(ref.MIN_SEGMENT), be._scalar(ref.CLEAR_ULPS * ref.EPS),
        *(be.real(x) for x in _split(be, np.array([ref.ANGLE_TOL]))),
        *(be.real(x) for x in _split(be, np.array([-np.pi / 2 - ref.ANGLE_TOL]))), np.int32(grid),
        np.int32(R), be._scalar(T_LIMIT[real]), be._scalar(DIP_TOL[real]), be._scalar(SIGN_TOL[real]),
        be._scalar(REFINE_TOL[real]), np.int32(ref.REFINE_MAXITER), np.int32(cap), lo, hi, nroots, choice]
        + scratch + [solved])
    return nroots, choice, solved, scratch


def _family_slice(be, q, theta0, theta1, N, p, ell, origin, grid, R, solve_all, cap):
    """s_family + s_family_gather for the problems q: (counts, over, choice, solved, fields)."""
    P = len(q)
    kinds = [np.int32 if k == "i" else be.real for k in _FAM_KINDS]
    nroots, choice, solved, scratch = _family_launch(be, q, theta0, theta1, N, p, ell, origin, grid, R, solve_all,
                                                     cap)
    nr = be._get(nroots, P)
    over = nr > cap
    counts = np.where(over, 0, nr).astype(np.int64)
    K = int(counts.sum())
    offsets = np.where(over, -1, np.cumsum(counts) - counts)
    outs = [be._empty(K, k) for k in kinds]
    ch = be._empty(P, np.int64)
    be._launch("s_family_gather", P, [np.int32(P), np.int32(cap), nroots, be._put(offsets), choice, ch] + scratch + outs)
    fields = [be._get(h, K) for h in outs]
    return counts, over, be._get(ch, P), be._get(solved, P), fields


def s_family_device(be, theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False,
                    cap=FAMILY_CAP, slice_problems=FAMILY_SLICE) -> ref.SFamily:
    """reference.s_family_solve with the problems on the device (s_family.cl), in slices of
    slice_problems; problems with N > FAM_JMAX or more than cap roots by the composition."""
    theta0, theta1, p, ell = (np.asarray(v, np.float64) for v in (theta0, theta1, p, ell))
    N = np.asarray(N, np.int64)
    P, R = len(N), int(max_roots)
    origin = np.zeros(P) if origin is None else np.asarray(origin, np.float64)
    fused = np.nonzero(N <= FAM_JMAX)[0] if R >= 1 else np.zeros(0, np.int64)
    parts, over_all = [], []
    solved = np.zeros(P, np.int64)
    for start in range(0, len(fused), slice_problems):
        q = fused[start:start + slice_problems]
        counts, over, choice, ns, fields = _family_slice(be, q, theta0, theta1, N, p, ell, origin, grid, R,
                                                         solve_all, cap)
        parts.append((q, counts, choice, fields))
        solved[q] = ns
        over_all.append(q[over])
    rest = np.setdiff1d(np.arange(P), fused, assume_unique=True)
    fallback = np.sort(np.concatenate([rest] + over_all)).astype(np.int64)
    problem = np.concatenate([np.repeat(q, c) for q, c, _, _ in parts]) if parts else np.zeros(0, np.int64)
    kinds = [np.int32 if k == "i" else be.real for k in _FAM_KINDS]
    fields = [np.concatenate([pt[3][i] for pt in parts]) if parts else np.zeros(0, k) for i, k in enumerate(kinds)]
    choice = np.full(P, -1, np.int64)
    base = 0
    for q, counts, ch, _ in parts:                        # slice-local indices to the concatenation's
        choice[q] = np.where(ch >= 0, ch + base, -1)
        base += int(counts.sum())
    if len(fallback):
        fb = ref.s_family_compose(be.s_solve, be.s_choose, theta0[fallback], theta1[fallback], N[fallback],
                                  p[fallback], ell[fallback], origin[fallback], grid=grid, max_roots=R,
                                  solve_all=solve_all)
        K0 = len(problem)
        problem = np.concatenate([problem, fallback[fb.problem]])
        fields = [np.concatenate([f, np.asarray(v, f.dtype)]) for f, v in zip(fields, fb[2:14])]
        choice[fallback] = np.where(fb.choice >= 0, fb.choice + K0, -1)
        solved[fallback] = fb.solved
        order = np.argsort(problem, kind="stable")        # each problem's roots come from one part, in order
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        problem = problem[order]
        fields = [f[order] for f in fields]
        choice = np.where(choice >= 0, inv[np.maximum(choice, 0)], -1)
    fields[-1] = fields[-1].astype(np.int8)
    return ref.SFamily(choice, problem, *fields, solved)


def s_family_device_cells(be, theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False,
                          cap=FAMILY_CAP, slice_problems=FAMILY_SLICE) -> ref.SCells:
    """reference.s_family_cells with the problems on the device: s_family, then s_family_cells
    (kernels/opencl/cl/s_family.cl) summarises each problem's roots where they lie and only its
    P values a field come back, with the roots of the problems flagged for the host's checks
    (s_family_gather at offsets for those only; s_family_device copies back every root, twelve
    fields); problems with N > FAM_JMAX or more than cap roots by the composition
    (reference.s_cells_of)."""
    theta0, theta1, p, ell = (np.asarray(v, np.float64) for v in (theta0, theta1, p, ell))
    N = np.asarray(N, np.int64)
    P, R = len(N), int(max_roots)
    origin = np.zeros(P) if origin is None else np.asarray(origin, np.float64)
    real = be.real
    cells = [np.zeros(P, np.int64), np.full(P, np.nan), np.full(P, np.nan), np.full(P, -1, np.int64),
             np.full(P, -1, np.int64), np.zeros(P), np.zeros(P, np.int8), np.zeros(P, np.int64)]
    fused = np.nonzero(N <= FAM_JMAX)[0] if R >= 1 else np.zeros(0, np.int64)
    over_all, parts = [], []
    kinds = [np.int32 if k == "i" else real for k in _FAM_KINDS]
    for start in range(0, len(fused), slice_problems):
        q = fused[start:start + slice_problems]
        Q = len(q)
        nroots, choice, solved, scratch = _family_launch(be, q, theta0, theta1, N, p, ell, origin, grid, R,
                                                         solve_all, cap)
        # the fields s_family_cells reads: n, energy, status, q0, excess, check (_FAM_KINDS' order)
        r_n, _, _, _, _, r_energy, r_status, _, _, r_q0, r_excess, r_check = scratch
        outs = be._outs(Q, np.int32, real, real, np.int32, np.int32, real, np.int32)
        be._launch("s_family_cells", Q, [np.int32(Q), np.int32(cap), nroots, choice, r_n, r_energy, r_status,
                                         r_q0, r_excess, r_check] + outs)
        got = [be._get(h, Q) for h in outs]
        over = got[0] < 0
        for dst, v in zip(cells[:7], got):
            dst[q[~over]] = v[~over]
        cells[7][q] = be._get(solved, Q)
        over_all.append(q[over])
        flag = ~over & (got[6] != 0)
        if np.any(flag):                                  # their roots, for the host's checks
            nr = be._get(nroots, Q).astype(np.int64)
            counts = np.where(flag, nr, 0)
            offsets = np.where(flag, np.cumsum(counts) - counts, -1)
            K = int(counts.sum())
            fo = [be._empty(K, k) for k in kinds]
            ch = be._empty(Q, np.int64)
            be._launch("s_family_gather", Q, [np.int32(Q), np.int32(cap), nroots, be._put(offsets), choice, ch]
                       + scratch + fo)
            chh = be._get(ch, Q)
            pc = np.full(P, -1, np.int64)
            pc[q[flag]] = np.where(chh[flag] >= 0, chh[flag], -1)
            f = [be._get(h, K) for h in fo]
            f[-1] = f[-1].astype(np.int8)
            parts.append(ref.SFamily(pc, np.repeat(q, counts), *f, cells[7]))
    rest = np.setdiff1d(np.arange(P), fused, assume_unique=True)
    fallback = np.sort(np.concatenate([rest] + over_all)).astype(np.int64)
    if len(fallback):
        parts.append(s_cells_composed(be, fallback, cells, theta0, theta1, N, p, ell, origin, grid, R, solve_all))
    return ref.SCells(*cells, ref.s_family_join(parts, cells[7], real))
