"""alpha = 1 (a = 0): the discrete log spiral, the a -> 0 limit of the C- and S-shaped dLAC.

(53) reads 0 = 0 at a = 0; divided by a its limit is log u_{n+1} = log u_n, so u is constant
and q_k is geometric (the discrete log spiral, the dLAC analogue of q = e^{lambda theta}):
  C (the limit of (74)): q_k = q_0 e^{b k / N}, b = log(q_N/q_0); (72) becomes
      F(b) = sum_k e^{b k/N} sin(theta0 - k kappa) = 0, and (71) gives q_0.
  S (the limit of (78) with delta = 1/(a b)): q_k = z e^{b |k - n|}, any real b; (80) becomes
      f(b) = sum_k e^{b j_k} sin(theta_I + j_k kappa) = 0, and (79) gives z.
Energy: (87) tends to 2N as a -> 0; its a^2 term is the limit used here,
  E = 2N + 2 sum_k (log u_k)^2 = lim 2N + ((87) - 2N)/a^2   (C: 2N + 2 b^2/N, S: 2N + 2 N b^2).
As for a != 0, `energy` is the closed form (the limit of (89), 2N + 2 N b^2 with (89) - 2N =
2 (n / (delta (n + delta)) + (N - n)/(delta (N - n + delta))) ~ 2 N / delta^2 and a delta -> 1/b;
C: of 2N + (8/N) sinh^2(a b / 2)) and `energy_direct` the sum over the vertices' u_k = q_{k+1}/q_k
(the limit of (87), whose terms (u_k)^a + 1/(u_k)^a - 2 + lambda (q_0 q_N/(q_k q_{k+1}))^a are
a^2 (log u_k)^2 + a^2 (log u_0)^2 + O(a^3)).  lambda of (92) tends to 1.  The numpy code here
serves every backend: solve_s / solve_c solve one problem; a batch's rows come from
explorer.theory.logspiral_rows (every problem at once, the same arithmetic), and its Solution
objects from the roots found there (s_objects / c_objects, made only where families are asked for).
"""
from __future__ import annotations

import math

import numpy as np

from kernels.status import STATUS_NAMES

from ..model.family import Rejected, Solution
from ..model.forms import MIN_SEGMENT as ref_MIN_SEGMENT, polyline, row_sum, s_candidates
from ..model.problem import Frame, G1Problem, collapsing, representable
from .roots import newton_bisect

B_MAX = 40.0
MIN_SEGMENT = ref_MIN_SEGMENT   # a shorter segment (chord 1) is non_finite, as explorer.pipeline.sshape
GRID = 2001
TOL = 1e-15


def _grid() -> np.ndarray:
    x = np.linspace(-1.0, 1.0, GRID)
    return np.sign(x) * np.expm1(np.abs(x) * math.log1p(B_MAX))   # dense near b = 0


def _scaled(b, j, phase):
    """sum_k e^{b j_k} sin(phase_k) scaled by e^{-max(b j)} (sign kept), its b-derivative scaled
    alike, and the same sum of cosines; b: (M,), j and phase: (K,)."""
    b = np.atleast_1d(np.asarray(b, float))[:, None]
    top = np.maximum(b * j.max(), b * j.min())
    w = np.exp(b * j[None, :] - top)
    s, c = np.sin(phase)[None, :], np.cos(phase)[None, :]
    return row_sum(w * s, 1), row_sum(w * j * s, 1), row_sum(w * c, 1)      # the rows' order


def _roots(j, phase) -> list[float]:
    b = _grid()
    f, _, _ = _scaled(b, j, phase)
    out = []
    for i in np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) <= 0)[0]:
        if f[i] == 0.0 and i > 0:
            continue
        lo, hi = b[i], b[i + 1]

        def fun(x):
            fx, dfx, _ = _scaled(x, j, phase)
            return fx[0], dfx[0] - fx[0] * (j.max() if x > 0 else j.min())     # d(scaled)/db

        out.append(float(newton_bisect(fun, lo, hi, f[i], TOL, x=lo if f[i] == 0.0 else None)))
    return out


def energy(u: np.ndarray, N: int) -> float:
    """E = 2N + 2 sum (log u_k)^2, the a^2 term of (87) (module doc)."""
    return float(2 * N + 2 * row_sum(np.log(u) ** 2))


def energy_closed(b: float, N: int, shape: str) -> float:
    """The closed form of E at the root b (module doc): S 2N + 2 N b^2, C 2N + 2 b^2 / N."""
    return float(2 * N + (2 * N * b * b if shape == "S" else 2 * b * b / N))


def _solution(fr: Frame, pb: G1Problem, shape, q, phi, kappa, n=None, ratio=None, status="ok", beta=None,
              b=None):
    N = pb.N
    pts = polyline(q, phi)
    vertices = fr.to_world(pts / fr.ell)
    if not representable(q, vertices) or collapsing(vertices[None], np.ones((1, N + 1), bool))[0]:
        return Rejected("non_finite", n)               # as explorer.pipeline.solve.collapsed_rows
    u = q[1:] / q[:-1]
    lu = np.log(u)
    target = np.zeros(N - 1)
    if n is not None:
        target[n - 1] = lu[n] - lu[n - 1]            # the jump of log u at the inflection edge
    if shape == "S":
        side = np.sign(np.arange(N + 1) - n).astype(float)
        turning = np.where(np.arange(1, N + 1) <= n, -kappa, kappa) * fr.sign
    else:
        side = -np.ones(N + 1)
        turning = np.full(N, -kappa * fr.sign)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):   # inf: non_finite (families)
        return Solution(
            shape=shape, status=status, n=n, delta=None, z=float(q[n]) if n is not None else None,
            log_z=float(np.log(q[n])) if n is not None else None,     # z = q_n: a world length
            beta=beta, kappa=float(kappa), energy=energy_closed(b, N, shape), energy_direct=energy(u, N),
            lam=1.0, q=q, u=u,
            curvature=side * fr.sign * (2.0 / q) * math.tan(kappa / 2), turning=turning,
            riccati_residual=(lu[1:] - lu[:-1]) - target,
            endpoint_error=float(np.hypot(pts[-1, 0] - fr.ell, pts[-1, 1])),
            vertices=vertices,
            ratio=ratio)


def c_member(fr: Frame, pb: G1Problem, b: float):
    """The C member of the root b of (72): q_0 (71), q_k = q_0 e^{b k / N}; Solution or Rejected."""
    N = pb.N
    kappa = (fr.theta0 - fr.theta1) / N
    k = np.arange(N + 1)
    phi = fr.theta0 - k * kappa
    w = np.exp(b * k / N)
    q0 = fr.ell / float(row_sum(w * np.cos(phi)))                    # (71)
    if not q0 > 0:
        return Rejected("q0_nonpositive")
    if not np.min(q0 * w) >= MIN_SEGMENT * fr.ell:                      # as explorer.pipeline.sshape.solution
        return Rejected("non_finite")
    return _solution(fr, pb, "C", q0 * w, phi, kappa, beta=math.exp(b), b=b)


def c_objects(fr: Frame, pb: G1Problem, roots):
    """The C family of the roots of (72) (in bracket order): (solutions, rejected, root count)."""
    sols, rej = [], []
    for b in roots:
        sol = c_member(fr, pb, b)
        (rej if isinstance(sol, Rejected) else sols).append(sol)
    if not len(roots):
        rej.append(Rejected("no_root"))
    return sols, rej, len(roots)


def solve_c(fr: Frame, pb: G1Problem):
    N = pb.N
    kappa = (fr.theta0 - fr.theta1) / N
    k = np.arange(N + 1)
    return c_objects(fr, pb, _roots(k / N, fr.theta0 - k * kappa))


def s_member(fr: Frame, pb: G1Problem, nn, ka, ti, name: str, b: float):
    """The S member of candidate n (kappa, theta_I of (82)) at the root b of (80): z (79),
    q_k = z e^{b |k - n|}; Solution or Rejected."""
    k = np.arange(pb.N + 1)
    j = np.abs(k - nn).astype(float)
    phase = ti + j * ka
    w = np.exp(b * j - np.max(b * j))                                   # the largest term 1
    zz = fr.ell / float(row_sum(w * np.cos(phase)))                    # (79), times e^(max b j)
    if not (zz > 0 and math.isfinite(zz)):
        return Rejected("z_nonpositive", int(nn))
    if not np.min(zz * w) >= MIN_SEGMENT * fr.ell:                      # as explorer.pipeline.sshape.solution
        return Rejected("non_finite", int(nn))
    return _solution(fr, pb, "S", zz * w, phase, float(ka), n=int(nn), ratio=math.exp(b), status=name, b=b)


def s_objects(fr: Frame, pb: G1Problem, all_n: bool, roots_of):
    """The S family: every candidate n in 1..N-1 (82)-(85), roots_of(n, j, phase) the roots of
    (80) of a solvable one (in bracket order): (solutions, rejected)."""
    N = pb.N
    n = np.arange(1, N)
    kappa, theta_i, status = s_candidates(np.full(len(n), fr.theta0), np.full(len(n), fr.theta1),
                                          np.full(len(n), N), n)
    solvable = ("ok", "violates_83", "violates_84") if all_n else ("ok",)
    sols, rej = [], []
    k = np.arange(N + 1)
    for nn, ka, ti, st in zip(n, kappa, theta_i, status):
        name = STATUS_NAMES[int(st)]
        if name not in solvable:
            rej.append(Rejected(name, int(nn)))
            continue
        j = np.abs(k - nn).astype(float)
        roots = roots_of(int(nn), j, ti + j * ka)
        if not len(roots):
            rej.append(Rejected("no_root", int(nn)))
        for b in roots:
            sol = s_member(fr, pb, nn, ka, ti, name, b)
            (rej if isinstance(sol, Rejected) else sols).append(sol)
    return sols, rej


def solve_s(fr: Frame, pb: G1Problem, all_n: bool = False):
    return s_objects(fr, pb, all_n, lambda nn, j, phase: _roots(j, phase))
