"""The inline vector log/exp of kernels/opencl/cl/vec_math.h (the powers of every CPU vector kernel)
against numpy, in ulps, on each OpenCL CPU driver and both float types, with the AVX-512
exponent split where the driver has it and with the portable one (DLAC_PORTABLE_SPLIT)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import DEVICE_BACKENDS
from kernels import get_backend
from kernels.opencl.backend import _program_sources

CPU_OPENCL = [n for n in DEVICE_BACKENDS if n.startswith("opencl")]

PROBE = """#include "dlac.h"
#include "vec_math.h"
__kernel void probe(__global const real *x, __global const real *y, __global real *lx, __global real *ey) {
    size_t i = get_global_id(0);
    VSTORE(logv(VLOAD(i, x)), i, lx);
    VSTORE(expv(VLOAD(i, y)), i, ey);
}
"""


def _run(be, x, y, extra=()):
    cl = be.cl
    inc, _ = _program_sources()
    opts = ["-I", inc, "-w", *extra] + (["-cl-single-precision-constant"] if be.real == np.float32 else ["-DDLAC_FP64"])
    prg = cl.Program(be.ctx, PROBE).build(options=opts)
    mf = cl.mem_flags
    bx = cl.Buffer(be.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=x)
    by = cl.Buffer(be.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=y)
    lx, ey = np.empty_like(x), np.empty_like(y)
    bl, be_ = cl.Buffer(be.ctx, mf.WRITE_ONLY, lx.nbytes), cl.Buffer(be.ctx, mf.WRITE_ONLY, ey.nbytes)
    prg.probe(be.queue, (len(x) // be._vector_width(),), None, bx, by, bl, be_)
    cl.enqueue_copy(be.queue, lx, bl)
    cl.enqueue_copy(be.queue, ey, be_)
    return lx, ey


def _ulps(got, want, real):
    want = want.astype(real)       # numpy in float64, rounded: within 0.5 ulp of the exact value
    return np.abs(got.astype(np.float64) - want.astype(np.float64)) / np.spacing(np.abs(want)).astype(np.float64)


@pytest.mark.parametrize("split", [(), ("-DDLAC_PORTABLE_SPLIT",)], ids=["native", "portable"])
@pytest.mark.parametrize("float32", [False, True], ids=["float64", "float32"])
@pytest.mark.parametrize("name", CPU_OPENCL)
def test_vector_log_exp_within_2_ulp(name, float32, split):
    be = get_backend(name, float32=float32)
    if be.gpu:
        pytest.skip("vec_math.h serves the CPU drivers' vector kernels only")
    real = be.real
    rng = np.random.default_rng(5)
    n = 16 * 20000
    lim = 700.0 if real == np.float64 else 80.0
    x = np.exp(rng.uniform(-lim, lim, n))
    x[: n // 2] = rng.uniform(2 ** -0.5, 2 ** 0.5, n // 2)       # the reduced range, log near 0
    y = -np.exp(rng.uniform(-20.0, np.log(lim), n))              # expv's domain of both floats: x <= 0
    y[: n // 4] = rng.uniform(-0.5 * np.log(2.0), 0.0, n // 4)
    x, y = x.astype(real), y.astype(real)
    lx, ey = _run(be, x, y, split)
    ulp_log = _ulps(lx, np.log(x.astype(np.float64)), real)
    want = np.exp(y.astype(np.float64))
    normal = want > np.finfo(real).tiny
    ulp_exp = _ulps(ey[normal], want[normal], real)
    assert ulp_log.max() <= 2.0, f"logv: {ulp_log.max():.1f} ulp at x = {x[np.argmax(ulp_log)]!r}"
    assert ulp_exp.max() <= 2.0, f"expv: {ulp_exp.max():.1f} ulp at y = {y[normal][np.argmax(ulp_exp)]!r}"
    assert np.mean(ulp_exp) < 0.5 and np.mean(ulp_log) < 0.5


@pytest.mark.parametrize("float32", [False, True], ids=["float64", "float32"])
@pytest.mark.parametrize("name", CPU_OPENCL)
def test_vector_log_exp_splits_agree(name, float32):
    """The AVX-512 split (getexp / getmant / scalef) and the portable one give the same bits
    on positive normal arguments (where a driver has no AVX-512, both are the portable one)."""
    be = get_backend(name, float32=float32)
    if be.gpu:
        pytest.skip("vec_math.h serves the CPU drivers' vector kernels only")
    rng = np.random.default_rng(6)
    lim = 700.0 if be.real == np.float64 else 80.0
    x = np.exp(rng.uniform(-lim, lim, 16 * 4000)).astype(be.real)
    y = (-np.exp(rng.uniform(-20.0, np.log(lim), 16 * 4000))).astype(be.real)
    a, b = _run(be, x, y), _run(be, x, y, ("-DDLAC_PORTABLE_SPLIT",))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
