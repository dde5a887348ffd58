"""z near alpha = 1 (issue 28, item 5): an S member whose z (79) over- or underflows float64
carries log_z, computed in logs from (78), and z_note saying why z is not given; the API, the
sweep's table and the JSON agree, and none writes a null for an ok member's number unsaid."""
from __future__ import annotations

import json
import math
from decimal import Decimal, localcontext

import pytest

from explorer.cli import main
from explorer.model.family import Z_NOTE
from explorer.model.problem import G1Problem
from explorer.pipeline.solve import solve
from explorer.pipeline.sweep import sweep_chunk
from kernels import reference as ref

THETA0, THETA1, N = math.radians(60), math.radians(30), 39
ALPHAS = (0.995, 0.9999, 1.0001, 1.01)


def log_z_decimal(fr, n: int, delta: float, alpha: float) -> float:
    """log z from (79) in 50-digit decimals: z = l / sum_k (|k - n| + delta)^p cos(theta_I +
    |k - n| kappa), the powers in decimal exponent range (they overflow float64 here)."""
    kappa, theta_i, _ = ref.s_candidates(fr.theta0, fr.theta1, N, n)
    p = Decimal(1) / (Decimal(repr(alpha)) - 1)
    with localcontext() as ctx:
        ctx.prec = 50
        g = sum((p * (abs(k - n) + Decimal(delta)).ln()).exp()
                * Decimal(math.cos(float(theta_i) + abs(k - n) * float(kappa))) for k in range(N + 1))
        return float(Decimal(fr.ell).ln() - g.ln())


@pytest.mark.parametrize("alpha", ALPHAS)
def test_members_near_alpha_1_carry_log_z_and_say_why_z_is_not_given(alpha):
    fam = solve(0, 0, THETA0, 1.5, 0.5, THETA1, alpha=alpha, N=N)
    ok = [s for s in fam.solutions if s.status == "ok"]
    assert ok and any(s.z is None for s in ok)                  # the case: z beyond float64
    for s in ok:
        assert math.isfinite(s.log_z)
        assert s.log_z == pytest.approx(log_z_decimal(fam.frame, s.n, s.delta, alpha), rel=1e-11, abs=1e-9)
        if s.z is None:
            assert s.z_note == Z_NOTE and abs(s.log_z) > 700      # e^log_z is not a float64
        else:
            assert s.z_note is None and 0 < s.z < math.inf and s.log_z == pytest.approx(math.log(s.z), rel=1e-12)
        d = s.to_dict()
        assert d["log_z"] == s.log_z and (d["z"] is None) == (d["z_note"] is not None)


def test_log_z_is_the_log_of_z_where_z_is_a_float():
    """Away from alpha = 1 (and at 0.99, where some members' z are finite): log_z = log z."""
    seen = 0
    for alpha in (0.99, 0.5, 1.5, 3.0, 1.0):
        for s in solve(0, 0, THETA0, 1, 0, THETA1, alpha=alpha, N=N).solutions:
            if s.z is not None:
                assert s.log_z == pytest.approx(math.log(s.z), rel=1e-12, abs=1e-13)
                seen += 1
    assert seen >= 5


def test_sweep_table_has_the_members_log_z_and_no_unsaid_null():
    pbs = [G1Problem(0, 0, THETA0, 1.5, 0.5, THETA1, a, N) for a in ALPHAS + (0.99, 1.0, 1.5)]
    table = sweep_chunk(pbs, "numpy").to_pydict()
    members = {}
    for i, pb in enumerate(pbs):
        members.update({(i, s.n): s for s in solve(pb.x0, pb.y0, pb.theta0, pb.x1, pb.y1, pb.theta1,
                                                       alpha=pb.alpha, N=N).solutions if s.status == "ok"})
    rows = [i for i, st in enumerate(table["status"]) if st == "ok"]
    assert {(table["problem"][i], table["n"][i]) for i in rows} == set(members)
    notes = 0
    for i in rows:
        s = members[(table["problem"][i], table["n"][i])]
        assert table["log_z"][i] == pytest.approx(s.log_z, rel=1e-12)
        assert (table["z"][i] is None) == (table["z_note"][i] == Z_NOTE) == (s.z is None)
        notes += table["z_note"][i] is not None
        for key in ("q0", "kappa", "energy", "energy_direct", "residual_91", "log_z"):
            assert table[key][i] is not None and math.isfinite(table[key][i]), key
    assert notes >= 4


def test_json_of_ok_members_has_no_null_number_without_a_note(capsys):
    for alpha in ("0.995", "0.9999", "1.0001", "1.01", "1"):
        assert main(["solve", "--alpha", alpha, "--N", str(N), "--theta0", "60", "--theta1", "30", "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["solutions"]
        for s in out["solutions"]:
            assert s["status"] == "ok" and s["log_z"] is not None and s["beta"] is None      # S: no beta
            assert (s["z"] is None) == (s["z_note"] is not None)
            assert (s["delta"] is None) == (alpha == "1") == (s["ratio"] is not None)      # alpha = 1: ratio
            for key in ("n", "kappa", "energy", "energy_direct"):
                assert s[key] is not None, key
