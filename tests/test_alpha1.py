"""alpha = 1: the discrete log spiral as the a -> 0 limit of C- and S-shaped dLAC."""
import cmath
import math

import numpy as np
import pytest

from explorer import solve
from explorer.cli import main
from explorer.theory.limits import fit_rate, hausdorff
from explorer.model.errors import DLACError
from explorer.theory.lacg1 import solve_c, solve_s
from explorer.model.problem import G1Problem

T0, T1 = math.radians(50), math.radians(-40)


def test_c_is_geometric_and_the_limit_of_alpha_to_1():
    fam = solve(0, 0, T0, 1, 0, T1, alpha=1.0, N=20)
    s = fam.chosen
    assert np.ptp(np.log(s.u)) < 1e-13 and s.endpoint_error < 1e-14
    b1 = math.log(s.beta)
    for alpha in (1 - 1e-3, 1 + 1e-3):
        near = solve(0, 0, T0, 1, 0, T1, alpha=alpha, N=20).chosen
        assert abs(math.log(near.beta) - b1) < 2e-5
        # the rescaled energy: ((87) - 2N)/a^2 -> E - 2N = 2 b^2 / N
        assert (near.energy - 40) / (alpha - 1) ** 2 == pytest.approx(s.energy - 40, rel=1e-3)
    assert s.energy - 40 == pytest.approx(2 * b1 ** 2 / 20, rel=1e-12)


def test_s_members_are_the_limits_from_both_sides():
    """alpha = 1 S members q_k = z rho^|k - n|; alpha -> 1 members have delta = 1/(a log rho)."""
    fam = solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=1.0, N=39)
    rho = {s.n: s.ratio for s in fam.solutions}
    for s in fam.solutions:
        lu = np.log(s.u)
        assert np.allclose(lu[:s.n], -math.log(s.ratio), atol=1e-13)
        assert np.allclose(lu[s.n:], math.log(s.ratio), atol=1e-13)
        assert s.endpoint_error < 1e-13 and np.max(np.abs(s.riccati_residual)) < 1e-12
    for alpha, tol in ((0.99, 0.01), (1.1, 0.01)):
        a = alpha - 1
        for m in solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=alpha, N=39).solutions:
            assert abs(1.0 / (a * m.delta) - math.log(rho[m.n])) < tol
    assert min(rho.values()) < 1 < max(rho.values())      # ratios from both sides of alpha = 1


def test_smooth_log_spiral_closed_form_and_first_order_convergence():
    pb = G1Problem(0, 0, T0, 1, 0, T1, alpha=1.0, N=10)
    (sm,) = solve_c(pb)
    Th, b = T0 - T1, sm.b
    end = sm.q0 * Th * cmath.exp(1j * T0) * (cmath.exp(b - 1j * Th) - 1) / (b - 1j * Th)
    assert abs(end - 1.0) < 1e-13
    R = sm.points(8001)
    H = [hausdorff(solve(0, 0, T0, 1, 0, T1, alpha=1.0, N=N).chosen.vertices, R) for N in (40, 80, 160)]
    assert 0.95 < fit_rate([40, 80, 160], H) < 1.05


def test_no_smooth_s_log_spiral_and_cli():
    with pytest.raises(DLACError, match="not integrable"):
        solve_s(G1Problem(0, 0, 1.0, 1, 0, 0.5, alpha=1.0, N=39))
    assert main(["solve", "--alpha", "1", "--N", "39", "--theta0", "60", "--theta1", "30"]) == 0
    assert main(["solve", "--alpha", "1", "--N", "39", "--theta0", "60", "--theta1", "30",
                 "--choose", "limit"]) == 2
