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
    """The kernel's prefix-sum rows, kept between calls (the largest asked for so far)."""
    have = be.__dict__.get("_c_scratch")
    if have is None or have[0] < size:
        be.__dict__["_c_scratch"] = have = (size, be._empty(size, be.real))
    return have[1]


def _gauss_legendre(be):
    """Abscissae and weights of MODEL_M-point Gauss-Legendre on [-1, 1] (c_model_nodes), on the device."""
    key = ("_c_gl", be.real)
    if key not in be.__dict__:
        x, w = np.polynomial.legendre.leggauss(MODEL_M)
        be.__dict__[key] = be._put(np.concatenate([x, w]).astype(be.real))
    return be.__dict__[key]


def _launch_vec(be, idx, N, theta0, kappa, a, ell, maxN, bound_known):
    """c_solve_vec on the curves idx (a < 0): (outputs (6, n), integer outputs (2, n), vertices
    (n, maxN + 2, 2)).  bound_known: the host has checked S^-(c) <= 1 in float64 (the kernel
    then skips its own sign test)."""
    vw = be._vector_width()
    nf = len(idx)
    Bp = -(-nf // vw) * vw
    take = idx if Bp == nf else np.concatenate([idx, np.full(Bp - nf, idx[-1])])
    whole = Bp == len(N) and np.array_equal(idx, np.arange(len(N)))
    pack = np.empty((4, Bp), be.real)
    for j, v in enumerate((theta0, kappa, a, ell)):
        pack[j] = v if whole else v[take]
    Nk = N if whole else N[take]
    row = (maxN + 2) * 2
    out, iout = be._empty(6 * Bp, be.real), be._empty(2 * Bp, np.int32)
    V, vert = be._host_out(Bp * row, be.real)            # written in place: no copy back
    be._launch("c_solve_vec", Bp // vw, [be._put(pack.ravel()), be._put(Nk), np.int32(Bp), np.int32(maxN),
                                         be._scalar(SIGN_TOL[be.real]), np.int32(bound_known),
                                         be._scalar(REFINE_TOL[be.real]), np.int32(MAXITER), _gauss_legendre(be),
                                         _scratch(be, 2 * Bp * row), out, iout, vert])
    o = be._get(out, 6 * Bp).reshape(6, Bp)[:, :nf]
    io = be._get(iout, 2 * Bp).reshape(2, Bp)[:, :nf]
    be._host_sync(vert)
    return o, io, V.reshape(Bp, maxN + 2, 2)[:nf]


def c_solve_vec(be, N, theta0, kappa, a, ell, max_roots=8):
    N = be._i(N)
    B, R = len(N), int(max_roots)
    if B == 0 or R < 1:
        return be._c_solve_ops(N, theta0, kappa, a, ell, max_roots)
    theta0, kappa, a, ell = (np.asarray(v, np.float64) for v in (theta0, kappa, a, ell))
    maxN = int(np.max(N))
    nan = np.full((B, R), np.nan, be.real)
    s, beta, q0, energy, e_dir, res91 = (nan.copy() for _ in range(6))
    status = np.full((B, R), -1, np.int32)
    count = np.zeros(B, np.int32)
    fb = [np.nonzero(a >= 0)[0]]
    parts = []                                          # (curves, their vertices) from the kernel
    idx = np.nonzero(a < 0)[0]
    for bound_known in (0, 1):
        if not len(idx):
            break
        o, io, V = _launch_vec(be, idx, N, theta0, kappa, a, ell, maxN, bound_known)
        ok = io[0] >= 0
        for arr, v in zip((s, beta, q0, energy, e_dir, res91), o):
            arr[idx[ok], 0] = v[ok]
        status[idx[ok], 0] = io[1][ok]
        count[idx[ok]] = io[0][ok]
        parts.append((idx, ok, io[0] == 1, V))
        idx = idx[~ok]                                  # root bound > 1 or unknown
        if be.real == np.float32 and bound_known == 0 and len(idx):
            # float32 signs within SIGN_TOL of 0: the float64 bound decides (c_root_bound)
            known = (ref.c_root_bound(N[idx], theta0[idx], kappa[idx], a[idx]) <= 1) & (N[idx] <= 1000)
            fb.append(idx[~known])
            idx = idx[known]
        else:
            fb.append(idx)
            break
    fb = np.sort(np.concatenate(fb))
    if len(fb):
        out_fb = be._c_solve_ops(N[fb], theta0[fb], kappa[fb], a[fb], ell[fb], R)
        count[fb] = out_fb[0]
        for arr, v in zip((s, beta, q0, energy, e_dir, res91, status), out_fb[1:8]):
            arr[fb] = v
    bi, ri = np.nonzero(np.isfinite(s))
    first = parts[0][0] if parts else None
    if first is not None and len(first) == B and len(bi) == B and np.all(count == 1):
        # every curve one root and the first launch had them all: its rows are the output
        V = parts[0][3]
        for cur, ok, have, Vp in parts[1:]:
            V[cur[ok & have]] = Vp[ok & have]
        if len(fb):
            V[fb] = np.nan
            V[fb, :out_fb[8].shape[1]] = out_fb[8]
        return (count, s, beta, q0, energy, e_dir, res91, status, V)
    vertices = np.full((len(bi), maxN + 2, 2), np.nan, be.real)
    pos = np.full((B, R), -1, np.int64)
    pos[bi, ri] = np.arange(len(bi))
    for cur, ok, have, V in parts:
        use = ok & have
        vertices[pos[cur[use], 0]] = V[use]
    if len(fb):
        fi, fr = np.nonzero(np.isfinite(out_fb[1]))
        vf = out_fb[8]
        vertices[pos[fb[fi], fr], :vf.shape[1]] = vf
    return (count, s, beta, q0, energy, e_dir, res91, status, vertices)
