"""The fused S-shaped solve s_solve of every backend against the numpy reference s_solve on a
mixed batch: alpha < 1 and alpha > 1, N from 3 to 60 and N = 300 in one batch (interleaved),
candidates whose sign pattern the vector kernels of OpenCL CPU drivers (kernels/opencl/cl/
s_solve_vec.cl: s_solve_vec for alpha < 1, s_solve_pos_vec for alpha > 1) must hand to the scalar
kernel (unsure signs, S^-(c) > 1), the empty batch, and float32 within
kernels.FLOAT32_TOLERANCE.  On OpenCL CPU drivers it also checks that the vector kernels took
the common case and flagged what they must not take."""
from __future__ import annotations

import numpy as np
import pytest

from explorer.bench import run as bench
from explorer.model.problems import Problems
from explorer.pipeline.candidates import s_candidates
from kernels import FLOAT32_TOLERANCE
from kernels import reference as ref
from kernels.reference import STATUS

from problems import close_with_nans, random_problems

KEYS = ("n", "N", "theta_i", "kappa", "p", "ell", "status")


def _cat(parts):
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(len(KEYS)))


def _args(w):
    """The bench workload's candidates (those inside (85)) as the KEYS arrays."""
    return tuple(getattr(w["cands"], k) for k in KEYS)


def _workload(count, N, mix):
    return _args(bench.s_workload(count, N=N, alphas=dict(bench.S_MIXES)[mix]))


# session: the backend-parametrized tests of several files interleave, a module fixture would be rebuilt
@pytest.fixture(scope="session")
def batch(tmp_path_factory):
    """The inputs and the reference's answers, built once a test run: xdist workers share them
    through a file in the run's temp folder (the reference's s_solve on them takes ~10 s)."""
    from filelock import FileLock
    from support import run_shared_dir
    path = run_shared_dir(tmp_path_factory) / "s_solve_vec_batch.npz"
    with FileLock(str(path) + ".lock"):
        if not path.exists():
            args, r = _batch()
            np.savez(path, **{f"a{i}": v for i, v in enumerate(args)}, **{f"r{i}": v for i, v in enumerate(r)})
        with np.load(path) as f:
            return (tuple(f[f"a{i}"] for i in range(len(KEYS))),
                    tuple(f[f"r{i}"] for i in range(sum(k.startswith("r") for k in f.files))))


def _batch():
    pbs = Problems.from_list(random_problems(300, seed=11))          # N in 4..60, every alpha
    frames = pbs.frames()
    c = s_candidates(pbs, frames, np.flatnonzero(frames.is_s), every_n=True)
    c.ell = frames.ell[c.problem]
    keep = np.nonzero(np.isin(c.status, (STATUS["ok"], STATUS["violates_84"])))[0]
    mixed = tuple(np.asarray(getattr(c, k))[keep] for k in KEYS)
    parts = [mixed, _workload(20, 3, "alpha<1"), _workload(2, 300, "alpha<1"), _workload(1, 300, "alpha>1")]
    base = _cat(parts)
    # lanes the vector kernels must flag: an untrusted sign (sin theta_I ~ 0), S^-(c) > 1;
    # 40 with p < 0 (s_solve_vec), 20 with p > 0 (s_solve_pos_vec)
    neg = np.nonzero((base[4] < 0) & (base[1] < 60))[0][:40]
    pos = np.nonzero((base[4] > 0) & (base[1] < 60))[0][:20]
    pick = np.concatenate([neg[:20], pos[:10]]), np.concatenate([neg[20:], pos[10:]])
    unsure = [v[pick[0]].copy() for v in base]
    unsure[2][:] = -1e-13
    many = [v[pick[1]].copy() for v in base]
    many[2][:], many[3][:] = -0.3, 2.5
    args = _cat([base, tuple(unsure), tuple(many)])
    order = np.random.default_rng(5).permutation(len(args[0]))
    args = tuple(v[order] for v in args)
    return args, ref.s_solve(*args)


def test_batch_covers_the_cases(batch):
    (n, N, theta_i, kappa, p, ell, status), r = batch
    assert N.min() == 3 and N.max() == 300 and len(np.unique(N)) >= 7
    assert (p < 0).sum() > 500 and (p > 0).sum() > 200
    assert (r[0] == 1).sum() > 300 and (r[0] == 0).sum() > 100 and (r[0] > 1).sum() > 0


def test_s_solve_matches_reference(backend, batch):
    if backend.name == "numpy":
        pytest.skip("the numpy backend's s_solve is the reference itself")
    args, r = batch
    o = backend.s_solve(*args)
    assert len(o) == 8
    assert np.array_equal(r[0], o[0]), "root counts differ"
    assert np.array_equal(r[5], o[5]), "statuses differ"
    close_with_nans(r[1], o[1], 1e-9, 0.0)                 # delta
    close_with_nans(r[2], o[2], 0.0, 1e-12)                # residual of (80)
    for j in (3, 4, 6):                           # z, energy (89), direct energy (87)
        close_with_nans(r[j], o[j], 1e-9, 0.0)
    close_with_nans(r[7], o[7], 0.0, 1e-9)                 # (91)


def test_s_solve_float32(backend32, batch):
    args, r = batch
    o = backend32.s_solve(*args)
    assert o[1].dtype == np.float32
    # sin theta_I = -1e-13 is below float32's SIGN_TOL: there float32 (every backend's scalar
    # kernel) need not find the reference's roots
    sure = args[2] != -1e-13
    assert np.array_equal(r[0][sure], o[0][sure])
    assert np.array_equal(r[5][sure], o[5][sure])
    ok = (r[5] == STATUS["ok"]) & sure[:, None]
    assert np.max(np.abs(o[1][ok] / r[1][ok] - 1)) < FLOAT32_TOLERANCE["delta"]
    assert np.max(np.abs(o[3][ok] / r[3][ok] - 1)) < FLOAT32_TOLERANCE["z"]
    assert np.max(np.abs(o[4][ok] / r[4][ok] - 1)) < FLOAT32_TOLERANCE["energy"]
    assert np.max(np.abs(o[6][ok] / r[6][ok] - 1)) < FLOAT32_TOLERANCE["energy"]
    assert np.array_equal(np.isnan(r[1][sure]), np.isnan(o[1][sure]))


def test_s_solve_empty(backend):
    e = np.zeros(0)
    o = backend.s_solve(np.zeros(0, np.int64), np.zeros(0, np.int64), e, e, e, e, np.zeros(0, np.int32))
    assert len(o) == 8 and o[0].shape == (0,)
    assert all(v.shape == (0, 8) for v in o[1:])


@pytest.mark.parametrize("float32", [False, True], ids=["float64", "float32"])
def test_vector_kernel_flags(backend, batch, float32):
    """OpenCL CPU drivers: the vector kernels solve the candidates with trusted signs, certified
    tails and S^-(c) <= 1 (alpha < 1 and alpha > 1); the scalar kernel gets the flagged lanes,
    hardly anything else."""
    if not backend.name.startswith("opencl") or backend.gpu:
        pytest.skip("the vector kernels run on OpenCL CPU drivers")
    from kernels import get_backend
    from kernels.opencl.s_shape import s_solve_vec
    be = get_backend(backend.name, float32=float32)
    args, r = batch
    rows = []
    scalar = type(be)._s_solve

    def spy(*a, **kw):
        rows.append((a[2], a[3], a[4]))                   # theta_i, kappa, p of the scalar kernel's lanes
        return scalar(be, *a, **kw)
    be._s_solve = spy
    try:
        o = s_solve_vec(be, *args)
    finally:
        del be._s_solve
    sure = args[2] != -1e-13 if float32 else np.ones(len(r[0]), bool)     # see test_s_solve_float32
    assert np.array_equal(r[0][sure], o[0][sure])
    assert len(rows) == 1
    theta_i, kappa, p = rows[0]
    many = kappa == 2.5
    assert (args[3] == 2.5).sum() == 30
    assert many.sum() == 30                               # every S^- > 1 lane, of both kernels
    assert (many & (p > 0)).sum() == 10
    # an untrusted sine (sin theta_I = -1e-13) takes either sign: the lanes whose largest S^-
    # over both (docs/design_map.md (190)) exceeds 1 go to the scalar kernel, the others the
    # vector kernels solve (and the counts above match the reference's grid on them)
    unsure = args[2] == -1e-13
    tol = 4 * (1e-6 if float32 else 1e-12)
    worst = largest_sign_changes(*(v[unsure] for v in args[:4]), tol)
    flagged = theta_i == -1e-13
    assert (worst <= 1).sum() >= 10
    if float32:                      # float32's rounding: a lane more for the tails or the iteration
        assert (worst > 1).sum() <= flagged.sum() <= (worst > 1).sum() + 3
    else:
        assert flagged.sum() == (worst > 1).sum()
    special = many | flagged
    assert (~special).sum() < 0.1 * len(args[0])          # few others: tails near the limits, no convergence


def largest_sign_changes(n, N, theta_i, kappa, tol):
    """The largest S^- of c_j = sin(theta_I + j kappa), j = 0..max(n, N - n), over the signs of
    the sines below tol (docs/design_map.md (190); brute force over the 2^u sign choices)."""
    out = np.zeros(len(n), np.int64)
    for i in range(len(n)):
        s = np.sin(theta_i[i] + np.arange(max(n[i], N[i] - n[i]) + 1) * kappa[i])
        wild = np.flatnonzero(np.abs(s) < tol)
        assert len(wild) <= 10
        for bits in range(1 << len(wild)):
            sg = np.sign(s)
            sg[wild] = [1 if bits >> b & 1 else -1 for b in range(len(wild))]
            sg = sg[sg != 0]
            out[i] = max(out[i], int(np.sum(sg[1:] != sg[:-1])))
    return out


def test_s_solve_max_roots(backend, batch):
    """Fewer root slots than the cascade could fill: the first max_roots roots of every
    candidate, as the reference keeps them (the vector kernels take max_roots <= 8)."""
    args, _ = batch
    alpha_gt_1 = np.nonzero(args[4] > 0)[0][:400]
    sub = tuple(v[alpha_gt_1] for v in args)
    for R in (1, 2):
        r = ref.s_solve(*sub, max_roots=R)
        o = backend.s_solve(*sub, max_roots=R)
        assert o[1].shape == (len(alpha_gt_1), R)
        assert np.array_equal(r[0], o[0])
        close_with_nans(r[1], o[1], 1e-9, 0.0)


def _roots_are_sign_changes(args):
    """Asserts that (80) changes sign across every root of reference.s_solve (delta (1 -+ 1e-7));
    returns its result and the candidates of those roots."""
    r = ref.s_solve(*args)
    ci, ri = np.nonzero(np.isfinite(r[1]))
    sub = tuple(v[ci] for v in args[:5])
    below, _, _ = ref.s_residual(r[1][ci, ri] * (1 - 1e-7), *sub)
    above, _, _ = ref.s_residual(r[1][ci, ri] * (1 + 1e-7), *sub)
    assert (np.sign(below) * np.sign(above) < 0).all()
    return r, ci


def _same_roots(backend, args, r, atol):
    """backend.s_solve against reference.s_solve's result r: counts, statuses, which slots hold
    a root, and log delta within atol."""
    o = backend.s_solve(*args)
    assert np.array_equal(r[0], o[0]) and np.array_equal(r[5], o[5])
    fin = np.isfinite(r[1])
    assert np.array_equal(fin, np.isfinite(o[1]))
    np.testing.assert_allclose(np.log(o[1][fin]), np.log(r[1][fin]), rtol=0, atol=atol)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")     # q_k overflow: those members are non_finite
@pytest.mark.parametrize("alpha", [0.999, 0.999999, 1.001, 1.000001])
def test_s_solve_near_alpha_1(backend, alpha):
    """alpha within 1e-3 of 1 (|p| >= 1e3): the scaled (80) is flat over most of the tail
    interval, where Newton alone crept and stopped far from the root; the refinement takes the
    midpoint there (rtsafe's rule).  Every root the reference returns is
    a sign change of (80), and every backend finds the same ones."""
    args = _args(bench.s_workload(20, alphas=(alpha,)))
    r, ci = _roots_are_sign_changes(args)
    assert len(ci) >= 10
    _same_roots(backend, args, r, 1e-7)


def test_s_solve_roots_are_sign_changes_alpha_above_1(backend):
    """alpha from 1.05 to 11 (p up to 20, beyond the vector kernels' p <= 8), N = 9, 39, 120,
    angles perturbed by up to 5 %: every reference root is a sign change of (80), and every
    backend finds the same roots.  (Where the refinement fell back to false position on a flat
    stretch instead of the midpoint, the reference and the scalar kernels each stopped on it,
    on different candidates.)"""
    if backend.name == "numpy":
        pytest.skip("the numpy backend's s_solve is the reference itself (its sign changes: every other backend's run)")
    rng = np.random.default_rng(2)
    parts = []
    for N in (9, 39, 120):
        n, NN, ti, ka, p, _, st = _args(bench.s_workload(60, N=N, alphas=(1.05, 1.2, 2.0, 5.0, 11.0)))
        ti = ti * rng.uniform(0.95, 1.05, len(n))
        ka = ka * rng.uniform(0.95, 1.05, len(n))
        parts.append((n, NN, ti, ka, p, np.ones(len(n)), st))
    args = _cat(parts)
    r, ci = _roots_are_sign_changes(args)
    assert len(ci) > 100 and (args[4][ci] > 19).sum() > 10                  # p = 20: alpha = 1.05
    _same_roots(backend, args, r, 1e-9)


@pytest.fixture(scope="module")
def zero_sines():
    """S candidates of a design map's grid (256 angles in -90..90 degrees, N = 24, alpha =
    -0.6067) with a sine within 4 SIGN_TOL of 0: the grid's angles are multiples of 180/255
    degrees, so theta_I + j kappa often lands on 0 (theta_I = 0 itself among them); the
    rows theta0 = 60..90 degrees, and the reference's answers (its grid)."""
    from explorer.pipeline.design import grid_problems
    from explorer.pipeline.solve import s_inputs
    ax = np.linspace(-90.0, 90.0, 256)
    pbs = grid_problems(ax[-44:], ax, -0.6067, 24)
    frames = pbs.frames()
    rows = np.flatnonzero(frames.is_s & ~frames.straight)
    theta0, theta1, N, p, _ = s_inputs(pbs, frames, rows)
    lo, hi = ref.s_candidate_window(theta0, theta1, N)
    pr = np.repeat(np.arange(len(N)), hi - lo)
    n = np.concatenate([np.arange(a, b) for a, b in zip(lo, hi)])
    kappa, theta_i, status = ref.s_candidates(theta0[pr], theta1[pr], N[pr], n)
    ok = status == STATUS["ok"]
    J = np.maximum(n, N[pr] - n)
    j = np.arange(J.max() + 1)
    s = np.sin(theta_i[:, None] + j * kappa[:, None])
    zero = ok & np.any((j <= J[:, None]) & (np.abs(s) < 4e-12), axis=1)
    args = (n[zero], N[pr][zero], theta_i[zero], kappa[zero], p[pr][zero], np.ones(int(zero.sum())), status[zero])
    fam = np.unique(pr[zero])[:120]                         # problems with such candidates (s_family.cl)
    return args, ref.s_solve(*args), (theta0[fam], theta1[fam], N[fam], p[fam])


def test_s_solve_design_grid_zero_sines(backend, zero_sines):
    """The candidates with a sine at 0 have the reference's roots on every backend; OpenCL CPU
    drivers solve them in the vector kernel (their largest S^- over the untrusted signs is 1,
    (190)), none by the scalar grid kernel."""
    args, r, _ = zero_sines
    assert len(args[0]) > 200 and (args[2] == 0).sum() > 5 and (r[0] == 1).sum() > 50 and (r[0] == 0).sum() > 20
    assert np.all(largest_sign_changes(*args[:4], 4e-12) == 1)
    scalar_rows = []
    if backend.name.startswith("opencl") and not backend.gpu:
        scalar = type(backend)._s_solve
        backend._s_solve = lambda *a, **kw: (scalar_rows.append(len(a[0])), scalar(backend, *a, **kw))[1]
    try:
        o = backend.s_solve(*args)
    finally:
        backend.__dict__.pop("_s_solve", None)
    assert sum(scalar_rows) == 0
    assert np.array_equal(r[0], o[0]) and np.array_equal(r[5], o[5])
    for j in (1, 3, 4, 6):                                 # delta, z, energy (89), direct energy (87)
        close_with_nans(r[j], o[j], 1e-12, 0.0)


def test_s_solve_scalar_zero_sines_no_grid(backend, zero_sines):
    """The scalar fused kernels (OpenCL s_solve, Warp s_solve) take the candidates with a sine at
    0 by the largest S^- over the untrusted signs (190) too: without a grid (grid = 0: a lane
    that fell to the grid would find no root) their roots are the reference's, its grid of 384."""
    if backend.name == "numpy":
        pytest.skip("the reference keeps its grid there (the oracle)")
    args, r, _ = zero_sines
    o = backend._s_solve(*args, grid=0)
    assert np.array_equal(r[0], o[0]) and np.array_equal(r[5], o[5])
    for j in (1, 3, 4, 6):                                 # delta, z, energy (89), direct energy (87)
        close_with_nans(r[j], o[j], 1e-12, 0.0)


def test_s_family_zero_sines_no_grid(backend, zero_sines):
    """OpenCL's per-problem s_family kernel (the GPU route) likewise: the families of problems with
    zero-sine candidates, grid = 0, equal the reference's (grid 384)."""
    if not backend.name.startswith("opencl"):
        pytest.skip("s_family.cl is OpenCL's")
    from kernels.opencl.s_shape import s_family_device
    theta0, theta1, N, p = _[2] if (_ := zero_sines) else None
    ell = np.ones(len(N))
    r = ref.s_family_solve(theta0, theta1, N, p, ell)
    o = s_family_device(backend, theta0, theta1, N, p, ell, grid=0)
    assert len(r.delta) > 100
    for f in ("choice", "problem", "n", "slot", "status"):
        assert np.array_equal(getattr(r, f), getattr(o, f)), f
    for f in ("delta", "z", "energy", "energy_direct"):
        close_with_nans(getattr(r, f), getattr(o, f), 1e-12, 0.0)
