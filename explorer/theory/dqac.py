"""Discrete qAC (54) and dLAC (53) from initial data, and their linearisation (50)/(51).

A discrete curve of constant turning angle kappa (38) has segments T_n = q_n e^{i(theta0 + n kappa)}
and u_n = q_{n+1}/q_n.  dqAC of slope alpha: (u_{n+1})^a + 1/(u_n)^a = C (54), a = alpha - 1,
with C = 2 - a c kappa^2 for the continuum limit (43) to the qAC (11); C = 2 is the dLAC (53).

With (u_n)^a = p_{n+1}/p_n (51) the recurrence is linear: p_{n+1} + p_{n-1} = C p_n, i.e. (50).
Its closed form is p_n = A cos(n w) + B sin(n w) with 2 cos w = C (|C| < 2), cosh/sinh for
C > 2, A + B n for C = 2; then q_n = q_0 (p_n/p_0)^(1/a).  Initial data matching a smooth qAC
(alpha, c, u0) at angle step kappa: p_0 = 1, p_1 = w(kappa) (the qAC's linearising function).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.errors import DLACError, InputError
from ..model.forms import polyline


def riccati_constant(a: float, c: float, kappa: float) -> float:
    """C = 2 - a c kappa^2 (text after (49))."""
    return 2.0 - a * c * kappa * kappa


def recurrence_u(u0: float, a: float, C: float, count: int) -> np.ndarray:
    """u_0..u_{count-1} by (54): (u_{n+1})^a = C - (u_n)^-a.  Stops (raises) where (u_n)^a <= 0."""
    if a == 0.0:
        raise InputError("(54) needs a = alpha - 1 != 0 (at a = 0 every u_n is free)")
    u = np.empty(count)
    if count == 0:
        return u
    u[0] = u0
    for n in range(count - 1):
        ua = C - u[n] ** -a
        if not ua > 0:
            raise DLACError(f"(54) leaves u > 0 at n = {n + 1}: (u_n)^a = {ua:.6g} "
                            f"(the curve reaches a point of infinite or zero curvature radius)")
        u[n + 1] = ua ** (1.0 / a)
    return u


def linear_p(p0: float, p1: float, C: float, count: int) -> np.ndarray:
    """p_0..p_{count-1} by (50) written as p_{n+1} = C p_n - p_{n-1}."""
    p = np.empty(count)
    p[0] = p0
    if count > 1:
        p[1] = p1
    for n in range(1, count - 1):
        p[n + 1] = C * p[n] - p[n - 1]
    return p


def closed_form_p(p0: float, p1: float, C: float, n) -> np.ndarray:
    """The closed-form solution of (50) through p_0, p_1, at indices n."""
    n = np.asarray(n, float)
    if C == 2.0:
        return p0 + (p1 - p0) * n
    if abs(C) < 2.0:
        w = math.acos(C / 2.0)
        return p0 * np.cos(n * w) + (p1 - p0 * math.cos(w)) / math.sin(w) * np.sin(n * w)
    if C > 2.0:
        w = math.acosh(C / 2.0)
        return p0 * np.cosh(n * w) + (p1 - p0 * math.cosh(w)) / math.sinh(w) * np.sinh(n * w)
    raise DLACError(f"C = {C:g} <= -2: u_n^a alternates in sign, no dqAC with u > 0")


def first_zero(p0: float, p1: float, C: float) -> float:
    """The first real t > 0 with p(t) = 0 for the closed form of (50) (p0 > 0); inf if none."""
    if C == 2.0:
        return p0 / (p0 - p1) if p1 < p0 else math.inf
    if abs(C) < 2.0:
        w = math.acos(C / 2.0)
        B = (p1 - p0 * math.cos(w)) / math.sin(w)             # p = p0 cos(tw) + B sin(tw)
        return (math.pi / 2 + math.atan2(B, p0)) / w
    if C > 2.0:
        w = math.acosh(C / 2.0)
        B = (p1 - p0 * math.cosh(w)) / math.sinh(w)           # p = ((p0+B) e^{tw} + (p0-B) e^{-tw})/2
        if p0 + B >= 0:
            return math.inf
        return math.log((B - p0) / -(p0 + B)) / (2.0 * w)
    return 1.0


def q_from_p(p: np.ndarray, a: float, q0: float = 1.0) -> np.ndarray:
    """q_n = q_0 (p_n/p_0)^(1/a), from (51) and q_{n+1} = u_n q_n."""
    return q0 * (p / p[0]) ** (1.0 / a)


@dataclass(frozen=True)
class DQAC:
    """dqAC of slope alpha with the parameters (a, c) of a qAC, angle step kappa and initial u_0.

    `matching(alpha, c, u0, kappa)` picks u_0 from the qAC through u(0) = u0 (p_1 = w(kappa))."""
    alpha: float
    c: float
    kappa: float
    u_first: float
    q0: float = 1.0
    theta0: float = 0.0

    @classmethod
    def matching(cls, alpha, c, u0, kappa, q0=None, theta0=0.0) -> "DQAC":
        from .smooth import QAC
        a = alpha - 1.0
        w1 = float(QAC(alpha, c, u0).w(kappa)[0])
        if not w1 > 0:
            raise DLACError("the qAC reaches w = 0 within one step kappa: take a smaller kappa")
        q0 = kappa if q0 is None else q0          # q_n ~ kappa q(theta_n) (Remark 5.1)
        return cls(alpha, c, kappa, w1 ** (1.0 / a), q0, theta0)

    @property
    def a(self) -> float:
        return self.alpha - 1.0

    @property
    def C(self) -> float:
        return riccati_constant(self.a, self.c, self.kappa)

    def u(self, count: int) -> np.ndarray:
        return recurrence_u(self.u_first, self.a, self.C, count)

    def q(self, count: int) -> np.ndarray:
        """q_0..q_{count-1} from the recurrence (54)."""
        u = self.u(count - 1) if count > 1 else np.zeros(0)
        return self.q0 * np.concatenate([[1.0], np.cumprod(u)])

    def max_count(self, limit: int = 100000) -> int:
        """Segments before (u_n)^a leaves (0, inf), i.e. before p_n reaches 0; at most `limit`."""
        t = first_zero(1.0, self.u_first ** self.a, self.C)
        return int(min(limit, math.ceil(t))) if math.isfinite(t) else limit

    def vertices(self, count: int) -> np.ndarray:
        """gamma_0 = 0, ..., gamma_count; segment n points at theta0 + n kappa (38)."""
        return polyline(self.q(count), self.theta0 + self.kappa * np.arange(count))


def dlac(alpha: float, kappa: float, u_first: float, q0: float = 1.0, theta0: float = 0.0) -> DQAC:
    """dLAC (53): the dqAC with C = 2 (c = 0)."""
    return DQAC(alpha, 0.0, kappa, u_first, q0, theta0)
