"""alpha = 1 rows of a batch, vectorised (explorer.theory.logspiral_rows), against the per-problem
path (explorer.theory.logspiral.solve_s / solve_c objects, made into rows as solve_batch did):
the same rows bit for bit, on random problems (S and C, far from the origin, tiny chords, N
from 2 to 200), and the families made from Batch.spiral's roots the same members."""
import math

import numpy as np
import pytest

from explorer.model.problems import Problems
from explorer.pipeline.batch import ROW_FLOATS, SHAPE_C, SHAPE_S
from explorer.pipeline.families import families
from explorer.pipeline.solve import _spiral_rows, solve_batch
from explorer.theory import logspiral, logspiral_rows
from kernels.status import STATUS

COLS = ("problem", "order", "shape", "n", "z", "ratio", "beta", "q0", "kappa", "energy", "energy_direct",
        "residual_91", "status", "excess")


def per_problem_rows(problems, frames, rows, all_n):
    """The rows as solve_batch built them one problem at a time (before the vectorised path)."""
    cols = {k: [] for k in COLS}
    for i in rows:
        i = int(i)
        fr, pb = frames.frame(i), problems[i]
        sols = logspiral.solve_s(fr, pb, all_n)[0] if fr.shape == "S" else logspiral.solve_c(fr, pb)[0]
        for r, sol in enumerate(sols):
            res = np.abs(np.asarray(sol.riccati_residual, float))
            nan = lambda v: np.nan if v is None else float(v)  # noqa: E731
            vals = dict(problem=i, order=r, shape=SHAPE_S if sol.shape == "S" else SHAPE_C,
                        n=sol.n if sol.n is not None else 0, z=nan(sol.z), ratio=nan(sol.ratio),
                        beta=nan(sol.beta), q0=float(sol.q[0]), kappa=sol.kappa, energy=sol.energy,
                        energy_direct=sol.energy_direct, residual_91=float(np.max(res)) if res.size else 0.0,
                        status=STATUS[sol.status], excess=sol.energy - 2 * pb.N)
            for k, v in vals.items():
                cols[k].append(v)
    return {k: np.asarray(v, np.float64 if k in ROW_FLOATS else np.int64) for k, v in cols.items()}


def random_problems(seed: int, m: int, Ns=(2, 3, 5, 12, 39, 80, 160), p=(.05, .05, .15, .35, .3, .07, .03)):
    rng = np.random.default_rng(seed)
    far = rng.random(m) < 0.2                                   # far from the origin
    x0 = np.where(far, rng.uniform(-1e6, 1e6, m), rng.uniform(-2, 2, m))
    y0 = np.where(far, rng.uniform(-1e6, 1e6, m), rng.uniform(-2, 2, m))
    L = np.where(rng.random(m) < 0.15, 10.0 ** rng.uniform(-12, -3, m), rng.uniform(0.1, 5, m))   # tiny chords
    ang = rng.uniform(-np.pi, np.pi, m)
    return Problems.of(x0=x0, y0=y0, theta0=ang + rng.uniform(-3, 3, m), x1=x0 + L * np.cos(ang),
                       y1=y0 + L * np.sin(ang), theta1=ang + rng.uniform(-3, 3, m), alpha=np.ones(m),
                       N=rng.choice(Ns, m, p=p))


ULPS = 4          # the vectorised and the per-problem arithmetic agree bitwise on this machine; a
                  # numpy whose SIMD pow / exp round differently from its scalar ones (seen on another
                  # CPU: `ratio` 1 ulp apart) may differ by a few ulps


def assert_same(new, old):
    assert set(old) <= set(new)
    for k in COLS:
        a, b = np.asarray(new[k]), old[k]
        assert a.shape == b.shape, k
        if k in ROW_FLOATS:
            with np.errstate(invalid="ignore"):
                near = np.abs(a - b) <= ULPS * np.spacing(np.abs(b))
            same = (a == b) | (np.isnan(a) & np.isnan(b)) | near
            assert same.all(), (k, np.flatnonzero(~same)[:5], a[~same][:5], b[~same][:5])
        else:
            assert np.array_equal(a, b), k


@pytest.mark.parametrize("seed, m, all_n", [(5, 120, False), (6, 70, True)])
def test_rows_match_the_per_problem_path(seed, m, all_n):
    P = random_problems(seed, m)
    fr = P.frames()
    idx = np.flatnonzero(~fr.straight)
    new, spiral = _spiral_rows(P, fr, idx, all_n)
    old = per_problem_rows(P, fr, idx, all_n)
    assert len(old["problem"]) > m                              # members of most problems
    assert set(np.unique(old["shape"]).tolist()) == {SHAPE_S, SHAPE_C}
    assert np.any(fr.is_s[idx]) and np.any(~fr.is_s[idx])
    assert_same(new, old)
    assert np.array_equal(spiral.problems, idx) and (idx[3] in spiral)


def test_rows_large_N_slices_and_rejected_roots(monkeypatch):
    """N = 200 in slices of one candidate and one (problem, n) pair; blocks of a few pairs;
    problems whose roots are rejected (tiny chords far from the origin: collapsing members are
    non_finite, no row)."""
    P = Problems.of(x0=[0.0, 3.0, -1e5], y0=[0.0, 1.0, 2e5], theta0=[1.0, 0.3, 1.4], x1=[1.0, 4.0, -1e5 + 2e-3],
                    y1=[0.0, 1.5, 2e5], theta1=[0.4, -0.8, 0.2], alpha=1.0, N=200)
    fr = P.frames()
    idx = np.arange(3)
    with monkeypatch.context() as m:
        m.setattr(logspiral_rows, "GRID_TERMS", 1)             # every slice one candidate, one pair
        m.setattr(logspiral_rows, "PAIRS", 1)
        assert_same(_spiral_rows(P, fr, idx, False)[0], per_problem_rows(P, fr, idx, False))
    monkeypatch.setattr(logspiral_rows, "GRID_TERMS", 2001 * 13)
    monkeypatch.setattr(logspiral_rows, "PAIRS", 50)
    P = random_problems(9, 40, Ns=(12, 39), p=(.5, .5))
    fr = P.frames()
    idx = np.flatnonzero(~fr.straight)
    assert_same(_spiral_rows(P, fr, idx, True)[0], per_problem_rows(P, fr, idx, True))
    tiny = Problems.of(x0=1e8, y0=-3e7, theta0=1.2, x1=1e8 + 1e-6, y1=-3e7, theta1=[-0.9, 0.4, 1.0], alpha=1.0,
                       N=[39, 39, 12])
    fr = tiny.frames()
    idx = np.arange(3)
    new, spiral = _spiral_rows(tiny, fr, idx, False)
    assert_same(new, per_problem_rows(tiny, fr, idx, False))
    rej = [r for i in idx for r in (logspiral.solve_s(fr.frame(i), tiny[i])[1] if fr.is_s[i]
                                    else logspiral.solve_c(fr.frame(i), tiny[i])[1])]
    assert any(r.status == "non_finite" for r in rej)          # roots without a member (no row)
    assert len(spiral.roots["b"]) > len(new["problem"])


def test_grid_signs_from_the_sums_themselves(monkeypatch):
    """No sign taken from Horner's rule (every grid point as logspiral sums it): the same rows."""
    P = random_problems(10, 30, Ns=(5, 12, 39), p=(.2, .4, .4))
    fr = P.frames()
    idx = np.flatnonzero(~fr.straight)
    fast = _spiral_rows(P, fr, idx, False)[0]
    monkeypatch.setattr(logspiral_rows, "CERTAIN_ULPS", np.inf)
    monkeypatch.setattr(logspiral_rows, "GRID_TERMS", 2001 * 40)
    assert_same(_spiral_rows(P, fr, idx, False)[0], fast)
    assert_same(fast, per_problem_rows(P, fr, idx, False))


def test_families_from_the_roots_are_the_per_problem_families():
    P = random_problems(8, 60, Ns=(3, 12, 39), p=(.2, .4, .4))
    batch = solve_batch(P, "numpy", every_n=True, with_families=True, straight="skip")
    fams = families(batch)
    for i, fam in enumerate(fams):
        fr, pb = batch.frames.frame(i), P[i]
        if fr.shape == "S":
            sols, rej = logspiral.solve_s(fr, pb)
        else:
            sols, rej, roots = logspiral.solve_c(fr, pb)
            assert bool(fam.notes) == (roots != 1)
        assert [(s.n, s.ratio, s.beta, s.energy, s.q.tobytes()) for s in fam.solutions] == \
            [(s.n, s.ratio, s.beta, s.energy, s.q.tobytes()) for s in sols if s.is_finite()]
        assert [(r.status, r.n) for r in fam.rejected] == [(r.status, r.n) for r in rej] + \
            [("non_finite", s.n) for s in sols if not s.is_finite()]
        ch = batch.choice()[i]
        if fam.chosen is not None and ch >= 0:
            assert math.isclose(batch.rows["energy"][ch], fam.chosen.energy, rel_tol=0, abs_tol=0)
