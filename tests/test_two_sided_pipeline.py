"""The two-sided S-dLAC in explorer.solve / solve_problems / the sweep / `dlac solve`
(explorer.pipeline.twosided, docs/two_sided_s.md (97)-(116)), and the inflecting C data.

Independent routes: the brute-force solve_two_sided (every n, a 256-point grid, brentq) for the
batched window solve; pyclothoids' G1Hermite clothoid for the limit at alpha = -1; lacg1.solve_c
(no root: no smooth C-LAC) for the inflection criterion (116); polyline distances by numpy."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import explorer
from explorer.model.problem import G1Problem
from explorer.pipeline.sweep import sweep_chunk
from explorer.theory import two_sided as ts
from explorer.theory import two_sided_batch as tb
from explorer.theory.inflecting import inflects
from explorer.theory.lacg1 import solve_c
from support import hausdorff

TH0 = math.radians(30.0)
STEP = math.radians(0.1)


def band(N, degrees, criterion="energy"):
    pbs = [G1Problem(0, 0, TH0, 1, 0, math.radians(t), -1.0, N) for t in degrees]
    return explorer.solve_problems(pbs, criterion=criterion)


def paper_ok(fam):
    return [s for s in fam.solutions if s.status == "ok" and not s.two_sided]


@pytest.mark.parametrize("N", [20, 39, 40, 80])
def test_band_filled(N):
    """theta0 = 30 deg, theta1 = 25..36 deg by 1 deg, alpha = -1: every problem has a chosen member
    (the paper's family is empty for some of them: 25..36 at N = 20), the two-sided one where the
    paper has none; it meets the G1 data."""
    fams = band(N, np.arange(25.0, 36.5, 1.0))
    empty = [f for f in fams if not paper_ok(f)]
    assert empty, "the band of the paper's family should be there to fill"
    for f in fams:
        c = f.chosen
        assert c is not None and c.status == "ok" and f.reason() is None
        if not paper_ok(f):
            assert c.two_sided and c.kappa > 0 and c.kappa_r > 0 and -math.pi / 2 <= c.theta_i <= 0
        V = c.vertices
        assert np.allclose(V[0], [0, 0], atol=1e-14) and np.allclose(V[-1], [1, 0], atol=1e-12)
        assert abs(math.atan2(*(V[1] - V[0])[::-1]) - TH0) < 1e-12
        assert abs(math.atan2(*(V[-1] - V[-2])[::-1]) - f.problem.theta1) < 1e-12


def jumps(fams):
    """(Hausdorff distance, |energy difference|) of the chosen members of consecutive steps."""
    ch = [f.chosen for f in fams]
    return (np.array([hausdorff(a.vertices, b.vertices) for a, b in zip(ch[:-1], ch[1:])]),
            np.abs(np.diff([c.energy for c in ch])))


@pytest.mark.parametrize("N", [20, 39, 40, 80])
def test_continuous_through_symmetry(N):
    """theta1 = 29.5..30.5 deg by 0.1 deg: the chosen member moves by less than 0.5 x the step in
    radians (measured <= 0.15 x) and its energy by less than 0.01 (measured <= 0.005), and it keeps
    kappa_R = kappa_L at theta1 = theta0 (n = N/2, or N = 2n + 1's smaller mirror)."""
    deg = np.round(np.arange(29.5, 30.55, 0.1), 6)
    fams = band(N, deg)
    dV, dE = jumps(fams)
    assert dV.max() < 0.5 * STEP and dE.max() < 1e-2
    mid = fams[int(np.flatnonzero(deg == 30.0)[0])].chosen
    assert mid.two_sided
    if N % 2 == 0:
        assert mid.n == N // 2 and mid.kappa_r == pytest.approx(mid.kappa, rel=1e-9)


def edges(fams):
    """Indices i where the paper's family changes between empty and not (i, i + 1)."""
    empty = np.array([not paper_ok(f) for f in fams])
    return np.flatnonzero(empty[1:] != empty[:-1])


@pytest.mark.parametrize("N", [20, 40, 80])
def test_continuous_across_old_band_edges(N):
    """Across each edge of the old band (0.1 deg steps around it), the chosen member and its
    energy move like within the band: at the edge the paper's new members have delta -> 0 and an
    energy (89) above the two-sided one's (110), so the chosen member stays two-sided there."""
    deg = np.round(np.arange(22.0, 39.0, 0.1), 6)
    coarse = band(N, deg)
    cut = edges(coarse)
    assert len(cut) >= 2
    for i in cut:
        local = coarse[i - 3:i + 5]
        dV, dE = jumps(local)
        assert dV.max() < 0.5 * STEP and dE.max() < 1e-2, (N, deg[i], dV, dE)
        assert all(f.chosen.two_sided for f in local)


def test_two_sided_criterion_continuous():
    """criterion="two_sided" takes the (112) member everywhere it exists (theta1 = 20..40 deg by
    0.1 deg, N = 40): consecutive members differ by < 0.5 x the step, or, where (112) changes n, by
    < 0.6 / N^2 (docs/two_sided_s.md: 0.42 / N^2 measured); the energy moves < 0.01."""
    N = 40
    fams = band(N, np.round(np.arange(20.0, 40.05, 0.1), 6), "two_sided")
    ch = [f.chosen for f in fams]
    assert all(c.two_sided for c in ch)
    dV, dE = jumps(fams)
    switch = np.array([a.n != b.n for a, b in zip(ch[:-1], ch[1:])])
    assert switch.any() and np.all(dV[~switch] < 0.5 * STEP) and np.all(dV[switch] < 0.6 / N ** 2)
    assert dE.max() < 1e-2


@pytest.mark.parametrize("t1", [28.0, 30.0, 33.0])
def test_converges_to_clothoid(t1):
    """The two-sided member (criterion="two_sided") of explorer.solve against pyclothoids'
    G1Hermite clothoid, N = 20, 40, 80, 160: the distance falls at every doubling, like 1/N (N d
    within 0.05..0.12).  (The energy choice takes the paper's member again where its energy is
    less, e.g. theta1 = 33 deg from N = 80 on: that member heads to the biarc, issue 26 item 3.)"""
    clothoids = pytest.importorskip("pyclothoids")
    c = clothoids.Clothoid.G1Hermite(0, 0, TH0, 1, 0, math.radians(t1))
    W = np.stack(c.SampleXY(3000), 1)
    Ns = np.array([20, 40, 80, 160])
    d = []
    for N in Ns:
        ch = explorer.solve(0, 0, TH0, 1, 0, math.radians(t1), alpha=-1, N=int(N), criterion="two_sided").chosen
        assert ch.two_sided
        d.append(hausdorff(ch.vertices, W))
    d = np.array(d)
    assert np.all(np.diff(d) < 0) and np.all((0.05 < Ns * d) & (Ns * d < 0.12)), Ns * d


def test_batch_equals_brute_force():
    """chosen_members (a window of n, 32-point grid, Illinois) = the (112) member of the
    brute-force solve over every n (256-point grid, brentq), random S data and alpha."""
    rng = np.random.default_rng(11)
    t0, t1 = np.radians(rng.uniform(3, 85, 24)), np.radians(rng.uniform(3, 85, 24))
    al = rng.choice([-3.0, -1.0, -2 / 3, -0.3, 2.0], 24)
    N = rng.integers(4, 44, 24)
    out = tb.chosen_members(t0, t1, N, al)
    found = 0
    for i in range(24):
        ms = [m for m in ts.solve_two_sided(t0[i], t1[i], al[i], int(N[i])) if m.status == "ok"]
        assert bool(out["found"][i]) == bool(ms)
        if ms:
            found += 1
            assert out["n"][i] == ms[0].n and abs(out["theta_i"][i] - ms[0].theta_i) < 1e-11
            assert out["energy"][i] == pytest.approx(ms[0].energy, rel=1e-7)
    assert found >= 18


def test_backends_agree(backend):
    """The two-sided rows are computed on the host: every backend gives the numpy vertices."""
    pbs = [G1Problem(0, 0, TH0, 1, 0, math.radians(t), -1.0, 40) for t in (27.0, 30.0, 33.0)]
    ref = explorer.solve_problems(pbs)
    got = explorer.solve_problems(pbs, backend=backend)
    for a, b in zip(ref, got):
        assert b.chosen.two_sided and np.array_equal(a.chosen.vertices, b.chosen.vertices)


def test_sweep_rows_two_sided():
    """The sweep's rows: a two-sided row per band problem, chosen, with kappa_r and delta_r."""
    pbs = [G1Problem(0, 0, TH0, 1, 0, math.radians(t), -1.0, 40) for t in (24.0, 30.0, 31.0)]
    T = sweep_chunk(pbs, "numpy", two_sided="auto").to_pydict()
    rows = [i for i in range(len(T["problem"])) if T["two_sided"][i]]
    assert sorted(T["problem"][i] for i in rows) == [0, 1, 2]
    for i in rows:
        assert T["chosen"][i] and T["status"][i] == "ok" and T["shape"][i] == "S"
        assert T["kappa_r"][i] > 0 and T["delta_r"][i] > 0 and T["reason"][i] is None
    assert all(T["kappa_r"][i] is None for i in range(len(T["problem"])) if not T["two_sided"][i])


# ---------------------------------------------------------------------------------------------
# inflecting C data
# ---------------------------------------------------------------------------------------------

def test_inflects_is_no_smooth_c():
    """(116) against lacg1.solve_c: inflects exactly where no smooth C-LAC solves the data (random
    C data, several alpha; both classes present)."""
    rng = np.random.default_rng(5)
    seen = {True: 0, False: 0}
    for _ in range(60):
        alpha = float(rng.choice([-3.0, -1.0, -2 / 3, -0.3, 2.0, 0.5]))
        pb = G1Problem(0, 0, math.radians(rng.uniform(2, 110)), 1, 0, -math.radians(rng.uniform(1, 110)), alpha, 10)
        fr = pb.frame()
        assert fr.shape == "C"
        got = bool(inflects(fr.theta0, fr.theta1, alpha)[0])
        assert got == (not solve_c(pb)), (alpha, fr.theta0, fr.theta1)
        seen[got] += 1
    assert min(seen.values()) >= 10


def test_inflecting_c_named():
    """explorer.solve(0, 0, 70 deg, 1, 0, -10 deg, alpha=-1, N=192): the C member has status
    inflecting (it stays 8.8e-2 from the clothoid), the family's note says why, and the chosen
    member is the two-sided S-dLAC, within 1e-3 of pyclothoids' clothoid."""
    clothoids = pytest.importorskip("pyclothoids")
    th0, th1 = math.radians(70), math.radians(-10)
    fam = explorer.solve(0, 0, th0, 1, 0, th1, alpha=-1, N=192)
    C = [s for s in fam.solutions if s.shape == "C"]
    assert C and all(s.status == "inflecting" for s in C)
    assert fam.chosen.two_sided and fam.chosen.shape == "S" and fam.reason() is None
    assert any("inflects" in n for n in fam.notes)
    W = np.stack(clothoids.Clothoid.G1Hermite(0, 0, th0, 1, 0, th1).SampleXY(3000), 1)
    assert hausdorff(C[0].vertices, W) > 5e-2
    assert hausdorff(fam.chosen.vertices, W) < 1e-3
    assert fam.to_dict()["solutions"][0]["status"] == "inflecting"


def test_inflecting_c_sweep_and_cli():
    """The sweep names the inflecting C row (status and reason); `dlac solve` prints it."""
    pbs = [G1Problem(0, 0, math.radians(70), 1, 0, math.radians(-10), -1.0, 40),
           G1Problem(0, 0, math.radians(60), 1, 0, math.radians(-30), -1.0, 40)]
    T = sweep_chunk(pbs, "numpy", two_sided="auto").to_pydict()
    rows = list(zip(T["problem"], T["shape"], T["status"], T["chosen"], T["reason"], T["two_sided"]))
    assert [r[2:5] for r in rows if r[0] == 0 and r[1] == "C"] == [("inflecting", False, rows[0][4])]
    assert "inflects" in rows[0][4]
    assert [r[3] for r in rows if r[0] == 0 and r[5]] == [True]
    assert [r[2] for r in rows if r[0] == 1] == ["ok"]                     # an ordinary C problem
    r = subprocess.run([sys.executable, "-m", "explorer", "solve", "--alpha", "-1", "--N", "40", "--theta0", "70",
                        "--theta1", "-10"], capture_output=True, text=True)
    assert r.returncode == 0 and "inflecting" in r.stdout and "two-sided" in r.stdout


# ---------------------------------------------------------------------------------------------
# the API's choice and reason are the CLI's
# ---------------------------------------------------------------------------------------------

def test_api_limit_reason_is_cli():
    """criterion="limit" at alpha = 0.5 (no smooth S-LAC): the API chooses none and reason() names
    why, the same line `dlac solve --choose limit` exits 2 with."""
    fam = explorer.solve(0, 0, math.radians(40), 1, 0, math.radians(20), alpha=0.5, N=80, criterion="limit")
    assert sum(s.status == "ok" for s in fam.solutions) == 7 and fam.choice is None
    why = fam.reason()
    assert why and "no limit-consistent member" in why and fam.to_dict()["reason"] == why
    r = subprocess.run([sys.executable, "-m", "explorer", "solve", "--alpha", "0.5", "--N", "80", "--theta0", "40",
                        "--theta1", "20", "--choose", "limit", "--json"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.strip().splitlines()[-1].endswith(why)
    ok = explorer.solve(0, 0, math.radians(40), 1, 0, math.radians(20), alpha=0.5, N=80)
    assert ok.choice is not None and ok.reason() is None
    r = subprocess.run([sys.executable, "-m", "explorer", "solve", "--alpha", "0.5", "--N", "80", "--theta0", "40",
                        "--theta1", "20", "--json"], capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout)["choice"] == ok.choice


def test_render_legend_names_them():
    """The curve panel's legend (what `dlac render` and `dlac solve --render` draw) names the
    two-sided member and the inflecting C members (dashed)."""
    from explorer.figure.curve_panel import _legend_rows, feasible, flagged
    fam = explorer.solve(0, 0, math.radians(70), 1, 0, math.radians(-10), alpha=-1, N=40)
    rows = [label for _, label, _ in _legend_rows(fam, feasible(fam), None)]
    assert rows[0].startswith("two-sided n = ") and flagged(fam) == [0]
    assert any("smooth LAC inflects" in r for r in rows) and not any("(83)/(84)" in r for r in rows)


@pytest.mark.parametrize("p", [-0.999, -0.5, -0.2, 0.5, 3.0, 64.0])
def test_branch_series_is_gauss_jacobi(p):
    """(118), the power series of I(P) that (116) uses (no scipy on the solve's path), against
    lacg1.s_branch's Gauss-Jacobi quadrature, P up to 4 pi: relative 1e-8 (measured: <= 5.4e-12 up to
    P = 2 pi, 2e-9 at P = 4 pi and p = 64, where the series' terms cancel)."""
    from explorer.theory.inflecting import branch_integral
    from explorer.theory.lacg1 import s_branch
    P = np.array([1e-3, 0.3, 1.0, 2.5, math.pi, 6.0, 4 * math.pi])
    a, b = branch_integral(P, p), s_branch(P, p)
    assert np.all(np.abs(a - b) <= 1e-8 * np.abs(b))


# ---- near alpha = 0 and alpha = 1 (docs/two_sided_s.md (119)-(129)) and the window's probe (113') ----

@pytest.mark.parametrize("alpha", [-5e-4, -1e-5])
@pytest.mark.parametrize("N", [20, 40, 80])
def test_band_filled_near_zero(alpha, N):
    """Below the old edge alpha = -1e-3: explorer.solve (criterion two_sided) has an ok two-sided member
    at every theta1 in 25..35 deg (theta0 = 30 deg), and it moves continuously: the curve lies within
    O(eps) of the chord ((125): theta_I ~ -eps theta), a step of 1 deg moves it by < 0.6 eps x step."""
    eps = alpha / (alpha - 1)
    sols = [explorer.solve(0, 0, TH0, 1, 0, math.radians(d), alpha=alpha, N=N, criterion="two_sided").chosen
            for d in np.arange(25.0, 35.01, 1.0)]
    assert all(s is not None and s.two_sided and s.status == "ok" for s in sols)
    moves = [hausdorff(a.vertices, b.vertices) for a, b in zip(sols[:-1], sols[1:])]
    assert max(moves) < 0.6 * eps * math.radians(1.0)
    assert all(-2 * eps * TH0 < s.theta_i < 0 for s in sols)


def test_rows_near_one_are_finite():
    """Above the old edge alpha = 1 + 1/64: the two-sided rows of a small-turning S datum (theta = 0.1 deg,
    where the smooth S-LAC of (111) exists, (125)) at alpha = 1.01 are ok with finite energy, z and
    q0 > 0 (the family drops the member: its inner vertices coincide in float64, segments ~1e-192 of
    the chord, docs/two_sided_s.md "What remains")."""
    from explorer.model.problems import Problems
    from explorer.pipeline import twosided
    pbs = [G1Problem(0, 0, math.radians(0.1), 1, 0, math.radians(0.1), 1.01, N) for N in (160, 320)]
    P = Problems.from_list(pbs)
    r = twosided.two_sided_rows(P, P.frames(), np.arange(len(pbs)))
    assert list(r["problem"]) == [0, 1] and np.all(r["status"] == 0)
    assert np.all(np.isfinite(r["energy"])) and np.all(r["z"] > 0) and np.all(r["q0"] > 0)
    assert np.all(np.abs(r["energy"] - r["energy_direct"]) < 1e-9 * r["energy"])


def test_inflects_near_one_has_no_overflow():
    """(127): (116) at p = 1000 (alpha = 1.001) with I scaled by P^-(p+1); the scaled series equals the
    plain one over P^(p+1) where both are finite."""
    from explorer.theory.inflecting import branch_integral
    P = np.array([0.3, 1.0, 2.5])
    for p in (-0.999, 0.5, 3.0):
        assert np.allclose(branch_integral(P, p, scaled=True) * P ** (p + 1), branch_integral(P, p), rtol=1e-13, atol=0)
    with np.errstate(all="raise"):
        out = inflects(np.radians([40.0, 50.0]), np.radians([-5.0, 10.0]), 1.001)
    assert out.dtype == bool


def test_window_matches_brute_force_two_groups():
    """A datum whose admissible members lie in two groups of n (theta_I at -pi/2, alpha = 4): the
    window solve (113), (113'), (113'') picks the brute force's n (every n, 256 points, brentq)."""
    th0, th1 = 1.520929, 0.661813                               # 87.14, 37.92 deg
    best = [m for m in ts.solve_two_sided(th0, th1, 4.0, 80) if m.status == "ok"][0]
    m = tb.chosen_members(np.array([th0]), np.array([th1]), np.array([80]), np.array([4.0]))
    assert m["found"][0] and m["n"][0] == best.n and abs(m["theta_i"][0] - best.theta_i) < 1e-11


@pytest.mark.parametrize("alpha", [-1.388601793789172e-156, -1e-13, -1e-9])
def test_alpha_within_float_reach_of_zero_is_alpha_zero(alpha):
    """alpha in [ALPHA_BELOW, 0) (theory/inflecting.py: p = 1/(alpha - 1) within ~1e-9 of -1, where the
    two-sided member degenerates or p rounds to -1) is alpha = 0: no smooth S-LAC, no two-sided row,
    no inflecting status, and no warning (a data case the fuzz found: (118) and (109) divided by 1 + p = 0)."""
    import warnings

    from explorer.theory.inflecting import ALPHA_BELOW, has_smooth_s
    from explorer.theory.two_sided import delta_star
    assert ALPHA_BELOW <= alpha < 0 and not has_smooth_s(alpha) and has_smooth_s(2 * ALPHA_BELOW)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = explorer.solve(0.0, 0.0, 0.0, 0.0, 1.0, 2.0, alpha=alpha, N=2)        # C data (the fuzz's case)
        s = explorer.solve(0.0, 0.0, math.radians(30), 1.0, 0.0, math.radians(30), alpha=alpha, N=20)
    assert c.shape == "C" and all(m.status != "inflecting" for m in c.solutions)
    assert s.shape == "S" and s.chosen is None and "n_equals_N_over_2" in s.reason()
    if 1.0 + 1.0 / (alpha - 1.0) == 0.0:
        with pytest.raises(explorer.InputError, match="offset rule"):
            delta_star(alpha)


def _floor_problems():
    """S and C problems over alpha and N, the drag of `dlac view`'s bench, the band (no paper
    member) and inflecting C data: 168 problems."""
    rng = np.random.default_rng(30)
    pbs = [G1Problem(0.0, 0.0, math.radians(60), 1.0, 0.0, math.radians(15 + 4 * k), -2 / 3, 120) for k in range(6)]
    pbs += [G1Problem(0, 0, TH0, 1, 0, math.radians(t), -1.0, 40) for t in (24.0, 27.0, 30.0, 33.0)]
    pbs += [G1Problem(0, 0, math.radians(70), 1, 0, math.radians(-10), -1.0, 60)]
    for N in (20, 39, 80):
        for alpha in (-3.0, -1.0, -2 / 3, -0.4, 1.5, 3.0):
            for _ in range(8):
                t0, t1 = rng.uniform(-85, 85, 2)
                pbs.append(G1Problem(0.0, 0.0, math.radians(t0), 1.0, 0.0, math.radians(t1), alpha, N))
    pbs += [G1Problem(0, 0, math.radians(t0), 1, 0, math.radians(t1), 1.02, 30) for t0, t1 in ((10, 20), (40, 35), (5, 60))]
    return pbs


def test_excess_floor_bounds_every_two_sided_row():
    """(180): every two-sided row (two_sided="always", S and inflecting C data) has (110) - 2N
    above the floor, and the floor is a positive number where it is claimed."""
    from explorer.model import forms
    from explorer.pipeline.solve import solve_batch
    pbs = _floor_problems()
    b = solve_batch(pbs, "numpy", two_sided="always")
    r = b.rows
    two = np.flatnonzero(r["two_sided"] == 1)
    assert len(two) > 60
    i = r["problem"][two]
    N = np.array([pb.N for pb in pbs])[i]
    alpha = np.array([pb.alpha for pb in pbs])[i]
    floor = tb.excess_floor(N, alpha)
    assert np.all(np.isfinite(floor) & (floor > 0.99))
    key = forms.choice_key(r["excess"][two], r["energy"][two])
    ok = np.isfinite(key)
    assert ok.sum() > 60
    assert np.all(key[ok] >= floor[ok])
    assert tb.excess_floor(np.array([40]), np.array([1.0 + 1e-7]))[0] == -np.inf    # delta_bar beyond 1e3: no floor


def test_auto_skips_only_the_rows_it_would_drop(backend, monkeypatch):
    """solve_batch(two_sided="auto") with the floor (180) gives the rows, bit for bit, of the
    rows solved for every smooth S problem and then dropped by keep_least_energy (the solve
    before the floor), and the same families; the drag's two-sided rows are not solved."""
    from explorer.pipeline import twosided
    from explorer.pipeline.solve import solve_batch
    pbs = _floor_problems()
    seen = []
    real = twosided.may_win
    monkeypatch.setattr(twosided, "may_win", lambda p, rows, S: seen.append((rows, real(p, rows, S))) or seen[-1][1])
    fast = solve_batch(pbs, backend, two_sided="auto")
    fast_fams = explorer.solve_problems(pbs, backend=backend)
    monkeypatch.setattr(twosided, "may_win", lambda p, rows, S: rows)
    full = solve_batch(pbs, backend, two_sided="auto")
    full_fams = explorer.solve_problems(pbs, backend=backend)
    rows, kept = seen[0]
    assert 0 < len(kept) < len(rows) - 30                 # most are skipped, the band's are solved
    assert not set(range(6)) & set(kept.tolist())         # the drag's
    assert set(range(6, 10)) <= set(kept.tolist())        # the band's (no paper member)
    assert fast.rows.keys() == full.rows.keys()
    for k in fast.rows:
        assert np.array_equal(fast.rows[k], full.rows[k], equal_nan=fast.rows[k].dtype.kind == "f"), k
    assert np.array_equal(fast.chosen, full.chosen)
    for a, b in zip(fast_fams, full_fams):
        assert a.choice == b.choice and len(a.solutions) == len(b.solutions) and a.rejected == b.rejected
        for s, t in zip(a.solutions, b.solutions):
            assert (s.n, s.delta, s.energy, s.two_sided) == (t.n, t.delta, t.energy, t.two_sided)
            assert np.array_equal(s.vertices, t.vertices)
