"""The G2 polish: the joints' curvature jumps, and the natural ends' conditions, driven to zero.

After the search (which weighs the jumps by w, explorer.spline.search) the tangents are moved
by Newton's method on the equations (docs/spline.md (140)-(146))

    F_j(phi) = L (c0_(j) - c1_(j-1)) = 0             every joint j            (140)
    F_s(phi) = (3 - u0) / 2 = 0                      a natural start          (142)
    F_e(phi) = (3 - u1) / 2 = 0                      a natural end            (143)

with u0 = (q_1 / q_0)^a of the first span and u1 = (q_(N-1) / q_N)^a of the last
(explorer.spline.spans.end_ratios).  Clamped ends are fixed tangents; with natural or clamped
ends the system is square (one equation a free tangent), with a free end it has fewer equations
than unknowns and each step is the least-norm one (144), so the tangents move as little as G2
needs and the energy stays at the search's minimum to second order.  Every span's residual
inputs at its pair and its two forward neighbours (step eps) are one batch with the line
search's trials (t = 1, 1/2, ..., 1/16): one solve_batch call an iteration.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..model.errors import DLACError
from ..model.problem import wrap_angles
from .spans import solve_coded, solve_flat

ENDS = ("free", "clamped", "natural")
STEPS = 0.5 ** np.arange(5)
STENCIL = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


def end_conditions(value) -> tuple:
    """"free" | "clamped" | "natural", or a pair (start, end) of them -> (start, end)."""
    pair = (value, value) if isinstance(value, str) else tuple(value) if isinstance(value, (list, tuple)) else None
    if pair is None or len(pair) != 2 or not all(isinstance(v, str) and v in ENDS for v in pair):
        raise DLACError(f"ends must be one of {', '.join(ENDS)} or a pair [start, end] of them, got {value!r}")
    return pair


class State:
    """F and its Jacobian (sparse, equations x points) at one set of tangents."""

    def __init__(self, spec, phi, vals, eps: float, ends: tuple):
        ex, c0, c1, u0, u1 = vals                       # each (K, 3): the stencil's columns
        K = spec.span_count
        s0, s1 = spec.span_points()
        L = float(np.mean(spec.chords()))
        self.phi, self.finite = phi, bool(np.all(np.isfinite(ex)))
        j = np.arange(spec.point_count) if spec.closed else np.arange(1, spec.point_count - 1)
        into, out = (j - 1) % K, j % K
        d = lambda T: ((T[:, 1] - T[:, 0]) / eps, (T[:, 2] - T[:, 0]) / eps)  # noqa: E731
        (c0a, c0b), (c1a, c1b) = d(c0), d(c1)
        F = [L * (c0[out, 0] - c1[into, 0])]
        rows = np.arange(len(j))
        R = [rows, rows, rows]
        C = [s0[into], j, s1[out]]
        V = [-L * c1a[into], L * (c0a[out] - c1b[into]), L * c0b[out]]
        m = len(j)
        if not spec.closed:
            if ends[0] == "natural":
                (ua, ub) = d(u0)
                F.append([(3.0 - u0[0, 0]) / 2.0])
                R += [[m], [m]]
                C += [[s0[0]], [s1[0]]]
                V += [[-ua[0] / 2.0], [-ub[0] / 2.0]]
                m += 1
            if ends[1] == "natural":
                (ua, ub) = d(u1)
                F.append([(3.0 - u1[-1, 0]) / 2.0])
                R += [[m], [m]]
                C += [[s0[-1]], [s1[-1]]]
                V += [[-ua[-1] / 2.0], [-ub[-1] / 2.0]]
                m += 1
        self.F = np.concatenate([np.asarray(f, float) for f in F])
        self.jac = sp.csr_matrix((np.concatenate([np.asarray(v, float) for v in V]),
                                  (np.concatenate([np.asarray(r) for r in R]),
                                   np.concatenate([np.asarray(c) for c in C]))), shape=(m, spec.point_count))
        self.norm = float(np.linalg.norm(self.F)) if self.finite and np.all(np.isfinite(self.F)) else math.inf
        self.energy = float(np.sum(ex[:, 0]))


def probe(spec, be, phis: np.ndarray, eps: float, ends: tuple, codes=None):
    """The States of T sets of tangents (phis (T, P)), one batch; (states, problems).  codes:
    each span's branch (explorer.spline.spans.solve_coded), None: the chosen members."""
    T, K = len(phis), spec.span_count
    s0, s1 = spec.span_points()
    t0 = phis[:, s0][:, :, None] + eps * STENCIL[None, None, :, 0]
    t1 = phis[:, s1][:, :, None] + eps * STENCIL[None, None, :, 1]
    span = np.broadcast_to(np.arange(K)[None, :, None], t0.shape).ravel()
    a, b = wrap_angles(t0.ravel()), wrap_angles(t1.ravel())
    if codes is None:
        ex, c0, c1, _, code, u0, u1 = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, span, a, b, be, ratios=True)
    else:
        ex, c0, c1, _, code, u0, u1 = solve_coded(spec.points, s0, s1, spec.N, spec.alpha, span, a, b, be,
                                                  np.asarray(codes)[span])
    vals = [v.reshape(T, K, 3) for v in (ex, c0, c1, u0, u1)]
    code = code.reshape(T, K, 3)
    states = [State(spec, phis[t], [v[t] for v in vals], eps, ends) for t in range(T)]
    for t, s in enumerate(states):
        s.codes = code[t, :, 0]
    return states, len(span)


def polish(spec, be, phi: np.ndarray, ends: tuple = ("free", "free"), *, tol: float = 1e-12,
           eps: float = 1e-7, max_iter: int = 30, max_step: float = 0.2, codes=None):
    """Tangents near phi where F = 0; returns (phi, |F| (2-norm), iterations, problems solved).

    Each step solves J dx = -F for the free tangents (least norm where J has more columns than
    rows, (144)), |dx| capped at max_step; the trial of least |F| among phi + t dx is taken,
    and the iteration stops when |F| <= tol or no trial lowers it."""
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    (st,), solved = probe(spec, be, phi[None], eps, ends, codes)
    if not math.isfinite(st.norm):
        return phi, math.inf, 0, solved
    if not np.any(free):
        return phi, st.norm, 0, solved
    fi = np.flatnonzero(free)
    for it in range(1, max_iter + 1):
        if st.norm <= tol:
            return st.phi, st.norm, it - 1, solved
        A = st.jac[:, fi]
        try:
            if A.shape[0] == A.shape[1]:
                dx = -spsolve(A.tocsc(), st.F)
            else:                       # least norm: dx = -A^T (A A^T)^(-1) F   (144)
                AAt = (A @ A.T).tocsc()
                dx = -(A.T @ spsolve(AAt + 1e-14 * sp.identity(AAt.shape[0], format="csc"), st.F))
        except (RuntimeError, ValueError):
            break
        dx = np.asarray(dx, float).ravel()
        if not np.all(np.isfinite(dx)):
            break
        size = float(np.max(np.abs(dx), initial=0.0))
        if size > max_step:
            dx *= max_step / size
        step = np.zeros_like(phi)
        step[fi] = dx
        trials, n = probe(spec, be, st.phi[None] + STEPS[:, None] * step[None], eps, ends, codes)
        solved += n
        norms = np.array([t.norm for t in trials])
        k = int(np.argmin(norms))
        if not norms[k] < st.norm:
            break
        st = trials[k]
    return st.phi, st.norm, it, solved


def check_ends(spec, ends: tuple) -> None:
    """Closed splines have no ends; clamped ends need their tangents; natural ends alpha < 0."""
    if spec.closed and ends != ("free", "free"):
        raise DLACError(f"{spec.label()}: a closed spline has no ends (ends must be free, got {ends[0]}, {ends[1]})")
    P = spec.point_count
    for k, (which, idx) in enumerate((("start", 0), ("end", P - 1))):
        fixed = idx in spec.fixed or (idx - P) in spec.fixed
        if ends[k] == "clamped" and not fixed:
            raise DLACError(f"{spec.label()}: a clamped {which} needs its tangent ({which}_tangent)")
        if ends[k] == "natural":
            if fixed:
                raise DLACError(f"{spec.label()}: a natural {which} leaves its tangent free (drop {which}_tangent)")
            if not spec.alpha < 0:
                raise DLACError(f"{spec.label()}: a natural {which} (zero curvature) needs alpha < 0 "
                                f"(an LAC with alpha >= 0 has no point of zero curvature), got alpha = {spec.alpha:g}")
