"""Discrete Burgers flow (39)-(42) on discrete curves of constant turning angle kappa.

Vertices gamma_0..gamma_{N+1}, segments T_n = gamma_{n+1} - gamma_n (n = 0..N), q_n = |T_n|,
u_n = q_{n+1}/q_n, N_n = J T_n.  One step of time sigma moves every vertex by

    gamma_n^{m+1} = gamma_n^m - (sigma/kappa^2) {(1/u_{n-1} - cos kappa) T_n + sin kappa N_n},

so that T_n^{m+1} = H_n T_n with H_n of (40): every segment keeps its direction (the turning
angle is preserved) and q follows the linear (42).  (39) as printed starts with -gamma_n^m; it
gives T^{m+1} = -H_n T_n, i.e. this step followed by the point reflection gamma -> -gamma (a
similarity); `paper_sign=True` reproduces it.

The end vertices need u_{-1} and u_N: two ghost segments q_{-1}, q_{N+1} (directions by kappa)
set by `boundary`: "riccati" extends the curve by its own (54) (C measured at each end, with
the exponent a), "fixed" keeps the initial ghosts (that continuation at step 0, or copies of
the end segments where it does not exist), "periodic" closes the curve.

Stationarity (44): (41) leaves u invariant iff H_n does not depend on n, i.e. iff
u_{n+1} + 1/u_n = u_n + 1/u_{n-1}: dqAC of slope alpha = 2 (a = 1).  A dqAC of slope alpha is
stationary when the flow acts on (u_n)^a, i.e. on its power curve with segments q_n^a
(`power_curve`), the discrete analogue of the substitution u -> (alpha - 1) u after (15).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.errors import DLACError, InputError
from ..model.forms import polyline

TURNING_TOL = 1e-9


def turning_angles(vertices: np.ndarray) -> np.ndarray:
    """kappa_n = angle(T_{n-1}, T_n), n = 1..N (signed, (38))."""
    T = np.diff(np.asarray(vertices, float), axis=0)
    h = np.hypot(T[:, 0], T[:, 1])
    T = T / np.where(h > 0, h, 1.0)[:, None]             # unit tangents: no overflow at any scale
    cross = T[:-1, 0] * T[1:, 1] - T[:-1, 1] * T[1:, 0]
    dot = np.sum(T[:-1] * T[1:], axis=1)
    return np.arctan2(cross, dot)


def constant_turning(vertices: np.ndarray) -> float:
    """The common turning angle of a discrete curve; DLACError if it is not constant."""
    k = turning_angles(vertices)
    if len(k) == 0:
        raise InputError("a discrete curve for the flow needs at least 3 segments")
    if np.ptp(k) > TURNING_TOL * max(1.0, abs(k[0])) or k[0] == 0.0:
        raise InputError("the flow (39)-(42) needs a discrete curve of constant nonzero turning "
                         f"angle (38); the turning angles range over [{k.min():.6g}, {k.max():.6g}]")
    return float(np.mean(k))


def power_curve(vertices: np.ndarray, a: float) -> np.ndarray:
    """The curve with the same start and directions and segment lengths q_n^a."""
    V = np.asarray(vertices, float)
    T = np.diff(V, axis=0)
    q = np.hypot(T[:, 0], T[:, 1])
    with np.errstate(over="ignore", under="ignore"):
        Q = q ** a
    if not np.all(np.isfinite(Q) & (Q > 0)):
        raise DLACError(f"the power curve's segments q_n^a (a = {a:.6g}, q_n up to {np.max(q):.3g}) leave the "
                        "float64 range")
    return V[0] + polyline(Q, np.arctan2(T[:, 1], T[:, 0]))


def ghost_lengths(q: np.ndarray, boundary: str, a: float = 1.0, fixed=None) -> tuple[float, float]:
    """q_{-1} and q_{N+1} for the flow's end vertices."""
    if boundary == "periodic":
        return float(q[-1]), float(q[0])
    if boundary == "fixed":
        return fixed
    if boundary == "riccati":
        if len(q) < 3:
            raise InputError("boundary 'riccati' needs at least 3 segments")
        if a == 0.0:
            # alpha = 1: (54) to first order in a keeps log u_n - log u_(n-1) (the log spiral:
            # u constant), so its continuation extrapolates log u linearly at both ends
            lu = np.log(q[1:] / q[:-1])
            return float(q[0] * math.exp(lu[1] - 2.0 * lu[0])), float(q[-1] * math.exp(2.0 * lu[-1] - lu[-2]))
        ua = (q[1:] / q[:-1]) ** a                        # (u_n)^a
        c_left = ua[1] + 1.0 / ua[0]                      # (54) at the start
        c_right = ua[-1] + 1.0 / ua[-2]                   # (54) at the end
        inv_um1 = c_left - ua[0]                          # 1/(u_{-1})^a
        u_N = c_right - 1.0 / ua[-1]                      # (u_N)^a
        if not (inv_um1 > 0 and u_N > 0):
            raise DLACError("boundary 'riccati': the curve's own (54) continuation gives no positive "
                            "ghost segment at an end (its q^a reaches 0 there); use boundary 'fixed'")
        return float(q[0] * inv_um1 ** (1.0 / a)), float(q[-1] * u_N ** (1.0 / a))
    raise InputError(f"unknown boundary {boundary!r} (riccati, fixed, periodic)")


def initial_ghosts(q: np.ndarray, a: float) -> tuple[float, float]:
    """Ghosts for boundary 'fixed': the (54) continuation at step 0, else the end segments."""
    try:
        return ghost_lengths(q, "riccati", a)
    except DLACError:
        return float(q[0]), float(q[-1])


def step_lengths(q: np.ndarray, kappa: float, sigma: float, ghosts) -> np.ndarray:
    """(42): q^{m+1} = q + (sigma/kappa^2)(q_{n+1} - 2 cos(kappa) q_n + q_{n-1})."""
    qq = np.concatenate([[ghosts[0]], q, [ghosts[1]]])
    with np.errstate(over="ignore", invalid="ignore"):     # a huge sigma: inf or nan, H_n <= 0 (evolve)
        return q + sigma / kappa ** 2 * (qq[2:] - 2.0 * math.cos(kappa) * q + qq[:-2])


def step_u(u: np.ndarray, kappa: float, sigma: float, u_ghosts) -> np.ndarray:
    """(41): u_n^{m+1} = u_n H_{n+1} / H_n, n = 0..N-1; u_ghosts = (u_{-1}, u_N)."""
    uu = np.concatenate([[u_ghosts[0]], u, [u_ghosts[1]]])
    H = 1.0 + sigma / kappa ** 2 * (uu[1:] - 2.0 * math.cos(kappa) + 1.0 / uu[:-1])   # H_0..H_N
    return u * H[1:] / H[:-1]


def step_vertices(vertices: np.ndarray, kappa: float, sigma: float, ghosts,
                  paper_sign: bool = False) -> np.ndarray:
    """(39) with the frame evolution (40): one step of every vertex gamma_0..gamma_{N+1}."""
    V = np.asarray(vertices, float)
    T = np.diff(V, axis=0)                                            # T_0..T_N
    q = np.hypot(T[:, 0], T[:, 1])
    d_last = T[-1] / q[-1]
    c, s = math.cos(kappa), math.sin(kappa)
    T_next = ghosts[1] * np.array([c * d_last[0] - s * d_last[1], s * d_last[0] + c * d_last[1]])
    TT = np.vstack([T, T_next])                                        # T_0..T_{N+1}
    qq = np.concatenate([[ghosts[0]], q, [ghosts[1]]])                 # q_{-1}..q_{N+1}
    inv_u_prev = qq[:-1] / qq[1:]                                      # 1/u_{n-1}, n = 0..N+1
    NN = np.stack([-TT[:, 1], TT[:, 0]], axis=-1)
    move = sigma / kappa ** 2 * ((inv_u_prev - c)[:, None] * TT + s * NN)
    return -V + move if paper_sign else V - move


@dataclass
class FlowResult:
    vertices: list[np.ndarray]        # per step, (N + 2, 2)
    kappa: float
    sigma: float
    boundary: str
    residual_42: float = 0.0          # max |q^{m+1} measured on the vertices - (42)|, relative

    @property
    def u_drift(self) -> float:
        """max over steps and n of |u_n^m - u_n^0| (0 for a stationary curve, (44))."""
        u = self.u
        return float(np.max(np.abs(u - u[0])))

    @property
    def turning_error(self) -> float:
        """max |kappa_n^m - kappa|: the flow keeps the turning angle."""
        return float(max(np.max(np.abs(turning_angles(v) - self.kappa)) for v in self.vertices))

    @property
    def q(self) -> np.ndarray:
        T = np.diff(np.asarray(self.vertices), axis=1)
        return np.hypot(T[..., 0], T[..., 1])

    @property
    def u(self) -> np.ndarray:
        q = self.q
        return q[:, 1:] / q[:, :-1]


def evolve(vertices: np.ndarray, steps: int, sigma: float, boundary: str = "riccati",
           a: float = 1.0, progress=None) -> FlowResult:
    """`steps` steps of (39); the turning angle is measured (and must be constant).
    progress(m) after every step m = 1..steps."""
    V = np.asarray(vertices, float)
    kappa = constant_turning(V)
    if not (isinstance(steps, int) and steps >= 0):
        raise InputError(f"steps must be a non-negative integer, got {steps!r}")
    if not (math.isfinite(sigma) and sigma != 0.0):
        raise InputError(f"sigma must be a nonzero finite number, got {sigma!r}")
    if boundary == "periodic" and abs(math.remainder(kappa * (len(V) - 1), 2 * math.pi)) > 1e-9:
        raise InputError("boundary 'periodic' needs a closed curve: (N + 1) kappa = 2 pi k")
    q = np.hypot(*np.diff(V, axis=0).T)
    fixed = initial_ghosts(q, a) if boundary == "fixed" else None
    out = [V]
    res = 0.0
    for m in range(steps):
        q = np.hypot(*np.diff(V, axis=0).T)
        g = ghost_lengths(q, boundary, a, fixed)
        q_next = step_lengths(q, kappa, sigma, g)
        if not np.all(q_next > 0):
            raise DLACError(f"step {m + 1}: H_n <= 0 in (40) (a segment reverses): take a smaller "
                            f"sigma than {sigma:g} (sigma/kappa^2 = {sigma / kappa ** 2:.3g})")
        V = step_vertices(V, kappa, sigma, g)
        measured = np.hypot(*np.diff(V, axis=0).T)
        res = max(res, float(np.max(np.abs(measured - q_next) / q_next)))
        out.append(V)
        if progress is not None:
            progress(m + 1)
    return FlowResult(out, kappa, sigma, boundary, res)
