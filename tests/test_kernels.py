"""Every kernel operation of every backend against the numpy reference (float64), on a seeded
random batch of 1000 G1 problems (C and S mixed, several alpha and N), plus invariants that the
reference must satisfy too (roots are roots, closed forms hold)."""
from __future__ import annotations

import numpy as np
import pytest

from explorer.model.problems import Problems
from explorer.pipeline.candidates import c_inputs
from explorer.pipeline.candidates import s_candidates as build_s_candidates
from kernels import FLOAT32_TOLERANCE, get_backend
from kernels.reference import STATUS, s_candidates

from problems import close_with_nans, random_problems

RTOL = 1e-9


# session: the backend-parametrized tests of several files interleave, a module fixture would be rebuilt
@pytest.fixture(scope="session")
def batch():
    pbs = Problems.from_list(random_problems(1000))
    frames = pbs.frames()
    s, c = np.flatnonzero(frames.is_s), np.flatnonzero(~frames.is_s)
    cands = build_s_candidates(pbs, frames, s, every_n=True)
    cands.ell = frames.ell[cands.problem]
    ok = np.nonzero(cands.status == STATUS["ok"])[0]
    flagged = np.nonzero(np.isin(cands.status, (STATUS["violates_83"], STATUS["violates_84"])))[0][:400]
    cands = cands.take(np.concatenate([ok, flagged]))
    cin = c_inputs(pbs, frames, c)
    C = dict(N=cin.N, a=cin.a, theta0=cin.theta0, ell=frames.ell[c], kappa=cin.kappa)
    assert len(s) > 300 and len(c) > 300 and len(cands) > 1500
    return cands, C


_runs: dict = {}


def cached(fn):
    """Each backend runs each batch once per session."""
    def wrapper(be, data):
        key = (fn.__name__, be.name, be.float_type)
        if key not in _runs:
            _runs[key] = fn(be, data)
        return _runs[key]
    return wrapper


@cached
def run_s(be, cands):
    args = (cands.n, cands.N, cands.theta_i, cands.kappa, cands.p)
    out = {}
    out["t_lo"], out["t_hi"], out["certified"] = be.s_tail_bounds(*args)
    out["lo"], out["hi"], out["count"] = be.s_bracket_roots(*args, out["t_lo"], out["t_hi"])
    out["delta"] = d = be.s_refine_roots(*args, out["lo"], out["hi"])
    ci, ri = np.nonzero(np.isfinite(d))
    sel = cands.take(ci)
    out["roots"] = (ci, d[ci, ri])
    out["f"], out["z"], out["energy"], out["status"] = be.s_evaluate(
        d[ci, ri], sel.n, sel.N, sel.theta_i, sel.kappa, sel.p, sel.ell, sel.status)
    good = out["status"] == STATUS["ok"]
    out["good"] = good
    out["energy_direct"], out["residual91"] = be.s_energy_direct(
        d[ci, ri][good], out["z"][good], sel.n[good], sel.N[good], sel.p[good])
    out["choice"] = be.s_choose(ci, out["energy"], out["status"], len(cands))
    grid = np.stack([np.full(len(cands), 1e-3), np.ones(len(cands)), np.full(len(cands), 40.0)], axis=1)
    out["fgd"] = be.s_residual(grid, *args)
    return out


@cached
def run_c(be, C):
    args = (C["N"], C["theta0"], C["kappa"], C["a"])
    out = {}
    out["lo"], out["hi"], out["count"] = be.c_bracket_roots(*args)
    out["s"] = s = be.c_refine_roots(*args, out["lo"], out["hi"])
    bi, ri = np.nonzero(np.isfinite(s))
    out["roots"] = (bi, s[bi, ri])
    out["eval"] = be.c_evaluate(s[bi, ri], C["ell"][bi], C["N"][bi], C["theta0"][bi], C["kappa"][bi], C["a"][bi])
    grid = np.stack([np.full(len(C["N"]), -3.0), np.zeros(len(C["N"])), np.full(len(C["N"]), 2.5)], axis=1)
    out["FGd"] = be.c_residual(grid, *args)
    return out


@cached
def run_solve(be, cands):
    return be.s_solve(cands.n, cands.N, cands.theta_i, cands.kappa, cands.p, cands.ell, cands.status)


@pytest.fixture(scope="session")
def reference_s(batch, numpy_backend):
    return run_s(numpy_backend, batch[0])


@pytest.fixture(scope="session")
def reference_c(batch, numpy_backend):
    return run_c(numpy_backend, batch[1])


def test_s_operations_match_reference(backend, batch, reference_s):
    cands = batch[0]
    r, o = reference_s, run_s(backend, cands)
    close_with_nans(r["t_lo"], o["t_lo"], 1e-12, 1e-12)
    close_with_nans(r["t_hi"], o["t_hi"], 1e-12, 1e-12)
    assert np.array_equal(r["certified"], o["certified"])
    assert np.array_equal(r["count"], o["count"])
    close_with_nans(r["lo"], o["lo"], 1e-12, 1e-12)
    close_with_nans(r["hi"], o["hi"], 1e-12, 1e-12)
    close_with_nans(r["delta"], o["delta"])
    assert np.array_equal(r["roots"][0], o["roots"][0])
    assert np.array_equal(r["status"], o["status"])
    close_with_nans(r["z"], o["z"])
    close_with_nans(r["energy"], o["energy"])
    close_with_nans(r["f"], o["f"], 0.0, 1e-12)
    close_with_nans(r["energy_direct"], o["energy_direct"])
    close_with_nans(r["residual91"], o["residual91"], 0.0, 1e-9)
    assert np.array_equal(r["choice"], o["choice"])
    for a, b in zip(r["fgd"], o["fgd"]):
        close_with_nans(a, b, 1e-11, 1e-13)


def test_s_solve_matches_reference_and_the_separate_ops(backend, batch, numpy_backend):
    """The fused op against its reference, and against the separate ops of the same backend."""
    cands = batch[0]
    ref_out, out, ops = run_solve(numpy_backend, cands), run_solve(backend, cands), run_s(backend, cands)
    assert np.array_equal(ref_out[0], out[0])
    assert np.array_equal(ref_out[5], out[5])
    for i, (a, b) in enumerate(zip(ref_out[1:], out[1:])):
        if i != 4:
            close_with_nans(a, b, RTOL, 1e-12 if i in (1, 6) else 0.0)
    count, delta, res80, z, energy, status, e_dir, res91 = out
    assert np.array_equal(count, ops["count"])
    # OpenCL CPU drivers fuse with another root finder (Halley on log P - log Q, s_solve_vec.cl):
    # the same root up to the rounding of (80) at ill-conditioned roots (tiny or huge delta)
    tol = 1e-11 if backend.name.startswith("opencl") and not getattr(backend, "gpu", True) else 1e-14
    close_with_nans(ops["delta"], delta, tol)
    ci, ri = np.nonzero(np.isfinite(delta))
    assert np.array_equal(status[ci, ri], ops["status"])
    # the separate s_evaluate turns the angles by a recurrence where the fused op reads tables:
    # z (and the direct energy from it) the same up to that rounding
    tol_z = max(tol, 1e-13) if backend.name != "numpy" else tol
    close_with_nans(ops["z"], z[ci, ri], tol_z)
    close_with_nans(ops["energy_direct"], e_dir[ci, ri][ops["good"]], tol_z)
    assert np.all(status[~np.isfinite(delta)] == -1)


def test_s_invariants(backend, batch):
    """Roots are roots of (80), the closed form (89) equals the direct sum (87), (91) holds."""
    cands = batch[0]
    o = run_s(backend, cands)
    assert o["count"].sum() > 500 and o["good"].sum() > 500
    assert np.max(np.abs(o["f"])) < 1e-10
    good = o["good"]
    np.testing.assert_allclose(o["energy_direct"], o["energy"][good], rtol=1e-8)
    assert np.max(o["residual91"]) < 1e-7
    ci = o["roots"][0]
    for c in np.unique(ci[good])[:200]:                      # choice = the minimum-energy ok root
        rows = np.nonzero((ci == c) & good)[0]
        assert o["choice"][c] == rows[np.argmin(o["energy"][rows])]


def test_c_operations_match_reference(backend, batch, reference_c):
    r, o = reference_c, run_c(backend, batch[1])
    assert np.array_equal(r["count"], o["count"])
    close_with_nans(r["lo"], o["lo"], 1e-12, 1e-12)
    close_with_nans(r["hi"], o["hi"], 1e-12, 1e-12)
    close_with_nans(r["s"], o["s"], RTOL, 1e-12)
    names = ("beta", "q0", "energy", "energy_direct", "residual91")
    for name, a, b in zip(names, r["eval"][:5], o["eval"][:5]):
        close_with_nans(a, b, RTOL, 1e-9 if name == "residual91" else 0.0)
    assert np.array_equal(r["eval"][5], o["eval"][5])
    for a, b in zip(r["FGd"], o["FGd"]):
        close_with_nans(a, b, 1e-11, 1e-13)


def test_c_invariants(backend, batch):
    o = run_c(backend, batch[1])
    bi, s = o["roots"]
    assert len(np.unique(bi)) > 300
    F, _, _ = backend.c_residual(s[:, None], batch[1]["N"][bi], batch[1]["theta0"][bi],
                                 batch[1]["kappa"][bi], batch[1]["a"][bi])
    assert np.max(np.abs(F)) < 1e-10
    beta, q0, energy, e_dir, res, status = o["eval"]
    ok = status == STATUS["ok"]
    assert ok.sum() > 300
    np.testing.assert_allclose(e_dir[ok], energy[ok], rtol=1e-8)
    assert np.max(res[ok]) < 1e-7


@pytest.mark.parametrize("on_device", [True, False], ids=["device", "host"])
def test_s_choose_ties_and_empty(backend, on_device, monkeypatch):
    """The device's reduction (HOST_CHOOSE_ROWS = 0) and the host's for few rows give the same index."""
    if hasattr(backend, "HOST_CHOOSE_ROWS"):
        monkeypatch.setattr(backend, "HOST_CHOOSE_ROWS", 0 if on_device else 1 << 12)
    problem = np.array([0, 0, 1, 1, 1, 3])
    energy = np.array([5.0, 5.0, 7.0, 6.0, 6.0, 1.0])
    status = np.array([0, 0, 0, 2, 0, 3])
    assert backend.s_choose(problem, energy, status, 4).tolist() == [0, 4, -1, -1]
    assert backend.s_choose(problem[:0], energy[:0], status[:0], 2).tolist() == [-1, -1]



def test_s_per_candidate_ops_of_no_candidates(backend):
    """No candidates (0, M) or no deltas (C, 0): s_residual and s_evaluate return arrays of the
    deltas' shape, as the reference does (a device backend once failed to reshape (0, M))."""
    e, one = np.zeros(0), np.ones(1)
    for delta, cols in ((np.zeros((0, 16)), (e.astype(int), e.astype(int), e, e, e)),
                        (np.zeros((1, 0)), (one.astype(int), 3 * one.astype(int), one, 0.1 * one, -one))):
        f, g, df = backend.s_residual(delta, *cols)
        assert f.shape == g.shape == df.shape == delta.shape
        out = backend.s_evaluate(delta, *cols, np.ones(len(cols[0])), np.zeros(len(cols[0]), int))
        assert all(np.shape(x) == delta.shape for x in out)

def _s_evaluate_on(backend, kernel, monkeypatch):
    """kernel "chosen": the s_evaluate kernel the backend picks (CPU drivers: the vector one);
    "scalar": the scalar kernel (what GPUs run), forced where the backend has both."""
    if kernel == "scalar":
        if not hasattr(backend, "_s_evaluate_kernel") or backend._s_evaluate_kernel(3)[0] == "s_evaluate":
            pytest.skip("no other kernel to force")
        monkeypatch.setattr(backend, "_s_evaluate_kernel", lambda M: ("s_evaluate", M))


@pytest.mark.parametrize("kernel", ["chosen", "scalar"])
def test_s_evaluate_many_deltas_per_candidate(backend, batch, numpy_backend, kernel, monkeypatch):
    """s_evaluate on (C, 16) and (C, 3) deltas against the reference, on both kernels
    (_s_evaluate_on; CPU drivers' vector kernel takes 8 or 16 a work-item, 3 padded to 8 or 16)."""
    _s_evaluate_on(backend, kernel, monkeypatch)
    cands = batch[0]
    args = (cands.n, cands.N, cands.theta_i, cands.kappa, cands.p, cands.ell, cands.status)
    rng = np.random.default_rng(7)
    for M in (16, 3):
        delta = np.exp(rng.uniform(-6.0, 6.0, (len(cands.n), M)))
        r, o = numpy_backend.s_evaluate(delta, *args), backend.s_evaluate(delta, *args)
        assert o[0].shape == delta.shape
        scale = np.max(np.abs(r[0]), axis=1, keepdims=True) + 1.0    # the sums' own size
        np.testing.assert_allclose(o[0] / scale, r[0] / scale, rtol=0.0, atol=1e-12)
        close_with_nans(r[1], o[1])
        close_with_nans(r[2], o[2])
        assert np.array_equal(r[3], o[3])


def _long_candidates(N=3000, C=64, seed=11):
    """Candidates with up to N + 1 = 3001 terms: the angle recurrence of the vector kernels
    runs long stretches between its resets."""
    rng = np.random.default_rng(seed)
    n = rng.integers(1, N, C)
    theta0, theta1 = rng.uniform(0.05, 1.45, C), rng.uniform(0.05, 1.45, C)
    kappa, theta_i, status = s_candidates(theta0, theta1, np.full(C, N), n)
    p = 1.0 / (rng.choice([-2.0 / 3.0, -0.5, -2.0, 0.5, 1.5, 3.0], C) - 1.0)
    delta = np.exp(rng.uniform(-6.0, 6.0, (C, 16)))
    return delta, (n, np.full(C, N), theta_i, kappa, p, np.ones(C), status)


@pytest.mark.parametrize("float32", [False, True], ids=["float64", "float32"])
def test_s_evaluate_long_candidates(backend, float32, numpy_backend):
    """N = 3000, 16 deltas per candidate, against the reference: float64 to 1e-12 of the sums'
    size, float32 within FLOAT32_TOLERANCE."""
    if float32 and backend.name == "numpy":
        pytest.skip("numpy has no float32 mode")
    be = get_backend(backend.name, float32=True) if float32 else backend
    delta, args = _long_candidates()
    r, o = numpy_backend.s_evaluate(delta, *args), be.s_evaluate(delta, *args)
    scale = np.max(np.abs(r[0]), axis=1, keepdims=True) + 1.0
    atol = 1e-5 if float32 else 1e-12
    np.testing.assert_allclose(o[0] / scale, r[0] / scale, rtol=0.0, atol=atol)
    rtol = FLOAT32_TOLERANCE["z"] if float32 else 1e-10
    ok = r[3] == STATUS["ok"]
    np.testing.assert_allclose(o[1][ok], r[1][ok], rtol=rtol)
    np.testing.assert_allclose(o[2], r[2], rtol=FLOAT32_TOLERANCE["energy"] if float32 else 1e-12)
    assert np.array_equal(r[3], o[3])


def test_s_evaluate_statuses_z_nonpositive_and_non_finite(backend, numpy_backend):
    """The statuses s_evaluate sets itself, as the reference sets them, 16 deltas per candidate
    (the vector kernels of CPU drivers): z_nonpositive where (79) is negative (theta_I near pi),
    non_finite where the scaled z = l / g overflows (ell = inf; z itself may lie outside the
    float range, as for p = 400 here: reference module doc), and a status the candidate already
    had kept."""
    C, M = 8, 16
    n, N = np.full(C, 5), np.full(C, 12)
    theta_i = np.array([3.0, 3.0, 0.3, 0.3, 0.3, 3.0, 0.3, 0.3])
    kappa = np.full(C, 0.01)
    p = np.array([-2.0, 2.0, -0.5, -0.5, 400.0, -2.0, 0.5, -2.0])
    ell = np.array([1.0, 1.0, 1.0, np.inf, 1.0, np.inf, 1.0, 1.0])
    status = np.array([0, 0, 0, 0, 0, 0, 0, STATUS["violates_83"]], np.int32)
    delta = np.exp(np.linspace(-3.0, 6.0, C * M)).reshape(C, M)
    r = numpy_backend.s_evaluate(delta, n, N, theta_i, kappa, p, ell, status)
    o = backend.s_evaluate(delta, n, N, theta_i, kappa, p, ell, status)
    assert {STATUS["z_nonpositive"], STATUS["non_finite"], STATUS["ok"], STATUS["violates_83"]} <= set(r[3].ravel())
    assert np.array_equal(r[3], o[3])


@pytest.mark.parametrize("kernel", ["chosen", "scalar"])
def test_s_evaluate_long_candidates_hard(backend, numpy_backend, kernel, monkeypatch):
    """Long candidates off the bench's mix, 16 deltas each, against the reference to 1e-12 of
    the sums' size: 1/a from -20 to 20 and beyond, |kappa| up to 40 / N (many turns of the
    angle), n near the middle and near the ends, N from 160 to 3000 -- the sums past the head
    by Euler-Maclaurin (s_tail.h, Warp's em_tail) where em_long holds, the direct sums beyond;
    on both kernels (_s_evaluate_on)."""
    _s_evaluate_on(backend, kernel, monkeypatch)
    rng = np.random.default_rng(31)
    C = 96
    N = rng.choice([160, 300, 1000, 3000], C)
    n = np.where(rng.random(C) < 0.3, N // 2 + rng.integers(-2, 3, C), rng.integers(1, N))
    n = np.clip(n, 1, N - 1)
    theta_i = rng.uniform(-3.0, 3.0, C)
    kappa = rng.choice([-1.0, 1.0], C) * np.exp(rng.uniform(np.log(1e-6), np.log(40.0), C)) / N
    p = rng.choice([-20.0, -8.0, -3.0, -1.0, -1.0 / 3.0, 0.5, 2.0, 8.0, 20.0, 25.0], C)
    delta = np.exp(rng.uniform(-6.0, 6.0, (C, 16)))
    args = (n, N, theta_i, kappa, p, np.ones(C), np.zeros(C, np.int32))
    last = np.maximum(n, N - n)
    em_long = (last >= 160) & (np.abs(kappa) * last <= 16.0) & (np.abs(p) <= 20.0)     # s_tail.h's em_long
    assert 30 < em_long.sum() < C - 20 and np.any(em_long & (np.minimum(n, N - n) < 32))
    r, o = numpy_backend.s_evaluate(delta, *args), backend.s_evaluate(delta, *args)
    fin = np.all(np.isfinite(r[0]), axis=1)
    assert fin.sum() > 80
    scale = np.max(np.abs(r[0][fin]), axis=1, keepdims=True) + 1.0
    np.testing.assert_allclose(o[0][fin] / scale, r[0][fin] / scale, rtol=0.0, atol=1e-12)
    ok = r[3] == STATUS["ok"]
    np.testing.assert_allclose(o[1][ok], r[1][ok], rtol=1e-10)
    assert np.array_equal(r[3], o[3])
