"""Discrete Burgers flow (39)-(42): linear q (42), preserved turning angle, stationarity (44)."""
import math

import numpy as np
import pytest

from explorer.theory import flow as fl
from explorer.theory.dqac import DQAC
from explorer.model.errors import DLACError, InputError
from explorer.model.forms import polyline


def random_curve(seed=1, count=25, kappa=0.2):
    q = 1.0 + 0.3 * np.random.default_rng(seed).random(count)
    return q, polyline(q, 0.3 + kappa * np.arange(count))


@pytest.mark.parametrize("kappa, sigma", [(0.2, 1e-3), (-0.15, 4e-4), (0.5, 2e-2)])
def test_vertex_step_is_linear_in_q(kappa, sigma):
    """(39) moves the vertices so that q follows (42), u follows (41) and kappa is kept."""
    q, V = random_curve(kappa=kappa)
    g = fl.ghost_lengths(q, "riccati")
    V1 = fl.step_vertices(V, kappa, sigma, g)
    q1 = np.hypot(*np.diff(V1, axis=0).T)
    assert np.max(np.abs(q1 - fl.step_lengths(q, kappa, sigma, g))) < 1e-13
    assert np.max(np.abs(fl.turning_angles(V1) - kappa)) < 1e-13
    u, u1 = q[1:] / q[:-1], q1[1:] / q1[:-1]
    assert np.max(np.abs(u1 - fl.step_u(u, kappa, sigma, (q[0] / g[0], g[1] / q[-1])))) < 1e-13
    assert np.max(np.abs(u1 - u)) > 1e-5                   # a generic curve does move
    # (39) as printed: the same step followed by gamma -> -gamma
    assert np.max(np.abs(fl.step_vertices(V, kappa, sigma, g, paper_sign=True) + V1)) < 1e-14


def test_closed_curve_modes_decay_as_42_predicts():
    """Periodic: q_n = 1 + e cos(3 n kappa) closes; (42) multiplies the modes by known factors."""
    M, e, sigma, steps = 24, 0.3, 2e-4, 40
    kappa = 2 * math.pi / M
    n = np.arange(M)
    V = polyline(1.0 + e * np.cos(3 * n * kappa), kappa * n)
    assert np.hypot(*V[-1]) < 1e-13
    r = fl.evolve(V, steps, sigma, boundary="periodic")
    A = 1 + sigma / kappa ** 2 * (2 - 2 * math.cos(kappa))
    B = 1 + sigma / kappa ** 2 * (2 * math.cos(3 * kappa) - 2 * math.cos(kappa))
    expect = A ** steps + e * B ** steps * np.cos(3 * n * kappa)
    assert np.max(np.abs(r.q[-1] - expect)) < 1e-12
    last = r.vertices[-1]
    assert np.hypot(*(last[-1] - last[0])) < 1e-12          # still closed


@pytest.mark.parametrize("c, u0", [(0.0, -0.5), (-1.0, 0.3), (0.7, 0.2)])
def test_dqac_alpha2_is_stationary(c, u0):
    """(44): a dqAC of slope 2 keeps u_n under (41) (the whole curve scales by one H)."""
    d = DQAC.matching(2.0, c, u0, 0.1)
    V = d.vertices(min(30, d.max_count() - 1))
    r = fl.evolve(V, 30, 1e-3)
    assert np.max(np.abs(r.u - r.u[0])) < 1e-12
    assert np.max(np.abs(r.q[-1] / r.q[0] - r.q[-1, 0] / r.q[0, 0])) < 1e-12


@pytest.mark.parametrize("alpha, c", [(-0.5, 0.0), (0.5, 1.0), (-1.0, 0.0), (3.0, -0.5)])
def test_other_slopes_are_stationary_through_the_power_curve(alpha, c):
    """For alpha != 2 the curve itself moves in u, its power curve (q_n^a) does not."""
    d = DQAC.matching(alpha, c, 0.3 if alpha < 1 else -0.3, 0.1)
    V = d.vertices(min(20, d.max_count() - 2))
    r = fl.evolve(V, 20, 1e-3, boundary="fixed")
    assert np.max(np.abs(r.u - r.u[0])) > 1e-4
    P = fl.power_curve(V, alpha - 1.0)
    rp = fl.evolve(P, 20, 1e-3)
    assert np.max(np.abs(rp.u - rp.u[0])) < 1e-12


def test_errors():
    q, V = random_curve()
    bent = V.copy()
    bent[5] += [0.0, 0.01]
    with pytest.raises(InputError):
        fl.evolve(bent, 3, 1e-3)
    with pytest.raises(DLACError, match="smaller"):
        fl.evolve(V, 3, -5.0)
    with pytest.raises(InputError):
        fl.evolve(V, 3, 1e-3, boundary="periodic")
    with pytest.raises(InputError):
        fl.evolve(V, 3, 1e-3, boundary="free")
