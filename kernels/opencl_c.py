"""Host side of the fused C-shaped solve on OpenCL CPU drivers (kernels/cl/c_vec.cl).

c_solve_vec(backend, N, theta0, kappa, a, ell, max_roots) returns reference.c_solve's outputs
from the vector kernel c_solve_vec, VW curves per work-item, one per SIMD lane, for every
a != 0 whose sines change sign at most once (then (72) has at most one root, for alpha > 1
too: see the head of c_vec.cl); float32 lanes whose sines are too close to 0 are retried with
the float64 sign count.  The curves the kernel returns with count -1 (more sign changes, an
unsure sign, N > 1000) and those with a = 0 are solved by the backend's c_bracket_roots /
c_refine_roots / c_evaluate.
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


def _pack(be, idx, rows):
    """rows (each indexable by idx) packed into (len(rows), Bp) for VW lanes a work-item, the
    last entry repeated as padding: (pack, Bp, take)."""
    vw = be._vector_width()
    nf = len(idx)
    Bp = -(-nf // vw) * vw
    take = idx if Bp == nf else np.concatenate([idx, np.full(Bp - nf, idx[-1])])
    whole = Bp == len(rows[0]) and np.array_equal(idx, np.arange(Bp))
    pack = np.empty((len(rows), Bp), be.real)
    for j, v in enumerate(rows):
        pack[j] = v if whole else v[take]
    return pack, Bp, take


def _exist_vec(be, idx, N, theta0, kappa, a, maxN, bound_known):
    """c_exist_vec on the curves idx: root counts (n,) (-1: the grid decides) and the signs of
    (72) at s = S (n,).  bound_known: the host has checked S^-(c) <= 1 in float64 (the kernel
    then skips its own sign test)."""
    pack, Bp, take = _pack(be, idx, (theta0, kappa, a))
    count, orient = be._empty(Bp, np.int32), be._empty(Bp, be.real)
    be._launch("c_exist_vec", Bp // be._vector_width(),
               [be._put(pack.ravel()), be._put(N[take]), np.int32(Bp), np.int32(maxN), be._scalar(SIGN_TOL[be.real]),
                np.int32(bound_known), _gauss_legendre(be), _scratch(be, Bp * 4 * (maxN + 2)), count, orient])
    n = len(idx)
    return be._get(count, Bp)[:n], be._get(orient, Bp)[:n]


def _solve_vec(be, idx, orient, vrow, vert, N, theta0, kappa, a, ell, maxN):
    """c_solve_vec on the curves idx, each with one root (c_exist_vec's orient): outputs
    (6, n) and statuses (n,); the vertices go to rows vrow of the buffer vert."""
    pack, Bp, take = _pack(be, np.arange(len(idx)), (theta0[idx], kappa[idx], a[idx], ell[idx], orient))
    n = len(idx)
    rows = np.full(Bp, -1, np.int32)
    rows[:n] = vrow
    out, iout = be._empty(6 * Bp, be.real), be._empty(Bp, np.int32)
    be._launch("c_solve_vec", Bp // be._vector_width(),
               [be._put(pack.ravel()), be._put(N[idx][take]), np.int32(Bp), np.int32(maxN),
                be._scalar(REFINE_TOL[be.real]), np.int32(MAXITER), _gauss_legendre(be),
                _scratch(be, Bp * 4 * (maxN + 2)), be._put(rows), out, iout, vert])
    return be._get(out, 6 * Bp).reshape(6, Bp)[:, :n], be._get(iout, Bp)[:n]


def c_solve_vec(be, N, theta0, kappa, a, ell, max_roots=8):
    N = be._i(N)
    B, R = len(N), int(max_roots)
    if B == 0 or R < 1:
        return be._c_solve_ops(N, theta0, kappa, a, ell, max_roots)
    theta0, kappa, a, ell = (np.asarray(v, np.float64) for v in (theta0, kappa, a, ell))
    maxN = int(np.max(N))
    nan = np.full((B, R), np.nan, be.real)
    s, beta, q0, energy, e_dir, res91 = (nan.copy() for _ in range(6))
    outs = (s, beta, q0, energy, e_dir, res91)
    status = np.full((B, R), -1, np.int32)
    count = np.zeros(B, np.int32)
    orient = np.zeros(B, be.real)
    fb = [np.nonzero(a == 0)[0]]
    idx = np.nonzero(a != 0)[0]
    for bound_known in (0, 1):                          # the root counts
        if not len(idx):
            break
        c, o = _exist_vec(be, idx, N, theta0, kappa, a, maxN, bound_known)
        ok = c >= 0
        count[idx[ok]] = c[ok]
        orient[idx[ok]] = o[ok]
        idx = idx[~ok]                                  # more sign changes, or unsure
        if be.real == np.float32 and bound_known == 0 and len(idx):
            # float32 signs within SIGN_TOL of 0: the float64 sign count decides (c_root_bound)
            known = (ref.c_sign_changes(N[idx], theta0[idx], kappa[idx]) <= 1) & (N[idx] <= 1000)
            fb.append(idx[~known])
            idx = idx[known]
        else:
            fb.append(idx)
            break
    fb = np.sort(np.concatenate(fb))
    if len(fb):
        out_fb = be._c_solve_ops(N[fb], theta0[fb], kappa[fb], a[fb], ell[fb], R)
        count[fb] = out_fb[0]
        for arr, v in zip(outs + (status,), out_fb[1:8]):
            arr[fb] = v
    # the vertex rows: the roots by curve, then root (the output's order), written in place
    first = np.cumsum(count) - count
    total = int(first[-1] + count[-1])
    row = (maxN + 2) * 2
    V, vert = be._host_out(max(total, 1) * row, be.real)
    V = V.reshape(-1, maxN + 2, 2)
    one = np.nonzero(orient != 0)[0]                    # the kernel's curves with one root
    if len(one):
        o, st = _solve_vec(be, one, orient[one], first[one], vert, N, theta0, kappa, a, ell, maxN)
        for arr, v in zip(outs, o):
            arr[one, 0] = v
        status[one, 0] = st
    be._host_sync(vert)
    V = V[:total]
    if len(fb):
        fi, fr = np.nonzero(np.isfinite(out_fb[1]))
        V[first[fb[fi]] + fr] = np.nan
        V[first[fb[fi]] + fr, :out_fb[8].shape[1]] = out_fb[8]
    return (count, s, beta, q0, energy, e_dir, res91, status, V)
