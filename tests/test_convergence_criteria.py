"""The convergence of each choice criterion (docs/convergence.md, "By criterion"), at a few N:
explorer.analysis.convergence.criteria_study against pyclothoids' clothoid (alpha = -1) and
explorer.theory's smooth LAC (alpha = -2/3)."""
from __future__ import annotations

import math

import pytest

from explorer.analysis.convergence import criteria_study, monotone
from explorer.theory.limits import fit_rate

NS = (24, 48, 96)


def rates(res, crit):
    return fit_rate([r["N"] for r in res[crit]], [r["H"] for r in res[crit]])


@pytest.mark.parametrize("alpha", [-1.0, -2 / 3])
def test_s_criteria(alpha):
    """S data (40, 20 deg): two_sided converges like 1/N (rate 0.9..1.15), monotonically, N H within
    0.05..0.12; the minimum-energy member does not (H > 3e-2 at every N, rate below 0.2)."""
    if alpha == -1.0:
        pytest.importorskip("pyclothoids")
    res = criteria_study(alpha, math.radians(40), math.radians(20), NS, ("energy", "two_sided"))
    assert res["reference"] == ("pyclothoids" if alpha == -1.0 else "explorer.theory")
    two = res["two_sided"]
    assert all(r["two_sided"] for r in two) and monotone(two)
    assert 0.9 < rates(res, "two_sided") < 1.15
    assert all(0.05 < r["N"] * r["H"] < 0.12 for r in two)
    assert all(r["H"] > 3e-2 for r in res["energy"]) and rates(res, "energy") < 0.2


def test_c_criteria_agree():
    """C data (50, -40 deg), alpha = -1: every criterion picks the member pyclothoids' clothoid is
    1/N from (N H = 0.23, rate 0.97..1.03)."""
    pytest.importorskip("pyclothoids")
    res = criteria_study(-1.0, math.radians(50), math.radians(-40), NS, ("energy", "limit", "two_sided"))
    H = [[r["H"] for r in res[c]] for c in ("energy", "limit", "two_sided")]
    assert H[0] == H[1] == H[2] and monotone(res["energy"])
    assert 0.97 < rates(res, "energy") < 1.03
    assert all(0.2 < r["N"] * r["H"] < 0.26 for r in res["energy"])
