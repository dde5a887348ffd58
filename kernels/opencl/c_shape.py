"""Host side of the fused C-shaped solve on OpenCL CPU drivers (kernels/opencl/cl/c_vec.cl).

c_solve_vec(backend, N, theta0, kappa, a, ell, max_roots) returns reference.c_solve's outputs
from the vector kernel c_solve_vec, VW curves per work-item, one per SIMD lane, for every
a != 0 whose sines change sign at most once (then (72) has at most one root, for alpha > 1
too: see the head of c_vec.cl):
- the sign count S^-(c) in float64 on the host (sign_count: a few sines a curve);
- the root count: a < 0 from the signs of c_0 and c_N, a > 0 from the signs of (72) at -S
  and S (the kernel c_exist_vec);
- c_solve_vec on the curves with a root, their vertices written at their output rows.
The curves with more sign changes or an untrusted sine (SIGN_TOL), N > 1000 (_max_n), a sign
at -S or S too close to 0, a = 0 or |1/a| > P_BIG (alpha near 1, where log b_k takes the form of
reference._c_log_w) are solved by the backend's c_bracket_roots / c_refine_roots / c_evaluate.
"""
from __future__ import annotations

import numpy as np

from .. import reference as ref
from ..host import REFINE_TOL, sign_count

MAXITER = 60
VEC_MAX_N = 1000      # larger N go to the scalar ops
MODEL_M = 24          # Gauss-Legendre nodes of the start model in c_vec.cl (MODEL_M there)


def _scratch(be, maxN):
    """The kernels' prefix-sum rows: local memory of the work-group (one work-item, VW curves),
    VW * 4 * (maxN + 2) reals, reused by each core from one work-group to the next."""
    return be.cl.LocalMemory(be._vector_width() * 4 * (maxN + 2) * np.dtype(be.real).itemsize)


def _max_n(be):
    """The largest N of the vector kernels: 1000, or less where the device's local memory
    cannot hold the prefix-sum rows (_scratch)."""
    per = be._vector_width() * 4 * np.dtype(be.real).itemsize
    return int(min(VEC_MAX_N, be.device.local_mem_size // per - 2))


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
    pack = np.empty((len(rows), Bp), be.real)
    for j, v in enumerate(rows):
        pack[j] = v[take]
    return pack, Bp, take


def _exist_vec(be, idx, N, theta0, kappa, a):
    """c_exist_vec on the curves idx (a > 0, S^-(c) <= 1): the signs of (72) at s = S where
    they differ from those at -S, else 0 (n,), and whether a sign is too close to 0 (n,)."""
    pack, Bp, take = _pack(be, idx, (theta0, kappa, a))
    maxN = int(N[idx].max())
    orient, unsure = be._empty(Bp, be.real), be._empty(Bp, np.int32)
    be._launch("c_exist_vec", Bp // be._vector_width(),
               [be._put(pack.ravel()), be._put(N[take]), np.int32(Bp), np.int32(maxN), _gauss_legendre(be),
                _scratch(be, maxN), orient, unsure])
    n = len(idx)
    return be._get(orient, Bp)[:n], be._get(unsure, Bp)[:n] != 0


def _solve_vec(be, idx, orient, vrow, vert, vstride, res, resbuf, stbuf, N, theta0, kappa, a, ell):
    """c_solve_vec on the curves idx, each with one root (c_exist_vec's orient): their rows of
    the outputs res (6, B, R: s, beta, q_0, energy, direct energy, (91) residual; the root in
    slot 0, NaN in the others) and of the statuses (B, R; -1 beyond slot 0) in place, the
    vertices k = 0 .. max N[idx] + 1 at rows vrow of the buffer vert (rows of vstride reals).
    Returns that max N."""
    pack, Bp, take = _pack(be, idx, (theta0, kappa, a, ell, orient))
    vw, n = be._vector_width(), len(idx)
    Nt = N[take]
    maxN = int(Nt.max())
    rows, crow = np.full((2, Bp), -1, np.int32)
    rows[:n], crow[:n] = vrow, idx
    be._launch("c_solve_vec", Bp // vw,
               [be._put(pack), be._put(Nt), np.int32(Bp), np.int32(maxN), np.int32(vstride),
                be._scalar(REFINE_TOL[be.real]), np.int32(MAXITER), _gauss_legendre(be),
                _scratch(be, maxN), be._put(rows), be._put(crow), np.int32(res.shape[1]), np.int32(res.shape[2]),
                resbuf, stbuf, vert])
    return maxN


def _similar_first(a, c0, cN):
    """An order of the curves that puts alike ones side by side, so that the lanes of a vector
    take alike numbers of Halley steps (a vector steps until its last lane is done): by a, then
    by the ratio of the end sines that the start follows (c_solve_vec).  Measured on the
    bench's curves: 2.6 model passes a vector instead of 3.5 (alpha < 1), 3.1 (alpha > 1)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        x0 = np.tanh(np.log(np.abs(cN / c0)))          # a NaN (0 / 0) sorts as -1: any key is right
    return np.argsort(8.0 * a + np.fmax(x0, -1.0))


def c_solve_vec(be, N, theta0, kappa, a, ell, max_roots=8, vertices=True):
    """reference.c_solve on CPU drivers; vertices=False (c_solve_cells): no vertices (73),
    their output (0, max N + 2, 2)."""
    N = be._i(N)
    B, R = len(N), int(max_roots)
    if B == 0 or R < 1:
        return be._c_solve_ops(N, theta0, kappa, a, ell, max_roots)
    theta0, kappa, a, ell = (np.asarray(v, np.float64) for v in (theta0, kappa, a, ell))
    maxN = int(np.max(N))
    # the outputs, written in place by c_solve_vec on its curves' rows, here on the others'
    res, resbuf = be._host_out(6 * B * R, be.real)
    status, stbuf = be._host_out(B * R, np.int32)
    res, status = res.reshape(6, B, R), status.reshape(B, R)
    outs = s, beta, q0, energy, e_dir, res91 = tuple(res)
    count = np.zeros(B, np.int32)
    changes, unsure, c0, cN = sign_count(N, theta0, kappa)
    # the kernels' curves; a non-finite theta0, kappa or a (a non-finite sum) as the scalar ops do
    vec = ~unsure & (changes <= 1) & (np.abs(a) * ref.P_BIG >= 1.0) & np.isfinite(theta0 + kappa + a)
    if maxN > _max_n(be):
        vec &= N <= _max_n(be)
    # the root count: (72) has one root iff its signs at -S and S differ (c_vec.cl), those of
    # c_N and c_0 for a < 0 (their terms dominate there by e^-36)
    neg = a < 0
    orient = np.where(vec & neg & (c0 * cN < 0), np.sign(c0), 0.0)
    pos = np.nonzero(vec & ~neg)[0]
    if len(pos):
        o, end_unsure = _exist_vec(be, pos, N, theta0, kappa, a)
        orient[pos] = o
        vec[pos[end_unsure]] = False
        orient[~vec] = 0.0
    one = np.nonzero(orient)[0]                         # the kernel's curves with one root
    count[one] = 1
    every = len(one) == B
    if not every:                                       # no root, or solved below by the ops
        other = np.nonzero(orient == 0)[0]
        res[:, other] = np.nan
        status[other] = -1
    fb = np.nonzero(~vec)[0]
    if len(fb):
        out_fb = be._c_solve_ops(N[fb], theta0[fb], kappa[fb], a[fb], ell[fb], R, vertices=vertices)
        count[fb] = out_fb[0]
        for arr, v in zip(outs + (status,), out_fb[1:8]):
            arr[fb] = v
    if not vertices:
        if len(one):
            lanes = _similar_first(a, c0, cN) if every else one[_similar_first(a[one], c0[one], cN[one])]
            _, vert = be._host_out(1, be.real)
            _solve_vec(be, lanes, orient, np.full(len(lanes), -1, np.int32), vert, 0, res, resbuf, stbuf, N,
                       theta0, kappa, a, ell)
        be._host_sync(resbuf, stbuf)
        return (count, s, beta, q0, energy, e_dir, res91, status, np.zeros((0, maxN + 2, 2), be.real))
    # the vertex rows: the roots by curve, then root (the output's order), written in place
    first = np.cumsum(count) - count
    total = int(first[-1] + count[-1])
    # rows padded to whole 64-byte lines: the kernel streams its vertices past the caches
    # (c_finish); V is the view of the first maxN + 2 vertices of each row
    line = 64 // np.dtype(be.real).itemsize
    row = -(-(maxN + 2) * 2 // line) * line
    V, vert = be._host_out(max(total, 1) * row, be.real)
    V = V.reshape(-1, row // 2, 2)[:, :maxN + 2]
    if len(one):
        lanes = _similar_first(a, c0, cN) if every else one[_similar_first(a[one], c0[one], cN[one])]
        wrote = _solve_vec(be, lanes, orient, first[lanes], vert, row, res, resbuf, stbuf, N, theta0, kappa, a,
                           ell)
    be._host_sync(vert, resbuf, stbuf)
    V = V[:total]
    if len(one) and wrote < maxN:                       # the kernel wrote up to its own max N + 1
        V[first[one], wrote + 2:] = np.nan
    if len(fb):
        fi, fr = np.nonzero(np.isfinite(out_fb[1]))
        V[first[fb[fi]] + fr] = np.nan
        V[first[fb[fi]] + fr, :out_fb[8].shape[1]] = out_fb[8]
    fin = np.isfinite(s)
    if np.count_nonzero(fin) != total:
        # a counted root without a value: the output has rows for the finite ones only
        V = V[(first[:, None] + np.arange(R))[fin & (np.arange(R) < count[:, None])]]
    return (count, s, beta, q0, energy, e_dir, res91, status, V)
