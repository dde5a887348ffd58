"""The GPU paths of the device backends, run on this machine's devices against the numpy
reference: OpenCL with as_gpu=True on its CPU driver (the scalar s_evaluate, work-groups of 128
with a remainder at an offset, s_family_solve by kernels/cl/s_family.cl with its fallback for
problems of more roots than the device keeps, c_solve with every step on the device and the
vertices into pinned host memory), and Warp's c_solve on the device path (c_on_device); float32
within kernels.FLOAT32_TOLERANCE."""
from __future__ import annotations

import numpy as np
import pytest

from explorer.bench import workloads as bench
from explorer.model.problems import Problems
from explorer.pipeline.candidates import c_inputs
from kernels import FLOAT32_TOLERANCE, available_backends, get_backend
from kernels import reference as ref
from kernels.reference import STATUS

from problems import close_with_nans, random_problems

OPENCL = [b for b in available_backends() if b.startswith("opencl:")][:1]
WARP = [b for b in available_backends() if b == "warp:cpu"]


def _opencl_as_gpu(name, float32):
    from kernels.opencl.backend import OpenCLBackend, opencl_devices
    dev = dict(opencl_devices())[name]
    return OpenCLBackend(name, dev, float32, as_gpu=True)


@pytest.fixture(scope="module", params=[(b, f) for b in OPENCL for f in (False, True)],
                ids=[f"{b}-{'float32' if f else 'float64'}" for b in OPENCL for f in (False, True)])
def gpu_cl(request):
    return _opencl_as_gpu(*request.param)


# session: the backend-parametrized tests of several files interleave, a module fixture would be rebuilt
@pytest.fixture(scope="session")
def s_problems():
    pbs = [p for p in random_problems(1000) if p.frame().shape == "S"]      # test_families.py's batch
    fr = [p.frame() for p in pbs]
    return (np.array([f.theta0 for f in fr]), np.array([f.theta1 for f in fr]), np.array([p.N for p in pbs]),
            np.array([1.0 / p.a for p in pbs]), np.array([f.ell for f in fr]))


@pytest.fixture(scope="session")
def s_reference(s_problems):
    return ref.s_family_solve(*s_problems)


def _check_family(r, o, float32):
    assert np.array_equal(r.choice, o.choice), "choices differ"
    assert np.array_equal(r.solved, o.solved), "solved candidates differ"
    for key in ("problem", "n", "slot", "status", "check"):
        assert np.array_equal(np.asarray(getattr(r, key)), np.asarray(getattr(o, key))), key
    if float32:
        for key, tol in (("delta", "delta"), ("z", "z"), ("energy", "energy"), ("energy_direct", "energy"),
                         ("q0", "z")):
            a, b = np.asarray(getattr(r, key), float), np.asarray(getattr(o, key), float)
            ok = np.isfinite(a)
            assert np.array_equal(ok, np.isfinite(b)), key
            assert np.max(np.abs(b[ok] / a[ok] - 1), initial=0.0) < FLOAT32_TOLERANCE[tol], key
    else:
        for key in ("delta", "z", "energy", "energy_direct", "q0", "excess"):
            close_with_nans(getattr(r, key), getattr(o, key), 1e-9, 0.0)
        close_with_nans(r.residual80, o.residual80, 0.0, 1e-10)


@pytest.mark.parametrize("cap,slice_problems", [(32, 1 << 18), (32, 100), (1, 150)],
                         ids=["one-slice", "slices", "overflow-fallback"])
def test_s_family_on_device(gpu_cl, s_problems, s_reference, cap, slice_problems):
    """kernels/cl/s_family.cl against reference.s_family_solve: one slice, several slices, and a
    cap of one root a problem (the problems with more solved again by the composition)."""
    from kernels.opencl.s_shape import s_family_device
    o = s_family_device(gpu_cl, *s_problems, cap=cap, slice_problems=slice_problems)
    r = s_reference
    assert len(r.problem) > 300 and np.sum(r.choice >= 0) > 100
    assert cap > 1 or np.any(np.bincount(r.problem, minlength=len(r.choice)) > 1)     # the fallback is taken
    _check_family(r, o, gpu_cl.real == np.float32)


def test_a_gpus_small_family_batch_is_composed(gpu_cl, s_problems, s_reference, monkeypatch):
    """A GPU solves S families one work-item a problem from FAMILY_MIN problems on, fewer by the
    composition of s_solve and s_choose (a work-item's serial time is the floor of the fused
    kernel); both routes equal the reference, and each is the one taken (spied)."""
    import kernels.opencl.backend as clb
    assert gpu_cl.family_on_device
    calls = []
    real = clb.s_family_device
    monkeypatch.setattr(clb, "s_family_device", lambda *a, **k: calls.append(len(a[1])) or real(*a, **k))
    P = len(s_reference.choice)
    for least, fused in ((P + 1, False), (P, True)):
        monkeypatch.setattr(clb, "FAMILY_MIN", least)
        calls.clear()
        _check_family(s_reference, gpu_cl.s_family_solve(*s_problems), gpu_cl.real == np.float32)
        assert calls == ([P] if fused else [])


def test_s_family_solve_every_backend(backend, s_problems, s_reference):
    """Every backend's s_family_solve (GPUs: fused; else the composition) against the reference."""
    _check_family(s_reference, backend.s_family_solve(*s_problems), False)


def _check_cells(r, o, float32):
    """SCells o against the reference's r: integers equal, reals to float32's tolerance or 1e-9,
    the roots of the flagged problems as _check_family checks a family."""
    _check_family(r.roots, o.roots, float32)
    for key in ("count", "n", "first_status", "check", "solved"):
        assert np.array_equal(np.asarray(getattr(r, key)), np.asarray(getattr(o, key))), key
    for key, tol in (("energy", "energy"), ("excess", None), ("q0_max", "z")):
        a, b = np.asarray(getattr(r, key), float), np.asarray(getattr(o, key), float)
        if float32:                   # the excess, a difference, only where it is finite (as _check_family)
            ok = np.isfinite(a) & (a != 0)
            assert np.array_equal(np.isfinite(a), np.isfinite(b)), key
            if tol:
                assert np.max(np.abs(b[ok] / a[ok] - 1), initial=0.0) < FLOAT32_TOLERANCE[tol], key
        else:
            close_with_nans(a, b, 1e-9, 0.0)


def test_s_family_cells_is_the_summary_of_the_family(s_problems, s_reference):
    """reference.s_family_cells, counted by hand from s_family_solve's roots: ok roots, the
    chosen root's numbers, the first root's status, the largest ok q_0, the check flag."""
    r, c = s_reference, ref.s_family_cells(*s_problems)
    P = len(r.choice)
    for q in range(P):
        mine = np.flatnonzero(r.problem == q)
        ok = mine[r.status[mine] == STATUS["ok"]]
        assert c.count[q] == len(ok) and c.solved[q] == r.solved[q]
        assert c.first_status[q] == (r.status[mine[0]] if len(mine) else -1)
        assert c.check[q] == int(np.any(r.check[mine] != 0))
        assert c.q0_max[q] == (np.max(r.q0[ok]) if len(ok) else 0.0)
        kept = np.flatnonzero(c.roots.problem == q)                  # the flagged problems' roots
        assert len(kept) == (len(mine) if c.check[q] else 0)
        if c.check[q]:
            assert np.array_equal(c.roots.delta[kept], r.delta[mine]) and np.array_equal(c.roots.n[kept], r.n[mine])
            assert (c.roots.choice[q] - kept[0] if c.roots.choice[q] >= 0 else -1) == \
                (r.choice[q] - mine[0] if r.choice[q] >= 0 else -1)
        if r.choice[q] >= 0:
            assert (c.energy[q], c.excess[q], c.n[q]) == (r.energy[r.choice[q]], r.excess[r.choice[q]],
                                                          r.n[r.choice[q]])
        else:
            assert np.isnan(c.energy[q]) and np.isnan(c.excess[q]) and c.n[q] == -1
    assert np.sum(c.count > 1) > 50 and np.any(c.first_status < 0) and np.any(c.count == 0)


def test_s_family_cells_every_backend(backend, s_problems, s_reference):
    """Every backend's s_family_cells (GPUs: summarised on the device) against the reference's."""
    _check_cells(ref.s_cells_of(s_reference, len(s_reference.choice)), backend.s_family_cells(*s_problems), False)


@pytest.mark.parametrize("cap,slice_problems", [(32, 1 << 18), (32, 100), (1, 150)],
                         ids=["one-slice", "slices", "overflow-fallback"])
def test_s_family_cells_on_device(gpu_cl, s_problems, s_reference, cap, slice_problems):
    """kernels/cl/s_family.cl's s_family_cells (P values copied back) against
    reference.s_family_cells: one slice, several, and problems of more roots than the cap
    (summarised on the host from the composition)."""
    from kernels.opencl.s_shape import s_family_device_cells
    o = s_family_device_cells(gpu_cl, *s_problems, cap=cap, slice_problems=slice_problems)
    _check_cells(ref.s_cells_of(s_reference, len(s_reference.choice)), o, gpu_cl.real == np.float32)
    big = np.asarray(s_problems[2]) > 64              # N > FAM_JMAX: by the composition
    e = s_family_device_cells(gpu_cl, *(np.asarray(v)[~big] for v in s_problems[:5]), cap=cap)
    assert len(e.count) == int(np.sum(~big))


@pytest.fixture(scope="session")
def s_reference_all(s_problems):
    """The reference's solve_all families of s_problems, once for every backend and float type."""
    return ref.s_family_solve(*s_problems, solve_all=True)


def test_s_family_solve_all_and_empty(gpu_cl, s_problems, s_reference_all):
    """solve_all: the candidates violating (83)/(84) solved too, as the reference; no problem,
    and problems of N = 1 (no n), give nothing."""
    r = s_reference_all
    assert np.any(np.isin(r.status, (STATUS["violates_83"], STATUS["violates_84"])))
    _check_family(r, gpu_cl.s_family_solve(*s_problems, solve_all=True), gpu_cl.real == np.float32)
    e = np.zeros(0)
    o = gpu_cl.s_family_solve(e, e, np.zeros(0, np.int64), e, e)
    assert len(o) == len(ref.SFamily._fields) and o.choice.shape == (0,) and all(len(v) == 0 for v in o[1:])
    o = gpu_cl.s_family_solve(np.ones(2), np.ones(2), np.ones(2, np.int64), -np.ones(2), np.ones(2))
    assert o.choice.tolist() == [-1, -1] and len(o.problem) == 0 and o.solved.tolist() == [0, 0]


def _hard_problems():
    """Problems beside the random ones, as s_family_solve takes them: far from the origin with
    short chords (the collapse check's origin), alpha near 1 (|p| up to 1e9: z out of the float
    range, roots flagged for the host's check), roots whose segments collapse, and empty
    families (theta1 = theta0: kappa (82) vanishes; N = 2)."""
    rng = np.random.default_rng(17)
    P = 240
    t0, t1 = rng.uniform(0.05, 1.45, (2, P))
    N = rng.choice([5, 12, 39, 60], P)
    alpha = rng.choice([-2.0, -1.0, -1.0 / 3, 0.5, 1.5, 3.0], P)
    p = 1.0 / (alpha - 1.0)
    origin = np.zeros(P)
    q = P // 6
    origin[:q] = 10.0 ** rng.uniform(8, 15, q)                                  # far, short chords
    p[q:2 * q] = 1.0 / np.where(np.arange(q) % 2, 1e-9, -1e-6)                  # alpha near 1
    origin[2 * q:3 * q] = 10.0 ** rng.uniform(12, 17, q)                        # at the rounding: collapsing
    N[2 * q:3 * q] = 39
    t1[3 * q:4 * q] = t0[3 * q:4 * q]                                           # kappa = 0 for n != N/2
    N[4 * q:4 * q + 10] = 2                                                     # n = 1 = N/2 only
    return t0, t1, N, p, np.ones(P), origin


@pytest.fixture(scope="module")
def s_hard():
    """The hard problems (_hard_problems)."""
    return _hard_problems()


@pytest.fixture(scope="session")
def s_hard_reference():
    """The reference's families of s_hard, once a run (every backend and device compares with
    them): all the problems, and those with |p| < 1e3 for float32 devices."""
    hard = _hard_problems()
    keep = np.flatnonzero(np.abs(hard[3]) < 1e3)
    sub = tuple(np.asarray(v)[keep] for v in hard)
    return (ref.s_family_solve(*hard[:5], origin=hard[5]), sub,
            ref.s_family_solve(*sub[:5], origin=sub[5]))


def test_s_family_solve_hard_cases(backend, s_hard, s_hard_reference):
    """Every backend's s_family_solve equals the reference row for row on the hard cases: n,
    slots, statuses, the collapse check, the choice; values within the float tolerances."""
    r = s_hard_reference[0]
    assert np.any(r.check == 1) and np.any(r.check == 0)
    assert np.any(r.status == STATUS["ok"]) and np.any(r.choice < 0)
    q = len(r.choice) // 6
    assert np.all(r.solved[3 * q:4 * q + 10] == 0)                 # empty: no candidate solved
    _check_family(r, backend.s_family_solve(*s_hard[:5], origin=s_hard[5]), False)


def test_s_family_on_device_hard_cases(gpu_cl, s_hard, s_hard_reference):
    """kernels/cl/s_family.cl on the hard cases (its q0, excess and check as the reference's)."""
    from kernels.opencl.s_shape import s_family_device
    if gpu_cl.real == np.float32:                       # near alpha = 1 float32 differs: compare the rest
        _, sub, r = s_hard_reference
        o = s_family_device(gpu_cl, *sub[:5], origin=sub[5])
    else:
        r = s_hard_reference[0]
        o = s_family_device(gpu_cl, *s_hard[:5], origin=s_hard[5])
    _check_family(r, o, gpu_cl.real == np.float32)


def test_s_family_candidates_float32_pairs(s_problems):
    """float32: the device's candidates (82) from hi + lo pairs decide (83)/(84) as float64 does:
    the same statuses as the reference's s_candidates on every n, also beside the thresholds."""
    if not OPENCL:
        pytest.skip("no OpenCL device")
    be = _opencl_as_gpu(OPENCL[0], True)
    th0, th1, N, p, ell = (np.asarray(v)[::2] for v in s_problems)     # half of them: the thresholds are per n
    P = len(N)
    n = np.full(P, 2)
    th1 = th1.copy()
    # theta_I = theta0 - n kappa within 1e-13 of 0 (84) or -pi/2 (83), on either side
    kap = (th0 + np.where(np.arange(P) % 2, np.pi / 2, 0.0) + np.where(np.arange(P) % 4 < 2, 3e-13, -3e-13)) / n
    th1 = th0 + kap * (N - 2 * n)
    keep = N - 2 * n > 0
    r = ref.s_family_solve(th0[keep], th1[keep], N[keep], p[keep], ell[keep], solve_all=True)
    o = be.s_family_solve(th0[keep], th1[keep], N[keep], p[keep], ell[keep], solve_all=True)
    # the roots of such nearly degenerate candidates may differ in float32; their statuses
    # (the candidates' (83)/(84) passed on) agree wherever both have the root
    key_r = {k: st for k, st in zip(zip(r.problem.tolist(), r.n.tolist(), r.slot.tolist()), r.status.tolist())}
    key_o = {k: st for k, st in zip(zip(o.problem.tolist(), o.n.tolist(), o.slot.tolist()), o.status.tolist())}
    both = set(key_r) & set(key_o)
    assert len(both) > 0.9 * len(key_r)
    assert {STATUS["violates_83"], STATUS["violates_84"]} <= {key_r[k] for k in both}
    assert all(key_r[k] == key_o[k] for k in both)


@pytest.fixture(scope="session")
def c_batches():
    pbs = Problems.from_list(random_problems(500, seed=43))
    frames = pbs.frames()
    rows = np.flatnonzero(~frames.is_s)
    c = c_inputs(pbs, frames, rows)
    mixed = (c.N, c.theta0, c.kappa, c.a, frames.ell[rows])
    w = bench.c_workload(37, alphas=dict(bench.S_MIXES)["alpha<1"])
    wc = w["curves"]
    # alpha nearer 1: every other curve with |1/a| > P_BIG (the grid's, c_bracket_roots), the others not
    near = np.where(np.arange(len(rows)) % 2 == 0, c.a / 100.0, c.a / 10.0)
    out = {"mixed": mixed, "bench": (wc.N, wc.theta0, wc.kappa, wc.a, w["problems"].frames().ell),
           "near1": (c.N, c.theta0, c.kappa, near, frames.ell[rows])}
    return {k: (v, ref.c_solve(*v)) for k, v in out.items()}


def _device_c_backends():
    out = [(lambda b=b, f=f: _opencl_as_gpu(b, f), f"{b}-as-gpu-{'float32' if f else 'float64'}")
           for b in OPENCL for f in (False, True)]

    def warp(f):
        be = get_backend("warp:cpu", float32=f)
        be.c_on_device = True
        return be
    out += [(lambda f=f: warp(f), f"warp:cpu-{'float32' if f else 'float64'}") for b in WARP for f in (False, True)]
    return out


@pytest.mark.parametrize("make", [m for m, _ in _device_c_backends()], ids=[i for _, i in _device_c_backends()])
@pytest.mark.parametrize("which", ["mixed", "bench", "near1"])
def test_c_solve_on_device(make, c_batches, which):
    """KernelBackend._c_solve_device (every step on the device) against reference.c_solve."""
    be = make()
    try:
        args, r = c_batches[which]
        o = be.c_solve(*args)
        held = be.c_solve(*args)                       # a second call while the first's vertices are held
    finally:
        if be.name == "warp:cpu":
            be.c_on_device = False
    assert np.array_equal(r[0], o[0]) and np.array_equal(r[7], o[7])
    assert r[8].shape == o[8].shape and o[8].dtype == be.real
    if be.real == np.float32:
        ok = r[7] == 0
        assert np.max(np.abs(o[1][ok] - r[1][ok]) / np.maximum(1.0, np.abs(r[1][ok]))) < FLOAT32_TOLERANCE["delta"]
        assert np.max(np.abs(o[4][ok] / r[4][ok] - 1)) < FLOAT32_TOLERANCE["energy"]
        assert np.nanmax(np.abs(o[8] - r[8])) < FLOAT32_TOLERANCE["z"]
        assert np.array_equal(np.isnan(o[8]), np.isnan(r[8]))
    else:
        close_with_nans(r[1], o[1], 1e-9, 1e-12)
        for j in (2, 3, 4, 5):
            close_with_nans(r[j], o[j], 1e-9, 0.0)
        close_with_nans(r[6], o[6], 0.0, 1e-9)
        close_with_nans(r[8], o[8], 1e-9, 1e-12)
    assert all(np.array_equal(x, y, equal_nan=True) for x, y in zip(o, held))
    assert not np.shares_memory(o[8], held[8])


def test_opencl_gpu_launch_remainder():
    """Work-groups of 128 and the remainder as one group at a global offset: every work-item
    runs once, for sizes below, at and above multiples of 128."""
    if not OPENCL:
        pytest.skip("no OpenCL device")
    be = _opencl_as_gpu(OPENCL[0], False)
    ref_be = get_backend("numpy")
    rng = np.random.default_rng(5)
    for C in (1, 127, 128, 129, 300):
        N = np.full(C, 39)
        n = rng.integers(1, 39, C)
        kappa, theta_i, status = ref.s_candidates(rng.uniform(0.05, 1.4, C), rng.uniform(0.05, 1.4, C), N, n)
        p = 1.0 / (rng.choice(bench.ALPHAS, C) - 1.0)
        delta = np.exp(rng.uniform(-3, 3, (C, 3)))
        args = (n, N, theta_i, kappa, p, np.ones(C), status)
        r, o = ref_be.s_evaluate(delta, *args), be.s_evaluate(delta, *args)
        scale = np.max(np.abs(r[0]), axis=1, keepdims=True) + 1.0
        np.testing.assert_allclose(o[0] / scale, r[0] / scale, rtol=0.0, atol=1e-12)
        assert np.array_equal(r[3], o[3])


@pytest.mark.parametrize("which", ["mixed", "bench", "near1"])
def test_c_one_root_split(c_batches, which):
    """The device paths' curves without a grid (KernelBackend._c_one_root) have the reference's
    root count, one or none; the random and the bench's curves all take it, those with |1/a| > P_BIG
    (near1) go to the grid."""
    if not OPENCL:
        pytest.skip("no OpenCL device")
    be = _opencl_as_gpu(OPENCL[0], False)
    (N, theta0, kappa, a, ell), r = c_batches[which]
    N = np.asarray(N)
    one, none = be._c_one_root(N, np.asarray(theta0, float), np.asarray(kappa, float), np.asarray(a, float),
                               ref.c_span(N, a))
    assert not np.any(one & none)
    assert np.all(r[0][one] == 1) and np.all(r[0][none] == 0)
    grid = ~(one | none)
    assert np.any(one) and np.array_equal(grid, np.abs(a) * ref.P_BIG < 1.0)


def test_c_kernel_calls_every_a_at_once_on_device():
    """On a backend that solves C on the device, c_kernel_calls makes one call per N (every a
    at once) and solve_c's rows are the numpy reference's, which is called per (N, a)."""
    if not OPENCL:
        pytest.skip("no OpenCL device")
    from explorer.pipeline.solve import c_kernel_calls, solve_c
    be = _opencl_as_gpu(OPENCL[0], False)
    pbs = Problems.from_list(random_problems(500, seed=43))
    frames = pbs.frames()
    curves = c_inputs(pbs, frames, np.flatnonzero(~frames.is_s))
    assert len(np.unique(curves.a)) > 1
    assert len(list(c_kernel_calls(curves, be))) == len(np.unique(curves.N))
    (r, rc), (o, oc) = solve_c(curves, get_backend("numpy")), solve_c(curves, be)
    assert np.array_equal(rc, oc)
    for key in ("problem", "order", "status"):
        assert np.array_equal(np.asarray(r[key]), np.asarray(o[key])), key
    close_with_nans(np.asarray(r["s"]), np.asarray(o["s"]), 1e-9, 1e-12)
    close_with_nans(np.asarray(r["energy"]), np.asarray(o["energy"]), 1e-9, 0.0)
