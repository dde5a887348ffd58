"""Host side of the fused C-shaped solve on OpenCL CPU drivers (kernels/cl/c_vec.cl).

c_solve_vec(backend, N, theta0, kappa, a, ell, max_roots) returns reference.c_solve's outputs,
VW curves per work-item, one per SIMD lane:
- a < 0 (alpha < 1): the vector kernel c_solve_vec (one root at most; float32 lanes whose
  sines are too close to 0 are retried with the float64 root bound);
- a > 0 (alpha > 1): the roots from c_cascade_vec (the derivative cascade, up to
  max_roots <= 8), polished, evaluated and with their vertices from c_eval_vec, one lane a
  root, ordered by curve and root as the output is.
The curves a kernel returns with count -1 (root bound > max_roots or unsure, N > 1000) and
those with a = 0 are solved by the backend's c_bracket_roots / c_refine_roots / c_evaluate.
"""
from __future__ import annotations

import numpy as np

from . import reference as ref
from .base import REFINE_TOL, SIGN_TOL

MAXITER = 60
CASCADE_RMAX = 8      # RMAX of c_cascade_vec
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


def _pack(be, idx, rows, n_all):
    """rows (each indexable by idx) packed into (len(rows), Bp) for VW lanes a work-item, the
    last entry repeated as padding; (pack, Bp, take)."""
    vw = be._vector_width()
    nf = len(idx)
    Bp = -(-nf // vw) * vw
    take = idx if Bp == nf else np.concatenate([idx, np.full(Bp - nf, idx[-1])])
    whole = Bp == n_all and np.array_equal(idx, np.arange(n_all))
    pack = np.empty((len(rows), Bp), be.real)
    for j, v in enumerate(rows):
        pack[j] = v if whole else v[take]
    return pack, Bp, take


def _cascade_vec(be, idx, N, theta0, kappa, a, maxN, R, bound_known=0):
    """c_cascade_vec on the curves idx (a > 0): roots s (n, R) to polish, their brackets'
    lower and upper ends and the sign of (72) at the upper one (each (n, R)), and counts (n,),
    -1 where the kernel can't take the curve.  bound_known: the host has checked S^-(c) <= 1
    and the root bound <= R in float64."""
    pack, Bp, take = _pack(be, idx, (theta0, kappa, a), len(N))
    sout, cout = be._empty(4 * R * Bp, be.real), be._empty(Bp, np.int32)
    be._launch("c_cascade_vec", Bp // be._vector_width(),
               [be._put(pack.ravel()), be._put(N[take]), np.int32(Bp), np.int32(maxN), np.int32(R),
                be._scalar(SIGN_TOL[be.real]), np.int32(bound_known), be._scalar(REFINE_TOL[be.real]),
                np.int32(ref.REFINE_MAXITER), _gauss_legendre(be), sout, cout])
    nf = len(idx)
    roots = be._get(sout, 4 * R * Bp).reshape(4, R, Bp)[:, :, :nf].transpose(0, 2, 1)
    return roots, be._get(cout, Bp)[:nf]


def _eval_vec(be, cur, roots, N, theta0, kappa, a, ell, maxN):
    """c_eval_vec on the roots of the curves cur (one lane a root; roots: their starts, lower
    and upper bracket ends and the signs at the upper ends, as _cascade_vec gives them): the
    outputs (6, n), statuses (n,), vertices (n, maxN + 2, 2)."""
    rows = (theta0[cur], kappa[cur], a[cur], ell[cur]) + tuple(roots)
    pack, Bp, take = _pack(be, np.arange(len(cur)), rows, len(cur))
    Nk = N[cur][take] if Bp > len(cur) else N[cur]
    row = (maxN + 2) * 2
    out, iout = be._empty(6 * Bp, be.real), be._empty(Bp, np.int32)
    V, vert = be._host_out(Bp * row, be.real)
    be._launch("c_eval_vec", Bp // be._vector_width(),
               [be._put(pack.ravel()), be._put(Nk), np.int32(Bp), np.int32(maxN), be._scalar(REFINE_TOL[be.real]),
                np.int32(MAXITER), _scratch(be, 2 * Bp * row), out, iout, vert])
    n = len(cur)
    o = be._get(out, 6 * Bp).reshape(6, Bp)[:, :n]
    st = be._get(iout, Bp)[:n]
    be._host_sync(vert)
    return o, st, V.reshape(Bp, maxN + 2, 2)[:n]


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
    cascade = R <= CASCADE_RMAX
    pos = np.nonzero(a > 0)[0] if cascade else np.zeros(0, np.int64)
    fb = [np.nonzero((a == 0) | ((a > 0) & (not cascade)))[0]]
    parts = []                                          # (curves, root slots, vertex rows, their rows)
    idx = np.nonzero(a < 0)[0]
    for bound_known in (0, 1):
        if not len(idx):
            break
        o, io, V = _launch_vec(be, idx, N, theta0, kappa, a, ell, maxN, bound_known)
        ok = io[0] >= 0
        every = len(idx) == B and bool(ok.all())        # every curve, in order: no fancy indexing
        took = slice(None) if every else idx[ok]
        for arr, v in zip(outs, o):
            arr[took, 0] = v if every else v[ok]
        status[took, 0] = io[1] if every else io[1][ok]
        count[took] = io[0] if every else io[0][ok]
        use = np.nonzero(ok & (io[0] == 1))[0]
        parts.append((idx[use], np.zeros(len(use), np.int64), V, use, len(idx) == B))
        idx = idx[~ok]                                  # root bound > 1 or unknown
        if be.real == np.float32 and bound_known == 0 and len(idx):
            # float32 signs within SIGN_TOL of 0: the float64 bound decides (c_root_bound)
            known = (ref.c_root_bound(N[idx], theta0[idx], kappa[idx], a[idx]) <= 1) & (N[idx] <= 1000)
            fb.append(idx[~known])
            idx = idx[known]
        else:
            fb.append(idx)
            break
    if len(pos):
        pos = pos[np.argsort(np.ceil(1.0 / a[pos]), kind="stable")]      # lanes of one depth run alike
        found = []                                      # (curves, root slots, starts and brackets)
        for bound_known in (0, 1):
            roots, cnt = _cascade_vec(be, pos, N, theta0, kappa, a, maxN, R, bound_known)
            ok = cnt >= 0
            count[pos[ok]] = cnt[ok]
            ci, ri = np.nonzero(np.isfinite(roots[0]) & ok[:, None])
            found.append((pos[ci], ri, roots[:, ci, ri]))
            pos = pos[~ok]
            if be.real == np.float32 and bound_known == 0 and len(pos):
                # float32 signs within SIGN_TOL of 0: the float64 bound decides (c_root_bound)
                bound = ref.c_root_bound(N[pos], theta0[pos], kappa[pos], a[pos])
                known = ref.cascade_applies(bound, ref._derivatives(1.0 / a[pos]), R) & (N[pos] <= 1000)
                fb.append(pos[~known])
                pos = pos[known]
                if not len(pos):
                    break
            else:
                fb.append(pos)
                break
        cur, ri = np.concatenate([f[0] for f in found]), np.concatenate([f[1] for f in found])
        order = np.lexsort((ri, cur))                   # by curve and root: the order of the output
        cur, ri = cur[order], ri[order]
        if len(cur):                                    # every root in one launch
            o, st, V = _eval_vec(be, cur, np.concatenate([f[2] for f in found], axis=1)[:, order], N, theta0,
                                 kappa, a, ell, maxN)
            for arr, v in zip(outs, o):
                arr[cur, ri] = v
            status[cur, ri] = st
            parts.append((cur, ri, V, np.arange(len(cur)), False))
    fb = np.sort(np.concatenate(fb))
    if len(fb):
        out_fb = be._c_solve_ops(N[fb], theta0[fb], kappa[fb], a[fb], ell[fb], R)
        count[fb] = out_fb[0]
        for arr, v in zip(outs + (status,), out_fb[1:8]):
            arr[fb] = v
    if parts and parts[0][4] and np.all(count == 1) and np.isfinite(s[:, 0]).all():
        # every curve one root and the first launch had them all: its rows are the output
        V = parts[0][2]
        for cur, slot, Vp, rows, _ in parts[1:]:
            V[cur] = Vp[rows]
        if len(fb):
            V[fb] = np.nan
            V[fb, :out_fb[8].shape[1]] = out_fb[8]
        return (count, s, beta, q0, energy, e_dir, res91, status, V)
    bi, ri = np.nonzero(np.isfinite(s))
    if (len(parts) == 1 and not len(fb) and np.array_equal(parts[0][0], bi) and np.array_equal(parts[0][1], ri)
            and np.array_equal(parts[0][3], np.arange(len(bi)))):
        # one launch had every root, in the output's order (by curve, then root): its rows
        return (count, s, beta, q0, energy, e_dir, res91, status, parts[0][2][:len(bi)])
    vertices = np.full((len(bi), maxN + 2, 2), np.nan, be.real)
    at = np.full((B, R), -1, np.int64)
    at[bi, ri] = np.arange(len(bi))
    for cur, slot, Vp, rows, _ in parts:
        vertices[at[cur, slot]] = Vp[rows]
    if len(fb):
        fi, fr = np.nonzero(np.isfinite(out_fb[1]))
        vf = out_fb[8]
        vertices[at[fb[fi], fr], :vf.shape[1]] = vf
    return (count, s, beta, q0, energy, e_dir, res91, status, vertices)
