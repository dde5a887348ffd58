"""Two-sided S-dLAC (docs/two_sided_s.md, equations (97)-(112), near alpha = 0 and 1 (119)-(128)): an S-shaped dLAC whose
branches before and after the inflection edge n have their own turning angle and offset.

Chord frame: gamma_0 = (0, 0), gamma_{N+1} = (1, 0), theta0 > 0 and theta1 > 0 (S-shaped data).
Segment k has direction phi_k (98) and length q_k (97):
    k <= n: phi_k = theta0 - k kappa_L,            q_k = z_L (n - k + delta_L)^p,
    k >= n: phi_k = theta_I + (k - n) kappa_R,     q_k = z_R (k - n + delta_R)^p,
with p = 1/a, a = alpha - 1, theta_I = theta0 - n kappa_L and the joint (99) at k = n.  The
common similarity-radius scale (102) and the mean offset (104) leave theta_I as the only unknown
besides z_L: the normal equation (106) is solved for it, the chord (107) gives z_L.  delta = None
takes the offset rule (108)-(109); equal_sides() is the paper's member (kappa_L = kappa_R, (82)).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..model import forms
from ..model.errors import InputError
from ..model.problem import G1Problem

GRID = 256                  # theta_I (or log delta) grid per n on which sign changes of (106) are bracketed
ANGLE_TOL = 1e-12
DELTA_P_POSITIVE = 1.0      # (109'): the mean offset for alpha > 1, where (109) has no root
FLOOR_LOG = 600.0           # (126): largest log q_max / q_min of a member, e^-600 = 2.6e-261 > MIN_SEGMENT (1e-300)
_BERNOULLI = (1 / 6, -1 / 30, 1 / 42, -1 / 30, 1 / 66)


def hurwitz_zeta(s: float, q: float, M: int = 12) -> float:
    """zeta(s, q) = sum_{j >= 0} (j + q)^-s for 0 < s < 1 (analytic continuation) by Euler-Maclaurin
    after M terms (error below 1e-16 for q > 0)."""
    x = M + q
    out = float(np.sum((np.arange(M) + q) ** (-s))) + x ** (1 - s) / (s - 1) + 0.5 * x ** (-s)
    for k, b in enumerate(_BERNOULLI, start=1):
        out += b / math.factorial(2 * k) * math.prod(s + i for i in range(2 * k - 1)) * x ** (-s - 2 * k + 1)
    return out


def delta_star(alpha: float) -> float:
    """The offset rule (109): the root of zeta(-p, delta) = delta^p / 2 (p = 1/(alpha - 1), -1 < p < 0);
    (109') for alpha > 1: DELTA_P_POSITIVE."""
    if math.isfinite(alpha) and alpha > 1:
        return DELTA_P_POSITIVE
    p = forms.p_of(alpha - 1.0) if math.isfinite(alpha) else math.nan
    if not (alpha < 0 and 1.0 + p > 0):       # 1 + p = 0: alpha so near 0 that p = 1/(alpha - 1) rounds to -1
        raise InputError(f"the offset rule (109) needs alpha < 0 (with p = 1/(alpha - 1) above -1 in float64) or "
                         f"alpha > 1 (a smooth S-LAC), got alpha = {alpha!r}; pass delta")
    return _delta_star(p, alpha / (alpha - 1.0))


def offset_floor(p, N):
    """(126): for p > 0 the least mean offset that keeps every weight of (97) within e^-FLOOR_LOG of
    the largest, N / (exp(FLOOR_LOG / p) - 1) (every base lies in [delta, N + delta]); 0 for p <= 0.
    Below 1 (so inactive under (109')) while p < FLOOR_LOG / log(1 + N): p < 64 up to N ~ 1.1e4."""
    p = np.asarray(p, float)
    with np.errstate(all="ignore"):
        return np.where(p > 0, np.asarray(N, float) / np.expm1(FLOOR_LOG / np.where(p > 0, p, 1.0)), 0.0)


def mean_offset(alpha: float, N: int) -> float:
    """delta_bar of problem (alpha, N): delta* (109)/(109'), raised to the floor (126) for p > 0."""
    d = delta_star(alpha)
    return max(d, float(offset_floor(forms.p_of(alpha - 1.0), N))) if alpha > 1 else d


@functools.lru_cache(maxsize=256)
def _delta_star(p: float, eps: float = 1.0) -> float:
    """The root of (109) by bisection on log delta in [min(1e-12, eps / 4), 10] (the left side minus
    the right decreases, docs/two_sided_s.md; eps = 1 + p = alpha / (alpha - 1), near p = -1 the
    root is eps / 2 (1 + O(eps log eps)), (119)-(121)): no scipy on the solve's path (explorer.solve
    loads numpy only)."""
    f = lambda d: hurwitz_zeta(-p, d) - 0.5 * d ** p  # noqa: E731
    lo, hi = math.log(min(1e-12, 0.25 * eps)), math.log(10.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if f(math.exp(mid)) > 0 else (lo, mid)
    return math.exp(0.5 * (lo + hi))


@dataclass(frozen=True, eq=False)
class TwoSidedMember:
    """One two-sided S-dLAC on the unit chord; q, phi (N + 1,), vertices (N + 2, 2)."""
    n: int
    N: int
    alpha: float
    theta_i: float
    kappa_l: float
    kappa_r: float
    delta_l: float
    delta_r: float
    z_l: float
    z_r: float
    q: np.ndarray = field(repr=False)
    phi: np.ndarray = field(repr=False)
    vertices: np.ndarray = field(repr=False)
    energy: float = math.nan
    residuals: dict = field(default_factory=dict, repr=False)
    status: str = "ok"

    @property
    def ratio(self) -> float:
        """kappa_R / kappa_L: 1 for the paper's members (82)."""
        return self.kappa_r / self.kappa_l

    @property
    def curvature(self) -> np.ndarray:
        """Signed discrete curvature (2 / q_k) tan(kappa / 2) (Remark 5.1); the edge: the mean of both sides."""
        k = np.arange(self.N + 1)
        kap = np.where(k < self.n, -self.kappa_l, np.where(k > self.n, self.kappa_r, 0.5 * (self.kappa_r - self.kappa_l)))
        return 2.0 / self.q * np.tan(kap / 2)


def scales(p, n, N, kl, kr, dl, dr):
    """The scale of (97)'s weights (docs/two_sided_s.md (122)-(124)): for p > 0 each branch is
    written as c_s (x / X_s)^p with X_s its largest base (X_L = n + delta_L, X_R = m + delta_R)
    and c_s = exp(s_s - M), s_L = p log X_L, s_R = (1 + p) log r + p log X_R, M = max(s_L, s_R),
    so no weight exceeds 1 (no overflow for p up to 1/(alpha - 1) -> inf) and z_L = e^(-M) / C
    (107).  For p <= 0 (bounded weights) X_s = 1, c_L = 1, c_R = r^(1 + p), M = 0: the plain (97),
    (103).  Returns (X_L, X_R, c_L, c_R, M); arrays broadcast like kl."""
    with np.errstate(all="ignore"):
        r = kr / kl
        pos = np.asarray(p) > 0
        if not np.any(pos):
            return 1.0, 1.0, 1.0, r ** (1 + p), 0.0
        XL, XR = np.where(pos, n + dl, 1.0), np.where(pos, (N - n) + dr, 1.0)
        sL = p * np.log(XL)
        sR = (1 + p) * np.log(r) + p * np.log(XR)
        M = np.where(pos, np.maximum(sL, sR), 0.0)
        cL = np.where(pos, np.exp(sL - M), 1.0)
        cR = np.where(pos, np.exp(sR - M), r ** (1 + p))
    return XL, XR, cL, cR, M


def _sides(theta0, theta1, p, N, n, theta_i, dbar):
    """(w_k = q_k / z_L times e^M, phi_k, kappa_L, kappa_R, delta_L, delta_R, z_R / z_L, M), rows over
    theta_i ((97)-(104), the scale M of (124)).  dbar: the mean offset (104), scalar or one per theta_i."""
    ti = np.asarray(theta_i, float)[:, None]
    kl, kr = (theta0 - ti) / n, (theta1 - ti) / (N - n)                       # (105)
    a = 1.0 / p
    dbar = np.asarray(dbar, float).reshape(-1, 1) if np.ndim(dbar) else dbar
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        r = kr / kl
        dl, dr = dbar * r ** ((1 + a) / 2), dbar * r ** (-(1 + a) / 2)       # (104)
        zr = r ** (1 + p)                                                     # (103): z_R / z_L
        XL, XR, cL, cR, M = scales(p, n, N, kl, kr, dl, dr)                  # (124)
    k = np.arange(N + 1)[None, :]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):   # grid ends: kappa_R -> 0
        if p > 0:
            w = np.where(k <= n, cL * np.abs((n - k + dl) / XL) ** p, cR * np.abs((k - n + dr) / XR) ** p)
        else:
            w = np.where(k <= n, np.abs(n - k + dl) ** p, zr * np.abs(k - n + dr) ** p)   # (97)
    phi = np.where(k <= n, theta0 - k * kl, ti + (k - n) * kr)                # (98)
    ones = np.ones(len(ti))
    return (w, phi, kl[:, 0], kr[:, 0], dl[:, 0] * ones, dr[:, 0] * ones, zr[:, 0],
            np.asarray(M, float).reshape(-1) * ones)


def energy(n: int, N: int, delta_l: float, delta_r: float) -> float:
    """(110): the fairing energy (87) summed on each branch with its own lambda (Remark 7.3)."""
    return 2.0 * N + 2.0 * (1 / delta_l - 1 / (n + delta_l) + 1 / delta_r - 1 / (N - n + delta_r))


def _joint(p, n, N, kl, kr, dl, dr, G, qn):
    """(99) in the scaled form (124): |q_n from the left - q_n from the right| / q_n."""
    XL, XR, cL, cR, _ = scales(p, n, N, kl, kr, dl, dr)
    return float(abs(cL * (dl / XL) ** p - cR * (dr / XR) ** p) / G / qn)


def _member(theta0, theta1, alpha, N, n, ti, dbar) -> TwoSidedMember | None:
    p = forms.p_of(alpha - 1.0)
    w, phi, kl, kr, dl, dr, zr, M = (v[0] for v in _sides(theta0, theta1, p, N, n, np.array([ti]), dbar))
    G = float(np.dot(w, np.cos(phi)))                                        # (107): e^M / z_L, (124)
    if not G > 0:
        return None
    q = w / G
    steps = q * np.exp(1j * phi)
    V = np.concatenate([[0.0], np.cumsum(steps)])
    if M == 0:
        z_l, z_r = 1.0 / G, zr / G
    else:
        with np.errstate(over="ignore", under="ignore"):
            z_l, z_r = math.exp(-M) / G, float(np.exp(-M + (1 + p) * np.log(kr / kl))) / G
    res = dict(endpoint=float(abs(V[-1] - 1.0)),
               tangent0=float(abs(math.remainder(np.angle(steps[0]) - theta0, 2 * math.pi))),
               tangent1=float(abs(math.remainder(np.angle(steps[-1]) - theta1, 2 * math.pi))),
               joint=float(abs(z_l * dl ** p - z_r * dr ** p) / q[n]) if M == 0 else _joint(p, n, N, kl, kr, dl, dr, G, q[n]),   # (99)
               scale=float(abs(z_l * kl ** (-1 - p) / (z_r * kr ** (-1 - p)) - 1.0)) if M == 0 else
               float(abs(math.expm1((-M - math.log(G) - (1 + p) * math.log(kl))
                                    - (-M - math.log(G) + (1 + p) * math.log(kr / kl) - (1 + p) * math.log(kr))))))   # (102)
    ok = kl > 0 and kr > 0 and -math.pi / 2 - ANGLE_TOL <= ti <= ANGLE_TOL    # (111)
    return TwoSidedMember(n, N, alpha, float(ti), float(kl), float(kr), float(dl), float(dr), z_l, float(z_r),
                          q, phi, np.stack([V.real, V.imag], 1), energy(n, N, dl, dr), res,
                          "ok" if ok else "inadmissible")


def _roots(fun, xs, fs):
    out = []
    for i in np.nonzero(np.isfinite(fs[:-1]) & np.isfinite(fs[1:]) & (np.sign(fs[:-1]) * np.sign(fs[1:]) < 0))[0]:
        from scipy.optimize import brentq
        out.append(brentq(fun, xs[i], xs[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps))
    return out


def branch(theta0, theta1, alpha, N, n, delta=None, grid=GRID) -> list[TwoSidedMember]:
    """Every root theta_I of (106) in [-pi/2, min(theta0, theta1, 0)) for one n, as members."""
    p = forms.p_of(alpha - 1.0)
    dbar = mean_offset(alpha, N) if delta is None else float(delta)
    hi = min(theta0, theta1, 0.0)
    ts = np.linspace(-math.pi / 2, hi, grid)[:-1]
    ts = np.append(ts, hi - 1e-9 * (1 + abs(hi)))

    def F(t):                                                                 # (106), scaled by z_L
        w, phi = _sides(theta0, theta1, p, N, n, np.atleast_1d(t), dbar)[:2]
        return np.sum(w * np.sin(phi), axis=1)
    fs = F(ts)
    members = [_member(theta0, theta1, alpha, N, n, t, dbar) for t in _roots(lambda t: F(t)[0], ts, fs)]
    return [m for m in members if m is not None]


def solve_two_sided(theta0: float, theta1: float, alpha: float, N: int, n=None, delta=None,
                    grid: int = GRID) -> list[TwoSidedMember]:
    """All two-sided members (every n in 1..N-1, or the given n), the chosen one (112) first:
    the admissible member with kappa_R / kappa_L nearest 1 (ties: the smaller n)."""
    if not (theta0 > 0 and theta1 > 0 and theta0 < math.pi and theta1 < math.pi):
        raise InputError("S-shaped chord-frame data need 0 < theta0, theta1 < pi")
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 2:
        raise InputError(f"N must be an integer >= 2, got {N!r}")
    if not (math.isfinite(alpha) and alpha != 1):
        raise InputError(f"alpha must be finite and != 1, got {alpha!r}")
    ns = range(1, int(N)) if n is None else [int(n)]
    out = [m for k in ns for m in branch(theta0, theta1, alpha, int(N), k, delta, grid)]
    return sorted(out, key=lambda m: (m.status != "ok", round(abs(math.log(m.ratio)), 9) if m.ratio > 0 else math.inf,
                                      m.n))      # (112); rounded: mirror ties r, 1/r go to the smaller n


def equal_sides(theta0: float, theta1: float, alpha: float, N: int, n: int, grid: int = GRID) -> list[TwoSidedMember]:
    """The two-sided members with kappa_L = kappa_R: kappa from (82), delta = delta_L = delta_R a root
    of (80) (scanned on log delta in [-30, 30]): the paper's S-dLAC (78)-(82) of this n."""
    if 2 * n == N:
        return []
    kappa = (theta1 - theta0) / (N - 2 * n)                                  # (82)
    ti = theta0 - n * kappa
    p = forms.p_of(alpha - 1.0)

    def F(t):
        w, phi = _sides(theta0, theta1, p, N, n, np.full(np.size(t), ti), np.exp(np.atleast_1d(t)))[:2]
        return np.sum(w * np.sin(phi), axis=1)
    xs = np.linspace(-30.0, 30.0, grid)
    members = [_member(theta0, theta1, alpha, N, n, ti, math.exp(t)) for t in _roots(lambda t: F(t)[0], xs, F(xs))]
    return [m for m in members if m is not None and kappa > 0]


def solve_problem(pb: G1Problem, delta=None, grid: int = GRID) -> list[tuple[TwoSidedMember, np.ndarray]]:
    """solve_two_sided in the world frame of one G1Problem (S-shaped data): (member, world vertices)
    pairs, the chosen one first; the member itself stays on the unit chord of the paper frame."""
    fr = pb.frame()
    if fr.shape != "S":
        raise InputError("the two-sided S-dLAC needs S-shaped data (both tangents on one side of the chord)")
    return [(m, fr.to_world(m.vertices)) for m in solve_two_sided(fr.theta0, fr.theta1, pb.alpha, pb.N, delta=delta, grid=grid)]
