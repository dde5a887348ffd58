"""Host side of the fused S-shaped solve on OpenCL CPU drivers (kernels/opencl/cl/s_solve_vec.cl).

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
from ..host import REFINE_TOL, SIGN_TOL, T_LIMIT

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
