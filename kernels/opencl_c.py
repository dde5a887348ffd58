"""Host side of the fused C-shaped solve on OpenCL CPU drivers (kernels/cl/c_vec.cl).

c_solve_vec(backend, N, theta0, kappa, a, ell, max_roots) returns reference.c_solve's outputs:
the curves with a < 0 (alpha < 1) go to the vector kernel c_solve_vec (VW curves per work-item,
one per SIMD lane); those it returns with count -1 (root bound > 1 or unsure) and the curves
with a >= 0 are solved by the backend's c_bracket_roots / c_refine_roots / c_evaluate.
"""
from __future__ import annotations

import numpy as np

from . import reference as ref
from .base import REFINE_TOL, SIGN_TOL

MAXITER = 60
MODEL_M = 24          # Gauss-Legendre nodes of the start model in c_vec.cl (MODEL_M there)


def _scratch(be, size):
    """The kernel's prefix-sum rows, kept between calls (one buffer per backend and size)."""
    cache = be.__dict__.setdefault("_c_scratch", {})
    if size not in cache:
        cache.clear()
        cache[size] = be._empty(size, be.real)
    return cache[size]


def _gauss_legendre(be):
    """Abscissae and weights of MODEL_M-point Gauss-Legendre on [-1, 1] (c_model_nodes), on the device."""
    key = ("_c_gl", be.real)
    if key not in be.__dict__:
        x, w = np.polynomial.legendre.leggauss(MODEL_M)
        be.__dict__[key] = be._put(np.concatenate([x, w]).astype(be.real))
    return be.__dict__[key]


def c_solve_vec(be, N, theta0, kappa, a, ell, max_roots=8):
    N = be._i(N)
    B, R = len(N), int(max_roots)
    if B == 0 or R < 1:
        return be._c_solve_ops(N, theta0, kappa, a, ell, max_roots)
    theta0, kappa, a, ell = (np.asarray(v, np.float64) for v in (theta0, kappa, a, ell))
    maxN = int(np.max(N))
    vw = 8 if be.real == np.float64 else 16
    idx = np.nonzero(a < 0)[0]
    nf = len(idx)
    nan = np.full((B, R), np.nan, be.real)
    s, beta, q0, energy, e_dir, res91 = (nan.copy() for _ in range(6))
    status = np.full((B, R), -1, np.int32)
    count = np.zeros(B, np.int32)
    fb = np.nonzero(a >= 0)[0]
    if nf:
        Bp = -(-nf // vw) * vw
        take = idx if Bp == nf else np.concatenate([idx, np.full(Bp - nf, idx[-1])])
        whole = Bp == B and nf == B
        pack = np.empty((4, Bp), be.real)
        for j, v in enumerate((theta0, kappa, a, ell)):
            pack[j] = v if whole else v[take]
        Nk = N if whole else N[take]
        row = (maxN + 2) * 2
        out, iout = be._empty(6 * Bp, be.real), be._empty(2 * Bp, np.int32)
        V, vert = be._host_out(Bp * row, be.real)            # written in place: no copy back
        be._launch("c_solve_vec", Bp // vw, [be._put(pack.ravel()), be._put(Nk), np.int32(Bp), np.int32(maxN),
                                             be._scalar(SIGN_TOL[be.real]), be._scalar(REFINE_TOL[be.real]),
                                             np.int32(MAXITER), _gauss_legendre(be), _scratch(be, 2 * Bp * row), out, iout, vert])
        o = be._get(out, 6 * Bp).reshape(6, Bp)[:, :nf]
        io = be._get(iout, 2 * Bp).reshape(2, Bp)[:, :nf]
        be._host_sync(vert)
        V = V.reshape(Bp, maxN + 2, 2)[:nf]
        for arr, v in zip((s, beta, q0, energy, e_dir, res91), o):
            arr[idx, 0] = v
        status[idx, 0] = io[1]
        count[idx] = io[0]
        grid = io[0] < 0
        if grid.any():
            fb = np.sort(np.concatenate([fb, idx[grid]]))
            for arr in (s, beta, q0, energy, e_dir, res91):
                arr[idx[grid], 0] = np.nan
            status[idx[grid], 0] = -1
    if len(fb):
        out_fb = be._c_solve_ops(N[fb], theta0[fb], kappa[fb], a[fb], ell[fb], R)
        count[fb] = out_fb[0]
        for arr, v in zip((s, beta, q0, energy, e_dir, res91, status), out_fb[1:8]):
            arr[fb] = v
    bi, ri = np.nonzero(np.isfinite(s))
    if len(fb) == 0 and len(bi) == B:                   # every curve one root, all from the kernel
        return (count, s, beta, q0, energy, e_dir, res91, status, V)
    vertices = np.full((len(bi), maxN + 2, 2), np.nan, be.real)
    pos = np.full((B, R), -1, np.int64)
    pos[bi, ri] = np.arange(len(bi))
    if nf:
        have = (io[0] == 1)
        vertices[pos[idx[have], 0]] = V[have]
    if len(fb):
        fi, fr = np.nonzero(np.isfinite(out_fb[1]))
        vf = out_fb[8]
        vertices[pos[fb[fi], fr], :vf.shape[1]] = vf
    return (count, s, beta, q0, energy, e_dir, res91, status, vertices)
