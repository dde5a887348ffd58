"""Smooth LAC (4)/(10) and qAC (11): quadrature against the closed forms of Fig. 1."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from explorer.theory import smooth as sm
from explorer.model.errors import DLACError


def rotate(P, angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.stack([c * P[:, 0] - s * P[:, 1], s * P[:, 0] + c * P[:, 1]], axis=-1)


# name, closed-form curve (tangent angle = theta), alpha, u(1), q(1), theta grid (starts at 1)
CASES = [
    ("log_spiral", lambda t: sm.log_spiral(t, 0.2), 1.0, -0.2, math.exp(0.2), np.linspace(1, 12, 45)),
    ("clothoid", sm.clothoid, -1.0, 0.5, 2 ** -0.5, np.linspace(1, 6, 45)),
    ("nielsen", sm.nielsen_spiral, 0.0, 1.0, 1.0, np.linspace(1, 20, 45)),
    ("involute", sm.circle_involute, 2.0, -1.0, 1.0, np.linspace(1, 9, 45)),
]


@pytest.mark.parametrize("name, closed, alpha, u1, q1, theta", CASES, ids=[c[0] for c in CASES])
def test_lac_matches_closed_form(name, closed, alpha, u1, q1, theta):
    """The LAC (10) through u(1), q(1) is the closed-form curve, to 1e-12 of its size."""
    lac = sm.QAC(alpha, 0.0, u1, q1)
    P = rotate(lac.points(theta - 1.0), 1.0)            # parameter theta - 1, tangent angle theta
    ref = closed(theta) - closed(theta[:1])
    assert np.max(np.abs(P - ref)) < 1e-12 * np.max(np.abs(ref))


def test_clothoid_from_theta_zero():
    """The clothoid's radius (2 theta)^(-1/2) is singular at its inflection: still 1e-13."""
    th = np.linspace(0.0, 4.0, 30)
    P = sm.curve_points(lambda t: (2.0 * t) ** -0.5 if t > 0 else math.inf, th)
    assert np.max(np.abs(P - sm.clothoid(th))) < 1e-13


@pytest.mark.parametrize("alpha", [-2.0, -2 / 3, 0.5, 1.5, 2.0, 3.0])
def test_curvature_radius_power_is_linear_in_arc_length(alpha):
    """(4): q^alpha = c0 s + c1 along the LAC (10)."""
    lac = sm.lac(alpha, lam=0.3)
    lo, hi = lac.domain()
    th = np.linspace(max(lo, -2.0) + 1e-3, min(hi, 2.0) - 1e-3, 40)
    s = sm.arc_length(lac.q, th)
    y = lac.q(th) ** alpha
    fit = np.polyfit(s, y, 1)
    assert np.max(np.abs(np.polyval(fit, s) - y)) < 1e-10 * np.max(np.abs(y))


def test_nielsen_log_radius_linear_in_arc_length():
    lac = sm.lac(0.0, lam=0.3)
    th = np.linspace(-1.0, 3.0, 30)
    s = sm.arc_length(lac.q, th)
    y = np.log(lac.q(th))
    assert np.max(np.abs(np.polyval(np.polyfit(s, y, 1), s) - y)) < 1e-11


@pytest.mark.parametrize("alpha, c, u0", [(2.5, -1.0, -0.5), (4.0, -2 / 3, 0.3), (-1.0, 0.5, 0.2),
                                          (0.5, 2.0, -0.4), (1.0, 0.7, 0.1), (3.0, 0.0, -1.0)])
def test_qac_riccati_and_cole_hopf(alpha, c, u0):
    """u solves (11) u' = a u^2 + c and (8) u = -q'/q (central differences, h = 1e-4)."""
    qac = sm.QAC(alpha, c, u0, 1.3)
    lo, hi = qac.domain()
    th = np.linspace(max(lo, -1.0) * 0.7, min(hi, 1.0) * 0.7, 25)
    h = 1e-5
    du = (qac.u(th + h) - qac.u(th - h)) / (2 * h)
    assert np.max(np.abs(du - (qac.a * qac.u(th) ** 2 + c)) / (1 + np.abs(du))) < 1e-6
    dlogq = (np.log(qac.q(th + h)) - np.log(qac.q(th - h))) / (2 * h)
    assert np.max(np.abs(-dlogq - qac.u(th)) / (1 + np.abs(qac.u(th)))) < 1e-6
    assert qac.u(0.0) == pytest.approx(u0) and qac.q(0.0) == pytest.approx(1.3)


@pytest.mark.parametrize("alpha, c, u0", [(2.5, -1.0, -0.5), (-1.0, 0.5, 0.2), (1.0, 0.3, 0.2)])
def test_similarity_frame_ode(alpha, c, u0):
    """Integrating (7) dF/dtheta = F L with u(theta) gives the curve of curve_points."""
    qac = sm.QAC(alpha, c, u0)
    lo, hi = qac.domain()
    end = min(hi * 0.8, 1.5)

    def rhs(t, y):                       # y = (gamma, T); dT = -u T + J T, N = J T
        T = np.array([y[2], y[3]])
        dT = -qac.u(t) * T + np.array([-T[1], T[0]])
        return [T[0], T[1], dT[0], dT[1]]

    th = np.linspace(0.0, end, 12)
    sol = solve_ivp(rhs, (0.0, end), [0.0, 0.0, qac.q0, 0.0], t_eval=th, rtol=1e-12, atol=1e-14,
                    method="DOP853")
    P = qac.points(th)
    assert np.max(np.abs(sol.y[:2].T - P)) < 1e-9


def test_domain_ends_where_w_vanishes():
    qac = sm.QAC(2.0, 1.0, 0.5)          # w = cos t - (1/2) sin t
    lo, hi = qac.domain()
    assert qac.w(hi)[0] == pytest.approx(0.0, abs=1e-12) and qac.w(lo)[0] == pytest.approx(0.0, abs=1e-12)
    assert lo < 0 < hi and np.all(qac.w(np.linspace(lo, hi, 50)[1:-1])[0] > 0)


def test_quadrature_failure_is_an_error():
    with pytest.raises(DLACError, match="quadrature"):
        sm.curve_points(lambda t: 1.0 / t, [0.0, 1.0])      # divergent: infinite length
