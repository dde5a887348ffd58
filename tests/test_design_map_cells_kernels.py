"""The design map's cells kernels: C (reference.c_cells, c_solve_cells; the kernel c_cells of
OpenCL and Warp) and S (reference.s_cells_of_rows, the kernel of the same name: s_solve's rows
summarised where they lie, Warp's s_family_cells with cells_on_device): each kernel against its
numpy reference on real and crafted rows on every backend, and the device paths (GPU paths run
on the CPU drivers here) as the summary of the same backend's composition."""
from __future__ import annotations

import numpy as np
import pytest

from explorer.model.problems import Problems
from explorer.pipeline.candidates import c_inputs
from kernels import available_backends, get_backend
from kernels import reference as ref
from kernels.reference import STATUS

from problems import close_with_nans, random_problems
from support import usable_backends


@pytest.fixture(scope="module")
def curves():
    pbs = Problems.from_list(random_problems(400, seed=29))
    fr = pbs.frames()
    rows = np.flatnonzero(~fr.is_s & ~fr.straight)
    c = c_inputs(pbs, fr, rows)
    origin = np.maximum(np.abs(fr.ox[rows]), np.abs(fr.oy[rows]))
    return c.N, c.theta0, c.kappa, c.a, c.ell, fr.ell[rows], origin


@pytest.fixture(scope="module")
def rows(curves):
    """c_solve's rows of the curves, and crafted curves after them: a non-finite energy, a
    segment below MIN_SEGMENT, q_0 l beyond the float range, an ok root not clear of
    collapsing (origin far off), two ok roots of one key (the lower slot wins), none ok."""
    N, theta0, kappa, a, ell, world, origin = curves
    out = ref.c_solve(N, theta0, kappa, a, ell)
    s, beta, q0, energy, status = (np.array(out[i]) for i in (1, 2, 3, 4, 7))
    R = s.shape[1]
    ok1 = np.flatnonzero((out[0] == 1) & (status[:, 0] == STATUS["ok"]))[:6]
    base = [v[ok1].copy() for v in (s, beta, q0, energy, status)]
    Nc, wc, oc = N[ok1].copy(), world[ok1].copy(), origin[ok1].copy()
    base[3][0, 0] = np.inf                                   # energy not finite
    base[2][1, 0] = 1e-305                                   # q_0 min(1, beta) < MIN_SEGMENT
    base[1][1, 0] = 0.5
    base[2][2, 0], wc[2] = 1e200, 1e200                      # q_0 l overflows
    oc[3] = 1e17                                             # not clear of collapsing: check
    for v in base:                                           # a second root, the same key, slot 1
        v[4, 1] = v[4, 0]
    base[4][5, 0] = STATUS["z_nonpositive"]                  # the first root not ok
    s2, b2, q2, e2, st2 = (np.concatenate([x, y]) for x, y in zip((s, beta, q0, energy, status), base))
    return s2, b2, q2, e2, st2, np.concatenate([N, Nc]), np.concatenate([world, wc]), np.concatenate([origin, oc]), R


def test_c_cells_reference_on_the_crafted_curves(rows):
    s, beta, q0, energy, status, N, ell, origin, R = rows
    c = ref.c_cells(s, beta, q0, energy, status, N, ell, origin)
    k = len(N) - 6
    assert c.count[k] == 0 and c.first_status[k] == STATUS["non_finite"] and c.choice[k] == -1
    assert c.count[k + 1] == 0 and c.first_status[k + 1] == STATUS["non_finite"]
    # q_0 l beyond the float range: never clear of collapsing either (the host solves it again)
    assert c.count[k + 2] == 0 and c.first_status[k + 2] == STATUS["non_finite"] and c.check[k + 2] == 1
    assert c.check[k + 3] == 1 and c.count[k + 3] == 1
    assert c.count[k + 4] == 2 and c.choice[k + 4] == 0
    assert c.first_status[k + 5] == STATUS["z_nonpositive"] and c.count[k + 5] == 0 and np.isnan(c.energy[k + 5])
    assert np.sum(c.check[:k]) == 0 and np.sum(c.count[:k]) > 100 and np.any(c.first_status[:k] == -1)
    ok = c.choice >= 0
    assert np.array_equal(c.s[ok], s[ok, c.choice[ok]]) and np.all(np.isnan(c.s[~ok]))


def test_c_cells_kernel_matches_its_reference(backend, rows):
    s, beta, q0, energy, status, N, ell, origin, R = rows
    want = ref.c_cells(s, beta, q0, energy, status, N, ell, origin)
    got = backend.c_cells(s, beta, q0, energy, status, N, ell, origin)
    for name, w, g in zip(ref.CCells._fields, want, got):
        assert np.array_equal(w, g, equal_nan=True), name


def _device_paths():
    """(id, make): the GPU paths of the device backends installed here, on their CPU drivers."""
    out = []
    names = [b for b in usable_backends() if b.startswith("opencl:pocl")][:1]
    if names:
        def cl(name=names[0]):
            from kernels.opencl.backend import OpenCLBackend, opencl_devices
            return OpenCLBackend(name, dict(opencl_devices())[name], False, as_gpu=True)
        out.append(("opencl-as-gpu", cl))
    if "warp:cpu" in available_backends():
        def warp():
            be = get_backend("warp:cpu")
            be = type(be).__new__(type(be))
            be.__dict__.update(get_backend("warp:cpu").__dict__)
            be.c_on_device = True                            # a copy: the registry's stays as it is
            return be
        out.append(("warp:cpu-on-device", warp))
    return out


@pytest.mark.parametrize("which", ["backend"] + [i for i, _ in _device_paths()])
def test_c_solve_cells_is_the_summary_of_c_solve(backend, curves, which):
    """c_solve_cells equals c_cells of the same backend's c_solve rows exactly (on the device
    paths: the same kernels up to c_evaluate_rows, then c_cells, nothing else copied back), and
    the reference's within the rounding of the roots."""
    if which != "backend":
        if backend.name != "numpy":
            pytest.skip("the device paths run once (with the numpy parameter)")
        backend = dict(_device_paths())[which]()
    N, theta0, kappa, a, ell, world, origin = curves
    got = backend.c_solve_cells(*curves)
    out = backend.c_solve(N, theta0, kappa, a, ell)
    want = ref.c_cells(out[1], out[2], out[3], out[4], out[7], N, world, origin)
    for name, w, g in zip(ref.CCells._fields, want, got):
        assert np.array_equal(w, g, equal_nan=True), name
    r = ref.c_solve_cells(*curves)
    for name in ("count", "choice", "first_status", "check"):
        assert np.array_equal(getattr(r, name), getattr(got, name)), name
    close_with_nans(r.s, got.s, 1e-9, 1e-12)
    close_with_nans(r.energy, got.energy, 1e-12, 0.0)
    assert np.sum(got.count) > 100


@pytest.fixture(scope="module")
def s_rows():
    """s_solve's rows (the reference's) of the S candidates of a design grid, with ends near
    and far off (the collapse check flags problems there), as s_family_compose builds them."""
    from explorer.pipeline.design import grid_problems
    from explorer.pipeline.solve import s_inputs
    ax = np.linspace(-90.0, 90.0, 24)
    out = []
    for start, end in (((0.0, 0.0), (1.0, 0.0)), ((1e10, 0.0), (1e10 + 1e-3, 0.0))):
        pb = grid_problems(ax, ax, -0.6067, 20, start, end)
        fr = pb.frames()
        theta0, theta1, N, p, origin = s_inputs(pb, fr, np.flatnonzero(fr.is_s & ~fr.straight))
        n, kappa, theta_i, status, idx, pi = ref.s_family_candidates(theta0, theta1, N)
        r = ref.s_solve(n[idx], N[pi], theta_i[idx], kappa[idx], p[pi], np.ones(len(idx)), status[idx])
        start_ = np.searchsorted(pi, np.arange(len(N) + 1))
        out.append(((start_, n[idx], N[pi], p[pi], origin[pi], r[1], r[3], r[4], r[5]),
                    (theta0, theta1, N, p, np.ones(len(N)), origin)))
    return out


def test_s_cells_of_rows_is_the_summary_of_the_family(s_rows):
    """reference.s_cells_of_rows on s_solve's rows is s_cells_of of s_family_solve."""
    for rows, problems in s_rows:
        got = ref.s_cells_of_rows(*rows)
        fam = ref.s_family_solve(*problems)
        want = ref.s_cells_of(fam, len(problems[2]))
        for name in ("count", "first_status", "q0_max", "check", "energy"):
            assert np.array_equal(getattr(want, name), getattr(got, name), equal_nan=True), name
        has = got.choice_c >= 0
        assert np.array_equal(rows[1][got.choice_c[has]], want.n[has]) and np.all(want.n[~has] == -1)
        assert np.sum(got.count) > 100 and np.any(got.check == 0)
        if problems[5].max() > 1.0:                    # ends far off: problems for the host's checks
            assert np.sum(got.check != 0) > 10


def test_s_cells_of_rows_kernel_matches_its_reference(backend, s_rows):
    """Every field exactly but q_0 (the device's exp and log: an ulp or so; its largest only
    decides whether q_0 l leaves the float range)."""
    for rows, _ in s_rows:
        want = ref.s_cells_of_rows(*rows)
        got = backend.s_cells_of_rows(*rows)
        for name, w, g in zip(ref.SRowCells._fields, want, got):
            if name == "q0_max":
                close_with_nans(w, g, 1e-14, 0.0)
            else:
                assert np.array_equal(w, g, equal_nan=True), name


def test_warp_s_family_cells_on_the_device_is_the_composed_summary(s_rows):
    """Warp's s_family_cells with cells_on_device (CUDA's path, run on warp:cpu): s_solve, the
    kernel s_cells_of_rows and the flagged problems' roots equal the composition's summary (q0_max
    to 8 ulp: where numpy takes its own AVX-512 exp/log, they are not the C library's that Warp's
    CPU kernels call)."""
    if "warp:cpu" not in available_backends():
        pytest.skip("warp is not installed here")
    w = get_backend("warp:cpu")
    dev = type(w).__new__(type(w))
    dev.__dict__.update(w.__dict__, cells_on_device=True)
    for _, problems in s_rows:
        want = w.s_family_cells(*problems[:5], origin=problems[5])
        got = dev.s_family_cells(*problems[:5], origin=problems[5])
        for name, a, b in zip(ref.SCells._fields[:8], want[:8], got[:8]):
            if name == "q0_max":       # (78) by Warp's exp/log in the kernel, by numpy's on the host
                np.testing.assert_allclose(b, a, rtol=8 * np.finfo(float).eps, atol=0, err_msg=name)
                continue
            assert np.array_equal(a, b, equal_nan=True), name
        assert len(got.roots.problem) == len(want.roots.problem)
        for name, a, b in zip(ref.SFamily._fields, want.roots, got.roots):
            assert np.array_equal(a, b, equal_nan=True), name


def test_kept_device_inputs_are_never_stale():
    """KernelBackend._keep hands back the kept device copy only where the host array equals the
    kept one exactly, and a map solved after another (alpha changed, then an axis changed, then
    back) with the inputs kept on the device equals the map of a backend that keeps nothing
    (Warp's CUDA route on warp:cpu)."""
    if "warp:cpu" not in available_backends():
        pytest.skip("warp is not installed here")
    from explorer.pipeline.design import design_cells
    w = get_backend("warp:cpu")

    def device_route():
        dev = type(w).__new__(type(w))
        dev.__dict__.update({k: v for k, v in w.__dict__.items() if k != "_kept"}, c_on_device=True,
                            cells_on_device=True)
        return dev
    dev = device_route()
    a = np.linspace(0.0, 1.0, 7)
    d1 = dev._keep("t", a)
    assert dev._keep("t", a.copy()) is d1
    b = a.copy()
    b[3] = np.nextafter(b[3], 2.0)                         # one ulp: a fresh upload
    d2 = dev._keep("t", b)
    assert d2 is not d1 and np.array_equal(d2.numpy(), b)
    assert dev._keep("t", b.astype(np.float32)) is not d2  # another dtype: a fresh upload
    z = np.array([0.0, 1.0, np.nan])
    dz = dev._keep("z", z)
    assert dev._keep("z", z.copy()) is dz                   # the same bits, NaN included: kept
    mz = z.copy()
    mz[0] = -0.0                                            # equal under ==, other bits: a fresh upload
    dm = dev._keep("z", mz)
    assert dm is not dz and np.signbit(dm.numpy()[0])
    ax0, ax1 = np.linspace(-170, 170, 13), np.linspace(-89, 89, 11)
    ax1b = ax1.copy()
    ax1b[4] += 1.0
    for alpha, t1 in ((-2 / 3, ax1), (-0.5, ax1), (-0.5, ax1b), (1.7, ax1b), (-2 / 3, ax1)):
        got = design_cells(ax0, t1, alpha, 16, (0.0, 0.0), (1.0, 0.0), backend=dev)
        want = design_cells(ax0, t1, alpha, 16, (0.0, 0.0), (1.0, 0.0), backend=device_route())
        for k in ("count", "energy", "excess", "n", "status"):
            assert np.array_equal(getattr(got, k), getattr(want, k), equal_nan=True), (alpha, k)
    assert len(dev._kept) > 5                                # the map's inputs were kept
