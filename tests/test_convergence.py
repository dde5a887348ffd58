"""dLAC -> LAC: distances, first/second order for C shapes, the limit-consistent S member."""
import json
import math

import numpy as np
import pytest

from explorer import solve
from explorer.pipeline.choose import choose
from explorer.cli import main
from explorer.analysis.convergence import c_study
from explorer.theory.limits import (equal_radius_biarc, fit_rate, hausdorff, limit_member, member_distances,
                                    smooth_s_in_window)
from explorer.model.problem import G1Problem


def test_hausdorff_known_cases():
    seg = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert hausdorff(seg, seg + [0.0, 0.1]) == pytest.approx(0.1, abs=1e-12)
    tent = np.array([[0.0, 0.0], [0.5, 0.2], [1.0, 0.0]])
    assert hausdorff(seg, tent) == pytest.approx(0.2, abs=1e-12)
    # a quarter circle against its chord: the sagitta 1 - cos(pi/4)
    t = np.linspace(0, math.pi / 2, 4001)
    arc = np.stack([np.cos(t), np.sin(t)], -1)
    assert hausdorff(arc, arc[[0, -1]]) == pytest.approx(1 - math.cos(math.pi / 4), abs=1e-8)


def test_c_first_order_and_second_order_with_half_cell_tangents():
    """C: H ~ 1/N to the LAC of the same data, H_shift ~ 1/N^2 to the LAC with tangents
    theta0 + kappa/2, theta1 - kappa/2 (the end segments lie along the tangents)."""
    rows = c_study(-0.5, math.radians(50), math.radians(-40), [40, 80, 160])
    N = [r["N"] for r in rows]
    assert 0.95 < fit_rate(N, [r["H"] for r in rows]) < 1.05
    assert 1.9 < fit_rate(N, [r["H_shift"] for r in rows]) < 2.1
    assert 0.85 < fit_rate(N, [r["b"] for r in rows]) < 1.05


def test_biarc_closes():
    pb = G1Problem(0, 0, math.radians(40), 1, 0, math.radians(20), alpha=-1.0, N=40)
    B = equal_radius_biarc(pb, 2001)
    assert np.hypot(*(B[-1] - [1, 0])) < 1e-12 and np.hypot(*B[0]) < 1e-15
    d0, d1 = B[1] - B[0], B[-1] - B[-2]
    assert math.atan2(d0[1], d0[0]) == pytest.approx(math.radians(40), abs=2e-3)
    assert math.atan2(d1[1], d1[0]) == pytest.approx(math.radians(20), abs=2e-3)


def test_limit_member_is_not_the_minimum_energy_member():
    """S, alpha = -1, N = 160: the member nearest the smooth S-LAC is 2e-3 from it; the
    minimum-energy member is 4e-2 from the LAC but 1.2e-3 from the equal-radius biarc."""
    pb = G1Problem(0, 0, math.radians(40), 1, 0, math.radians(20), alpha=-1.0, N=160)
    fam = solve(0, 0, math.radians(40), 1, 0, math.radians(20), alpha=-1.0, N=160)
    ref = smooth_s_in_window(pb).points(8001)
    d = member_distances(fam, ref)
    i, why = limit_member(fam)
    assert why is None and i == int(np.argmin(d)) and d[i] < 3e-3
    assert i != fam.choice and d[fam.choice] > 1e-2
    assert hausdorff(fam.chosen.vertices, equal_radius_biarc(pb)) < 2e-3
    fam_limit = solve(0, 0, math.radians(40), 1, 0, math.radians(20), alpha=-1.0, N=160, criterion="limit")
    # the limit criterion measures the two-sided S-dLAC too (docs/two_sided_s.md), nearer still
    paper = [k for k, s in enumerate(fam_limit.solutions) if not s.two_sided]
    assert [fam_limit.solutions[k].n for k in paper] == [s.n for s in fam.solutions]
    d_limit = member_distances(fam_limit, ref)
    assert fam_limit.criterion == "limit" and fam_limit.choice == int(np.argmin(d_limit))
    assert fam_limit.chosen.two_sided and d_limit[fam_limit.choice] < d[i]


def test_limit_criterion_without_smooth_lac():
    fam = solve(0, 0, math.radians(40), 1, 0, math.radians(20), alpha=0.5, N=40, criterion="limit")
    assert fam.choice is None and any("not integrable" in n for n in fam.notes)
    assert choose(fam, "energy") is not None


def test_cli_choose(capsys):
    assert main(["solve", "--alpha", "-1", "--N", "80", "--theta0", "40", "--theta1", "20",
                 "--choose", "limit", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["criterion"] == "limit" and out["choice"] is not None
    assert out["choice"] != 0                               # member 0 is the minimum-energy one
    assert main(["solve", "--alpha", "0.5", "--N", "40", "--theta0", "40", "--theta1", "20",
                 "--choose", "limit"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("dlac: error: no limit-consistent member")
    assert main(["solve", "--alpha", "-1", "--N", "20", "--theta0", "40", "--theta1", "20",
                 "--choose", "nearest"]) == 2


def test_s_family_with_no_root_is_empty_not_a_crash():
    """A family whose candidates inside (85) all lack a root of (80) (alpha = 2, N = 20)."""
    fam = solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=2.0, N=20)
    assert fam.solutions == [] and "no feasible S-shaped dLAC" in fam.reason()
