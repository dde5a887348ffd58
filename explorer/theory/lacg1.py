"""G1 Hermite interpolation by smooth LAC: C-shaped for every alpha, S-shaped (ref. [11]).

Paper frame of explorer.model.problem.Frame: start 0, end l > 0 on the x axis, theta0 > 0.

C-shaped (the smooth Sec. 7.1): the tangent turns clockwise from theta0 to theta1, by
Theta = theta0 - theta1, and (10) integrated gives q(t)^a linear in t = psi/Theta, the analogue
of (74): q = q0 r(t), r = (1 + expm1(a b) t)^(1/a), b = log(q_end/q_0) (r = e^{bt} at a = 0).
In the log-radius rho = log r in [0, b] (t = g(a, rho)/g(a, b), g(a, x) = expm1(a x)/a)
    gamma_end = q0 Theta int_0^b e^{(a+1) rho} e^{i(theta0 - Theta t(rho))} d rho / g(a, b),
whose imaginary part, the analogue of (72), is solved for b; (71) then gives q0.

S-shaped (76)/(77): two branches |q| = z psi^(1/a), psi the turning measured from the
inflection direction theta_I, with psi_L = theta0 - theta_I and psi_R = theta1 - theta_I:
    gamma_end = z e^{i theta_I} (I(psi_L) + I(psi_R)),  I(P) = int_0^P psi^(1/a) e^{i psi} d psi,
the analogue of (79)/(80), solved for theta_I.  It needs 1/a > -1 (alpha < 0 or alpha > 1): for
0 <= alpha < 1 the length int |q| d psi diverges at the inflection.

Quadrature: I(P) by Gauss-Jacobi with the weight x^(1/a) (exact for the singularity, spectral
for e^{iPx}); the C integral by composite Gauss-Legendre in rho (entire integrand).  Both
reach ~1e-15 relative (tests).  Roots: sign changes on a grid, then Newton safeguarded by
bisection to machine precision.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.special import roots_jacobi, roots_legendre

from ..model.curve import Curve, Samples
from ..model.errors import DLACError, InputError
from ..model.forms import p_of
from ..model.problem import Frame, G1Problem
from .roots import newton_bisect

GL_ORDER = 16
GJ_ORDER = 48
B_SCAN = 40.0
GRID = 241
NEWTON_TOL = 1e-15


def g(a: float, x):
    """expm1(a x)/a, continuous at a = 0 (= x)."""
    x = np.asarray(x, float)
    return x if a == 0.0 else np.expm1(a * x) / a


# ------------------------------------------------------------------------------------------
# C-shaped
# ------------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=8)
def gauss_legendre(order: int):
    return roots_legendre(order)


def _c_panels(a: float, b: float) -> int:
    return int(math.ceil(abs(b) * max(1.0, abs(a) + 1.0))) + 1


def _c_nodes(a: float, lo, hi, panels: int):
    """Composite Gauss-Legendre nodes/weights on [lo_j, hi_j] (rows), `panels` panels each."""
    x, w = gauss_legendre(GL_ORDER)
    lo, hi = np.atleast_1d(np.asarray(lo, float)), np.atleast_1d(np.asarray(hi, float))
    edges = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, panels + 1)[None, :]
    half = 0.5 * np.diff(edges, axis=1)                                # (M, P)
    mid = 0.5 * (edges[:, 1:] + edges[:, :-1])
    nodes = (mid[:, :, None] + half[:, :, None] * x[None, None, :]).reshape(len(lo), -1)
    weights = (half[:, :, None] * w[None, None, :]).reshape(len(lo), -1)
    return nodes, weights


def c_integral(b: float, a: float, theta0: float, Theta: float, rho_end=None, deriv=False):
    """int_0^{t(rho_end)} r(t) e^{i(theta0 - Theta t)} dt (rho_end = b: the whole curve), and
    optionally its derivative in b for rho_end = b.  Complex, shape of rho_end."""
    rho_end = np.atleast_1d(b if rho_end is None else rho_end).astype(float)
    nodes, weights = _c_nodes(a, np.zeros_like(rho_end), rho_end, _c_panels(a, b))
    gb = float(g(a, b)) if b != 0.0 else 0.0
    if b == 0.0:                                   # circle: r = 1, t = rho/b undefined
        raise DLACError("internal: c_integral at b = 0, use the circle limit")
    t = g(a, nodes) / gb
    f = np.exp((a + 1.0) * nodes) / gb * np.exp(1j * (theta0 - Theta * t))
    val = np.sum(weights * f, axis=-1)
    if not deriv:
        return val
    # d r/db = r t e^{a (b - rho)}; the range of t is fixed ([0, 1]), so differentiate inside
    dval = np.sum(weights * f * t * np.exp(a * (b - nodes)), axis=-1)
    return val, dval


def _c_integral_any(b, a, theta0, Theta):
    """Whole-curve integral and its b-derivative, b = 0 included (the circle, r = 1)."""
    if abs(b) < 1e-8:
        # r = 1 + b t + O(b^2): int e^{i phi}, int t e^{i phi}, phi = theta0 - Theta t
        x, w = gauss_legendre(GL_ORDER * 2)
        t, w = 0.5 * (x + 1.0), 0.5 * w
        e = np.exp(1j * (theta0 - Theta * t))
        return np.sum(w * (1.0 + b * t) * e), np.sum(w * t * e)
    v, d = c_integral(b, a, theta0, Theta, deriv=True)
    return complex(v[0]), complex(d[0])


def c_residual(b, a, theta0, Theta):
    """The smooth (72): Im of the integral, scaled by e^{-max(0, b)} (sign kept), and d/db."""
    v, d = _c_integral_any(b, a, theta0, Theta)
    m = max(0.0, b)
    sc = math.exp(-m)
    return v.imag * sc, (d.imag - (1.0 if b > 0 else 0.0) * v.imag) * sc


# ------------------------------------------------------------------------------------------
# S-shaped
# ------------------------------------------------------------------------------------------

@functools.lru_cache(maxsize=64)
def gauss_jacobi(p: float):
    """Nodes x and weights w on [0, 1] for the weight x^p (p > -1)."""
    x, w = roots_jacobi(GJ_ORDER, 0.0, p)
    return 0.5 * (x + 1.0), w * 0.5 ** (p + 1.0)


def s_branch(P, p: float, orient: int = 1):
    """I(P) = int_0^P psi^p e^{i orient psi} d psi for P >= 0 (vectorised)."""
    P = np.atleast_1d(np.asarray(P, float))
    x, w = gauss_jacobi(p)
    return P ** (p + 1.0) * np.sum(w[None, :] * np.exp(1j * orient * P[:, None] * x[None, :]), axis=-1)


def s_turns(theta_i, theta0, theta1, orient: int = 1):
    """psi_L, psi_R: the turning of the two branches (orient = +1: clockwise first, Sec. 7.2)."""
    return orient * (theta0 - theta_i), orient * (theta1 - theta_i)


def s_residual(theta_i, p, theta0, theta1, orient: int = 1):
    """The smooth (80): Im e^{i theta_I}(I(psi_L) + I(psi_R)), its theta_I-derivative and the sum."""
    PL, PR = s_turns(theta_i, theta0, theta1, orient)
    S = complex(np.sum(s_branch([PL, PR], p, orient)))
    E = complex(math.cos(theta_i), math.sin(theta_i))
    dS = -orient * sum(P ** p * complex(math.cos(P), orient * math.sin(P)) for P in (PL, PR))
    v = E * S
    return v.imag, (1j * v + E * dS).imag, v


# ------------------------------------------------------------------------------------------
# Roots
# ------------------------------------------------------------------------------------------

def _roots(fun, lo: float, hi: float, grid: int = GRID, scan=None) -> list[float]:
    """Every sign change of fun(x)[0] on a grid over [lo, hi], refined by safeguarded Newton.
    scan: a vectorised fun(xs) -> values for the grid (default: fun at each point)."""
    xs = np.linspace(lo, hi, grid)
    fs = scan(xs) if scan is not None else np.array([fun(x)[0] for x in xs])
    out = []
    for i in range(grid - 1):
        if fs[i] == 0.0:
            out.append(float(xs[i]))
            continue
        if fs[i] * fs[i + 1] < 0:
            out.append(_newton(fun, xs[i], xs[i + 1], fs[i]))
    return out


def _newton(fun, a: float, b: float, fa: float) -> float:
    return newton_bisect(fun, a, b, fa, NEWTON_TOL)


# ------------------------------------------------------------------------------------------
# Results
# ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SmoothLAC(Curve):
    """One smooth LAC solving a G1 problem; parameters in the paper frame of `frame`.

    A Curve (explorer.model.curve): length, point(s), angle(s), tangent(s), curvature(s) at
    arc length s from the start, sample(k), to_svg, to_dxf, world frame, evaluated exactly (the
    quadratures of this module, ~1e-15): C-shaped, the tangent turns clockwise in the paper
    frame from theta0 by Theta t, t = g(a, rho)/g(a, b), curvature 1/(q0 e^rho); S-shaped, the
    tangent is theta_I + orient psi on both branches, curvature 1/(z psi^(1/a)) signed by the
    branch (76)/(77).

    Attributes
    ----------
    problem, frame : the G1 problem and its paper frame.
    shape : "C" or "S".
    b : C: log(q_end/q_start), the log-ratio of the end curvature radii.
    q0 : C: the curvature radius at the start.
    theta_i : S: the tangent direction at the inflection (paper frame).
    z : S: the scale of |q| = z psi^(1/a) (76)/(77).
    orient : S: +1 turns clockwise first (paper frame, as Sec. 7.2), -1 the reverse.
    residual : |gamma_end - end| / l from the quadrature.
    """
    problem: G1Problem
    frame: Frame
    shape: str
    b: float | None = None            # C: log(q_end / q_start)
    q0: float | None = None           # C: curvature radius at the start
    theta_i: float | None = None      # S: tangent direction at the inflection
    z: float | None = None            # S: |q| = z psi^(1/a)
    orient: int = 1                   # S: +1 turns clockwise first (paper frame), -1 the reverse
    residual: float = 0.0             # |gamma_end - end| / l from the quadrature

    @property
    def a(self) -> float:
        return self.problem.a

    @property
    def Theta(self) -> float:
        return self.frame.theta0 - self.frame.theta1

    @property
    def length(self) -> float:
        if self.shape == "C":
            return self.q0 * self.Theta * float(g(self.a + 1.0, self.b) / g(self.a, self.b)) if self.b else self.q0 * self.Theta
        p = p_of(self.a)
        PL, PR = self.turns
        return self.z * (PL ** (p + 1) + PR ** (p + 1)) / (p + 1)

    @property
    def turns(self) -> tuple[float, float]:
        """S: turning of the branches before and after the inflection; C: (Theta, 0)."""
        if self.shape == "C":
            return self.Theta, 0.0
        return s_turns(self.theta_i, self.frame.theta0, self.frame.theta1, self.orient)

    @property
    def total_turning(self) -> float:
        return sum(self.turns)

    @property
    def end_curvatures(self) -> tuple[float, float]:
        """Signed curvature at the start and the end, world orientation."""
        sg = self.frame.sign
        if self.shape == "C":
            return -sg / self.q0, -sg / (self.q0 * math.exp(self.b))
        p = p_of(self.a)
        PL, PR = self.turns
        o = self.orient
        return -o * sg / (self.z * PL ** p), o * sg / (self.z * PR ** p)

    @property
    def inflection_arclength(self) -> float | None:
        """S: arc length from the start to the inflection point."""
        if self.shape != "S":
            return None
        p = p_of(self.a)
        return self.z * self.turns[0] ** (p + 1) / (p + 1)

    @property
    def label(self) -> str:
        return f"smooth {self.shape}-shaped LAC" + (f" ({self.problem.name})" if self.problem.name else "")

    def sample(self, count: int = 201) -> Samples:
        """(s, points (count, 2) world frame, signed curvature) uniform in arc length."""
        L = self.length
        s = np.linspace(0.0, L, count)
        pts, kap, _ = (self._sample_c(s) if self.shape == "C" else self._sample_s(s))
        return Samples(s, self.frame.to_world(pts / self.frame.ell), kap * self.frame.sign)

    def points(self, count: int = 201) -> np.ndarray:
        """count points uniform in arc length (world frame)."""
        return self.sample(count)[1]

    def _eval(self, s):
        s, scalar = self._arclength(s)
        flat = np.atleast_1d(s).ravel()
        pts, kap, ang = (self._sample_c(flat) if self.shape == "C" else self._sample_s(flat))
        return s.shape, scalar, pts, kap, ang

    def point(self, s):
        """The point at arc length s (world frame), by the quadrature of this module."""
        shape, _, pts, _, _ = self._eval(s)
        return self.frame.to_world(pts / self.frame.ell).reshape(shape + (2,))

    def angle(self, s):
        """The tangent direction at s, world frame (radians, continuous along the curve)."""
        shape, scalar, _, _, ang = self._eval(s)
        out = (self.frame.chord_angle + self.frame.sign * ang).reshape(shape)
        return float(out) if scalar else out

    def curvature(self, s):
        """The signed curvature at s, world orientation (> 0 counter-clockwise)."""
        shape, scalar, _, kap, _ = self._eval(s)
        out = (kap * self.frame.sign).reshape(shape)
        return float(out) if scalar else out

    def _sample_c(self, s):
        """Paper-frame points, curvature and tangent angle at arc lengths s (C)."""
        a, b, q0, th0, Th = self.a, self.b, self.q0, self.frame.theta0, self.Theta
        if b == 0.0:                                   # circle of radius q0
            psi = s / q0
            z = 1j * q0 * (np.exp(-1j * psi) - 1.0) * np.exp(1j * th0)
            return np.stack([z.real, z.imag], -1), -np.ones_like(s) / q0, th0 - psi
        S = s / (q0 * Th) * float(g(a, b))              # = g(a + 1, rho)
        rho = S if a + 1.0 == 0.0 else np.log1p((a + 1.0) * S) / (a + 1.0)
        rho = np.where(s >= self.length, b, rho)       # the end exactly
        z = q0 * Th * c_integral(b, a, th0, Th, rho_end=rho)
        t = g(a, rho) / float(g(a, b))
        return np.stack([z.real, z.imag], -1), -np.exp(-rho) / q0, th0 - Th * t

    def _sample_s(self, s):
        p, o = p_of(self.a), self.orient
        ti, z = self.theta_i, self.z
        PL = self.turns[0]
        sI = self.inflection_arclength
        left = s <= sI
        dist = np.where(left, sI - s, s - sI)
        psi = (np.maximum(dist, 0.0) * (p + 1) / z) ** (1.0 / (p + 1))
        IL = complex(s_branch([PL], p, o)[0])
        I = s_branch(psi, p, o)
        w = z * np.exp(1j * ti) * np.where(left, IL - I, IL + I)
        with np.errstate(divide="ignore"):
            kap = o * np.where(left, -1.0, 1.0) / (z * psi ** p)
        return np.stack([w.real, w.imag], -1), kap, ti + o * psi


def solve_c(pb: G1Problem, fr: Frame | None = None) -> list[SmoothLAC]:
    """Every C-shaped smooth LAC for the problem (the analogue of (72) may have 0, 1 or more)."""
    fr = fr or pb.frame()
    a, th0, Th = pb.a, fr.theta0, fr.theta0 - fr.theta1
    bmax = min(B_SCAN * max(1.0, abs(a)) / max(abs(a), 1e-300), 300.0) if a else 300.0
    bmax = min(bmax, 600.0 / max(abs(a), 1e-300))
    fun = lambda b: c_residual(b, a, th0, Th)  # noqa: E731
    out = []
    for b in _roots(fun, -bmax, bmax):
        v, _ = _c_integral_any(b, a, th0, Th)
        q0 = fr.ell / (Th * v.real)
        if not q0 > 0:
            continue
        res = abs(q0 * Th * v - fr.ell) / fr.ell
        out.append(SmoothLAC(pb, fr, "C", b=b, q0=q0, residual=float(res)))
    return out


def solve_s(pb: G1Problem, fr: Frame | None = None, orient: int = 1) -> list[SmoothLAC]:
    """Every S-shaped smooth LAC (76)/(77) whose branches each turn by less than 2 pi.

    orient = +1: clockwise first (the S of Sec. 7.2, theta_I < min(theta0, theta1));
    orient = -1: counter-clockwise first (theta_I > max(theta0, theta1))."""
    fr = fr or pb.frame()
    a = pb.a
    if not (a < -1.0 or a > 0.0):
        raise DLACError(f"no smooth S-shaped LAC for alpha = {pb.alpha:g}: |q| = z psi^(1/a) is not "
                        "integrable at the inflection for 0 <= alpha <= 1 (infinite length)")
    p = pb.p
    th0, th1 = fr.theta0, fr.theta1
    edge = min(th0, th1) if orient > 0 else max(th0, th1)
    eps = 1e-9 * max(1.0, abs(edge))
    lo, hi = (edge - 2 * math.pi, edge - eps) if orient > 0 else (edge + eps, edge + 2 * math.pi)
    fun = lambda ti: s_residual(ti, p, th0, th1, orient)[:2]  # noqa: E731

    def scan(ti):
        PL, PR = s_turns(ti, th0, th1, orient)
        return (np.exp(1j * ti) * (s_branch(PL, p, orient) + s_branch(PR, p, orient))).imag

    out = []
    for ti in _roots(fun, lo, hi, grid=2 * GRID, scan=scan):
        v = s_residual(ti, p, th0, th1, orient)[2]
        z = fr.ell / v.real
        if not z > 0:
            continue
        out.append(SmoothLAC(pb, fr, "S", theta_i=ti, z=z, orient=orient,
                             residual=float(abs(z * v - fr.ell) / fr.ell)))
    return out


def solve_smooth(pb: G1Problem, shape: str | None = None) -> list[SmoothLAC]:
    """Smooth LAC solutions: C-shaped and S-shaped of both orientations where alpha allows,
    sorted by total turning (the first is `principal`).  shape="C"/"S" restricts to the dLAC's
    shape class of Frame (S: clockwise first)."""
    fr = pb.frame()
    s_ok = pb.a < -1.0 or pb.a > 0.0
    if shape == "C":
        return solve_c(pb, fr)
    if shape == "S":
        return solve_s(pb, fr, 1)
    sols = solve_c(pb, fr) + (solve_s(pb, fr, 1) + solve_s(pb, fr, -1) if s_ok else [])
    return sorted(sols, key=lambda s: (s.total_turning, s.length))


def principal(sols: list[SmoothLAC]) -> SmoothLAC | None:
    """The least-turning solution (first of solve_smooth's order)."""
    return min(sols, key=lambda s: (s.total_turning, s.length)) if sols else None


def solve_lac(x0: float, y0: float, theta0: float, x1: float, y1: float, theta1: float, alpha: float,
              shape: str | None = None) -> list[SmoothLAC]:
    """Every smooth LAC of slope alpha solving the G1 data (radians, world frame; the argument
    order of pyclothoids' Clothoid.G1Hermite), least turning first; shape="C"/"S" keeps the
    dLAC's shape class only.  Each is a Curve (length, point(s), tangent(s), curvature(s))."""
    if shape not in (None, "C", "S"):
        raise InputError(f"shape must be None, \"C\" or \"S\", got {shape!r}")
    return solve_smooth(G1Problem(x0, y0, theta0, x1, y1, theta1, alpha, 2), shape)
