"""Continuity at alpha = 1: the families at alpha = 1 +- eps (eps = 1e-9 .. 1e-2) are those of
the discrete log spiral (explorer.theory.logspiral, alpha = 1) with errors O(eps), on every backend.

At alpha = 1 the S members are q_k = z u^|k - n| with u = q_{n+1}/q_n on both sides of 1; a
member with u < 1 is the limit of alpha -> 1- (a < 0) and one with u > 1 of alpha -> 1+
(delta = 1/(a log u) + O(1) > 0), C members are q_k = q_0 beta^(k/N).  There is no delta at
alpha = 1: the members are compared by n, by log(q_{k+1}/q_k), by the vertices and by
1/(a delta) -> log u (C: log beta), and the energies by their a^2 terms: (89) - 2N and (87) - 2N
(both without cancellation, kernels.reference.s_energy_excess and energy_excess_from_q) over
a^2 tend to the log spiral's energy - 2N (closed form) and energy_direct - 2N (the sum over its
u_k).  Every error is measured in units of (N + 1)^2 (1 + log(u)^2) |a|: it stays below a fixed
constant from eps = 1e-2 down to 1e-9, i.e. it shrinks like eps (measured: 0.002 - 0.08).
"""
from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from explorer.cli import main
from explorer.model.family import Z_NOTE
from explorer.model.problem import G1Problem, alpha_text
from explorer.pipeline.solve import solve, solve_problems
from explorer.model.problems import Problems
from explorer.pipeline.candidates import s_candidates
from explorer.pipeline.sweep import sweep_chunk
from kernels import FLOAT32_TOLERANCE
from kernels import reference as ref
from explorer.model import forms

EPS = (1e-9, 1e-7, 1e-5, 1e-3, 1e-2)
UNIT = 0.5                 # the bound on every error in units of (N + 1)^2 (1 + b^2) |a|


def _problems(count=40, seed=11):
    """S and C problems (count each) on random chords in the world frame."""
    rng = np.random.default_rng(seed)
    out = []
    for shape in "SC":
        for _ in range(count):
            t0, t1 = rng.uniform(0.05, 1.45, 2)
            x0, y0 = rng.uniform(-2, 2, 2)
            ang, length = rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 5.0)
            out.append((float(x0), float(y0), float(ang + t0), float(x0 + length * math.cos(ang)),
                        float(y0 + length * math.sin(ang)), float(ang + (t1 if shape == "S" else -t1)),
                        int(rng.choice((5, 9, 17, 39)))))
    return out


BASE = _problems()


def _at(alpha, base=BASE):
    return [G1Problem(*b[:6], alpha, b[6]) for b in base]


def _solve_quiet(problems, backend):
    """solve_problems with every RuntimeWarning an error (none may occur near alpha = 1)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        return solve_problems(problems, backend=backend)


@pytest.fixture(scope="module")
def spiral():
    fams = solve_problems(_at(1.0))
    assert sum(len(f.solutions) for f in fams) > 120
    return fams


def _log_ratio(s1, N):
    """b: log u of an S member of alpha = 1, log(beta)/N of a C member (log(q_{k+1}/q_k))."""
    return math.log(s1.ratio) if s1.ratio is not None else math.log(s1.beta) / N


def _side(fam1, a):
    """The alpha = 1 members that alpha = 1 + a continues: u < 1 for a < 0, u > 1 for a > 0 (S)."""
    if fam1.shape == "C":
        return list(fam1.solutions)
    return [s for s in fam1.solutions if (s.ratio > 1.0) == (a > 0)]


def _non_finite(fam) -> set:
    """The n of the family's S candidates rejected as non_finite (float64 resolution)."""
    return {r.n for r in fam.rejected if r.status == "non_finite"}


def test_spiral_energy_closed_form_equals_direct_sum(spiral):
    """alpha = 1: energy (2N + 2 N b^2, C: 2N + 2 b^2 / N) and energy_direct (2N + 2 sum (log u_k)^2
    over the vertices) agree, as (89) and (87) do for alpha != 1."""
    for fam in spiral:
        for s in fam.solutions:
            assert s.energy_direct == pytest.approx(s.energy, rel=1e-12, abs=1e-12)
            assert s.energy > 2 * fam.problem.N
            assert np.min(s.q) > 1e-300 * fam.frame.ell


@pytest.mark.parametrize("sign", [-1, 1], ids=["below", "above"])
@pytest.mark.parametrize("eps", EPS)
def test_family_converges_to_the_log_spiral(backend, spiral, eps, sign):
    alpha = 1.0 + sign * eps
    a = alpha - 1.0                                    # the a the solver uses (1 + eps rounds)
    fams = _solve_quiet(_at(alpha), backend)
    worst = dict(log_u=0.0, vertices=0.0, ratio=0.0, e89=0.0, e87=0.0)
    members = 0
    for fam1, fam in zip(spiral, fams):
        N, ell = fam.problem.N, fam.frame.ell
        side = _side(fam1, a)
        sols, lost = fam.solutions, set()
        if fam.shape == "S":
            # a member with a segment within a few ulps of its vertices' coordinates is non_finite
            # (explorer.pipeline.solve.collapsed_rows): where only one side has it, it is not compared
            lost = _non_finite(fam) | _non_finite(fam1)
            sols, side = [s for s in sols if s.n not in lost], [s for s in side if s.n not in lost]
            assert [s.n for s in sols] == [s.n for s in side], fam.problem
        else:
            assert len(fam.solutions) == len(side) == 1, fam.problem
        assert all(s.status == "ok" for s in fam.solutions)
        for s1, s in zip(side, sols):
            members += 1
            b = _log_ratio(s1, N)
            unit = (N + 1) ** 2 * (1.0 + b * b) * abs(a)
            assert np.min(s.q) > 1e-300 * ell
            worst["log_u"] = max(worst["log_u"], np.max(np.abs(np.log(s.u) - np.log(s1.u))) / unit)
            worst["vertices"] = max(worst["vertices"], np.max(np.abs(s.vertices - s1.vertices)) / ell / unit)
            if s.delta is not None:
                # (78): q_{k+1}/q_k = ((j_{k+1} + delta)/(j_k + delta))^(1/a), and 1/(a delta) -> log u
                k = np.arange(N)
                j = np.abs(k - s.n).astype(float)
                lu = np.where(k < s.n, -np.log1p(1.0 / (j - 1.0 + s.delta)), np.log1p(1.0 / (j + s.delta))) / a
                assert np.max(np.abs(np.log(s.u) - lu)) < 1e-11 * (1.0 + abs(b) * N)
                worst["ratio"] = max(worst["ratio"], abs(1.0 / (a * s.delta) - b) / unit)
                x89 = ref.s_energy_excess(s.delta, s.n, N)
            else:
                worst["ratio"] = max(worst["ratio"], abs(math.log(s.beta) / N - b) / unit)
                x89 = forms.c_energy_excess(a * math.log(s.beta), N)
            e1, d1 = s1.energy - 2 * N, s1.energy_direct - 2 * N
            worst["e89"] = max(worst["e89"], abs(x89 / a ** 2 - e1) / e1 / unit)
            worst["e87"] = max(worst["e87"], abs(forms.energy_excess_from_q(s.q, a) / a ** 2 - d1) / d1 / unit)
        # the choice: the minimum energy among the members continued from this side
        if side and (fam.shape == "C" or fam.chosen.n not in lost):
            best = min(side, key=lambda m: m.energy)
            assert (fam.chosen.n, fam.chosen.shape) == (best.n, best.shape), fam.problem
    assert members > 60
    assert max(worst.values()) < UNIT, worst


@pytest.mark.parametrize("alpha", (1 - 1e-9, 1 - 1e-6, 1 + 1e-6, 1 + 1e-3))
def test_c_grid_near_alpha_1(backend, alpha):
    """A C problem whose sine at k = 5 is 0 (no trusted root bound: the grid of c_bracket_roots,
    on the scale |a| in s near alpha = 1, reference.c_grid_step): its root log beta tends to
    the log spiral's."""
    t0, N = 0.5, 13
    t1 = t0 - N * (t0 / 5)
    fr = G1Problem(0, 0, t0, 1, 0, t1, alpha, N).frame()
    kappa = (fr.theta0 - fr.theta1) / N
    assert ref.c_root_bound(np.array([N]), np.array([fr.theta0]), np.array([kappa]),
                            np.array([alpha - 1.0]))[0] >= ref.ROOT_BOUND_UNKNOWN
    (s1,) = solve(0, 0, t0, 1, 0, t1, alpha=1.0, N=N).solutions
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        (s,) = solve(0, 0, t0, 1, 0, t1, alpha=alpha, N=N, backend=backend).solutions
    b = math.log(s1.beta)
    assert abs(math.log(s.beta) - b) < 0.5 * (1 + b * b) * abs(alpha - 1.0)      # measured 0.03
    assert np.max(np.abs(s.vertices - s1.vertices)) < 0.5 * (N + 1) * abs(alpha - 1.0)


@pytest.mark.parametrize("eps", (1e-7, 1e-3))
def test_fused_ops_near_alpha_1(backend, numpy_backend, eps):
    """The fused s_solve and c_solve (vector kernels on OpenCL CPU drivers, which hand |1/a| >
    P_BIG to the scalar kernels) against the reference at alpha = 1 +- eps, and sweep rows
    (s_solve) against solve(): the same roots, statuses, q0; z out of the float range."""
    probs = _at(1.0 - eps)[:40] + _at(1.0 + eps)[:40] + _at(1.0 - eps)[40:] + _at(1.0 + eps)[40:]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        table = sweep_chunk(probs, backend)
        fams = solve_problems(probs, backend=backend)
    st = np.array(table.column("status").to_pylist())
    prob = np.array(table.column("problem").to_pylist())
    ok = st == "ok"
    assert [int(np.sum(ok & (prob == i))) for i in range(len(probs))] == \
        [sum(s.status == "ok" for s in f.solutions) for f in fams]
    q0 = np.array(table.column("q0").to_pylist(), float)[ok]
    np.testing.assert_allclose(q0, [s.q[0] for f in fams for s in f.solutions if s.status == "ok"], rtol=1e-9)
    chosen = np.array(table.column("chosen").to_pylist())
    first = [int(np.nonzero(chosen & (prob == i))[0][0]) if f.choice is not None else None for i, f in enumerate(fams)]
    assert [int(np.sum(ok[:c] & (prob[:c] == i))) if c is not None else None       # its rank among the ok rows
            for i, c in enumerate(first)] == [f.choice for f in fams]
    s_ok = ok & (np.array(table.column("shape").to_pylist()) == "S")
    z = np.array(table.column("z").to_pylist(), object)[s_ok]
    note = np.array(table.column("z_note").to_pylist(), object)[s_ok]
    assert all(v is None for v in z) and all(v == Z_NOTE for v in note)    # z = l rho^-p / g beyond float64
    assert np.all(np.isfinite(np.array(table.column("log_z").to_pylist(), float)[s_ok]))

    # the fused ops on the unit chord
    P = Problems.from_list(probs)
    frames = P.frames()
    c = s_candidates(P, frames, np.flatnonzero(frames.is_s), every_n=True)
    c = c.take(np.nonzero(c.status == 0)[0])
    args = (c.n, c.N, c.theta_i, c.kappa, c.p, np.ones(len(c)), c.status)
    r, o = numpy_backend.s_solve(*args), backend.s_solve(*args)
    assert np.array_equal(r[0], o[0]) and np.array_equal(r[5], o[5])
    assert r[0].sum() > 60
    fin = np.isfinite(r[1])
    np.testing.assert_allclose(o[1][fin], r[1][fin], rtol=1e-11)
    np.testing.assert_allclose(o[4][fin], r[4][fin], rtol=1e-14)              # (89) = 2N + O(a^2)
    good = r[5] == 0
    np.testing.assert_allclose(o[6][good], r[6][good], rtol=1e-14)            # (87)
    assert np.array_equal(np.isinf(o[3][fin]), np.isinf(r[3][fin]))
    C = [p for p in probs if p.frame().shape == "C"]
    fr = [p.frame() for p in C]
    N = np.array([p.N for p in C])
    cargs = (N, np.array([f.theta0 for f in fr]), np.array([(f.theta0 - f.theta1) / p.N for f, p in zip(fr, C)]),
             np.array([p.a for p in C]), np.ones(len(C)))
    rc, oc = numpy_backend.c_solve(*cargs), backend.c_solve(*cargs)
    assert np.array_equal(rc[0], oc[0]) and np.array_equal(rc[7], oc[7])
    fin = np.isfinite(rc[1])
    np.testing.assert_allclose(oc[1][fin], rc[1][fin], rtol=1e-10)            # s = a log beta ~ a
    for i in (2, 3, 4):                                                      # beta, q0, energy
        np.testing.assert_allclose(oc[i][fin], rc[i][fin], rtol=1e-10)
    np.testing.assert_allclose(oc[8], rc[8], atol=1e-10)                      # vertices


@pytest.mark.parametrize("eps", (1e-9, 1e-5, 1e-2))
def test_float32_near_alpha_1(backend32, eps):
    """float32 at alpha = 1 +- eps: the float64 families' members, delta within
    FLOAT32_TOLERANCE, the shape (log u_k, vertices) to ~1e-4 (measured 5e-5, 5e-6)."""
    probs = _at(1.0 - eps) + _at(1.0 + eps)
    ref64 = solve_problems(probs)
    fams = _solve_quiet(probs, backend32)
    for a, b in zip(ref64, fams):
        assert [(s.n, s.status) for s in a.solutions] == [(s.n, s.status) for s in b.solutions], a.problem
        assert a.choice == b.choice
        for x, y in zip(a.solutions, b.solutions):
            if x.delta is not None:
                assert y.delta == pytest.approx(x.delta, rel=FLOAT32_TOLERANCE["delta"])
            else:
                assert y.beta == pytest.approx(x.beta, rel=FLOAT32_TOLERANCE["delta"])
            assert np.max(np.abs(np.log(x.u) - np.log(y.u))) < 1e-3
            assert np.max(np.abs(x.vertices - y.vertices)) < 1e-4 * a.frame.ell


def test_cli_alpha_0999_and_1_000000001(capsys, recwarn):
    """The reported case: alpha = 0.999 (N = 39, 60 / 30 deg) has the members n = 23, 24, 25
    of the alpha = 1 family with u < 1 (delta ~ 1/(a log u)); n = 26 (theta_I = 0 to rounding)
    has a root delta ~ 1e-5 whose inflection edge would be e^11500 times its neighbours: non_finite.
    alpha = 1.000000001 is printed as given, and the JSON holds z = null with its log."""
    assert main(["solve", "--alpha", "0.999", "--N", "39", "--theta0", "60", "--theta1", "30", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [s["n"] for s in out["solutions"]] == [23, 24, 25]
    spiral = {s.n: s for s in solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=1.0, N=39).solutions}
    for s in out["solutions"]:
        assert s["z"] is None and s["log_z"] > 8000
        b = math.log(spiral[s["n"]].ratio)
        assert 1.0 / ((0.999 - 1.0) * s["delta"]) == pytest.approx(b, rel=0.02)
    assert {"n": 26, "status": "non_finite"} == {k: v for k, v in out["rejected"][22].items() if k != "delta"}
    assert main(["solve", "--alpha", "1.000000001", "--N", "39", "--theta0", "60", "--theta1", "30"]) == 0
    text = capsys.readouterr().out
    assert "alpha = 1.000000001," in text and "e-103" in text           # z ~ 10^-10315201871
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_no_member_with_an_underflowed_segment():
    """A member whose segments span more than the float range is rejected as non_finite (with its
    delta), never returned with zero-length segments; the others keep every segment."""
    for alpha in (0.999, 0.99, 0.9):
        fam = solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=alpha, N=39)
        for s in fam.solutions:
            assert np.min(s.q) > 1e-300 and np.all(np.diff(s.vertices, axis=0).any(axis=1))
        if alpha == 0.999:
            assert any(r.status == "non_finite" and r.n == 26 and r.delta < 1e-4 for r in fam.rejected)


@pytest.mark.parametrize("alpha, text", [(1.000000001, "1.000000001"), (0.999, "0.999"), (0.97, "0.97"),
                                         (-2.0 / 3.0, "-0.666667"), (1.5, "1.5"), (1.0, "1"),
                                         (1.0 - 2.0 ** -52, "0.99999999999999978")])
def test_alpha_text(alpha, text):
    assert alpha_text(alpha) == text
    assert alpha == 1.0 or float(alpha_text(alpha)) != 1.0


def test_collapsed_rows_prefilter_is_exact(monkeypatch):
    """s_family_solve (reference.s_root_extras) and c_clear_of_collapse clear most members from
    their end segments alone (CLEAR_ULPS); collapsed_rows builds the vertices of the rest: the
    statuses are those of the vertex check on every member: random problems, the same moved far
    from the origin with short chords (segments near the rounding of their coordinates), and
    alpha near 1 (segments 1e-20 of the chord)."""
    import dataclasses

    from explorer.pipeline import solve as solve_mod
    from kernels import get_backend
    from kernels.status import STATUS
    from problems import random_problems
    base = random_problems(150, seed=11)
    far = [dataclasses.replace(p, x0=p.x0 + 1e9, x1=p.x0 + 1e9 + (p.x1 - p.x0) * 1e-4, y1=p.y0 + (p.y1 - p.y0) * 1e-4)
           for p in base[:60]]
    near1 = [dataclasses.replace(p, alpha=1.0 + 10.0 ** -(3 + i % 6)) for i, p in enumerate(base[60:120])]
    pbs = Problems.from_list(base + far + near1)
    be = get_backend("numpy")

    def statuses():
        rows = solve_mod.solve_batch(pbs, be, every_n=True, straight="skip").rows
        return np.asarray(rows["problem"]), np.asarray(rows["status"])

    fast = statuses()
    monkeypatch.setattr(ref, "CLEAR_ULPS", np.inf)            # every member through the vertex check
    full = statuses()
    assert np.array_equal(fast[0], full[0]) and np.array_equal(fast[1], full[1])
    assert np.any(full[1] == STATUS["non_finite"]) and np.any(full[1] == STATUS["ok"])
