"""Warp kernels of the dLAC explorer: shared scalar helpers and the choice reduction.

The kernels (kernels/warp/s_shape.py, kernels/warp/c_shape.py, this module's choose_*) mirror the numpy
reference of the same name term by term (same formulas, same order of the sums over k), so
that float64 results agree to rounding; they are generic over float32/float64 (typing.Any,
instantiated for both by register_overloads).  Index arrays are int32.  Segment angles do not
depend on delta: `s_angle_table` / `c_angle_table` tabulate sin and cos once per candidate
(row-major, `row * J + j`) and the sums read the table.  kernels/opencl/cl/ holds the same in OpenCL.
"""
from __future__ import annotations

from typing import Any

import warp as wp

from ..status import STATUS

LOGE2 = 0.693147180559945309417232121458176568
# the status codes of kernels/status.py, as Warp constants
ST_OK = wp.constant(STATUS["ok"])
ST_Z_NONPOSITIVE = wp.constant(STATUS["z_nonpositive"])
ST_NON_FINITE = wp.constant(STATUS["non_finite"])
ST_Q0_NONPOSITIVE = wp.constant(STATUS["q0_nonpositive"])
P_BIG = wp.constant(32.0)          # reference.P_BIG: |1/a| beyond it, the sums near alpha = 1


# ---------------------------------------------------------------------------------------------
# scalar helpers
# ---------------------------------------------------------------------------------------------

@wp.func
def log1p_(x: Any):
    """log(1 + x) accurate for small x (Goldberg's correction)."""
    one = type(x)(1.0)
    u = one + x
    r = x
    if u != one:
        r = wp.log(u) * x / (u - one)
    return r


# The powers ((j + delta) / rho)^p of s_evaluate's sums as ev_exp(p ev_log(j + delta) - p
# ev_unit log(rho)): float32 in base 2, on CUDA by the special-function units' approximations
# (lg2/ex2.approx, about 2^-22 relative: the sums stay within the float32 tolerance), on the
# CPU by log2f/exp2f; float64 in base e by the accurate log and exp.
@wp.func_native("""
#if defined(__CUDA_ARCH__)
float r;
asm("lg2.approx.ftz.f32 %0, %1;" : "=f"(r) : "f"(x));
return r;
#else
return log2f(x);
#endif
""")
def ev_log(x: wp.float32) -> wp.float32: ...


@wp.func
def ev_log(x: wp.float64):  # noqa: F811 - the float64 overload
    return wp.log(x)


@wp.func_native("""
#if defined(__CUDA_ARCH__)
float r;
asm("ex2.approx.ftz.f32 %0, %1;" : "=f"(r) : "f"(x));
return r;
#else
return exp2f(x);
#endif
""")
def ev_exp(x: wp.float32) -> wp.float32: ...


@wp.func
def ev_exp(x: wp.float64):  # noqa: F811 - the float64 overload
    return wp.exp(x)


@wp.func
def ev_unit(x: wp.float32):
    """ev_log(y) / log(y): log2(e) for float32."""
    return wp.float32(1.44269504088896340735992468100189214)


@wp.func
def ev_unit(x: wp.float64):  # noqa: F811 - the float64 overload
    return wp.float64(1.0)


# (sin x, cos x): float32 on CUDA through one range reduction (sincosf; Warp's sin and cos each
# reduce the argument on their own), float64 by sin and cos.
@wp.func_native("""
#if defined(__CUDA_ARCH__)
float s, c;
sincosf(x, &s, &c);
return wp::vec2f(s, c);
#else
return wp::vec2f(sinf(x), cosf(x));
#endif
""")
def ev_sincos(x: wp.float32) -> wp.vec2f: ...


@wp.func
def ev_sincos(x: wp.float64):  # noqa: F811 - the float64 overload
    return wp.vec2d(wp.sin(x), wp.cos(x))


@wp.func
def turn_reset(x: wp.float32):
    """s_evaluate's angle recurrence restarts exactly every this many terms (float32)."""
    return 4


@wp.func
def turn_reset(x: wp.float64):  # noqa: F811 - the float64 overload
    return 32


@wp.func
def expm1_(x: Any):
    """exp(x) - 1 accurate for small x (Kahan's correction)."""
    one = type(x)(1.0)
    u = wp.exp(x)
    r = u - one
    if u == one:
        r = x
    elif r != -one and wp.isfinite(u):
        r = r * x / wp.log(u)
    return r


@wp.func
def sign_(f: Any):
    """numpy.sign: -1, 0, +1, NaN for NaN."""
    r = f * type(f)(0.0)
    if f > type(f)(0.0):
        r = type(f)(1.0)
    if f < type(f)(0.0):
        r = type(f)(-1.0)
    return r


@wp.func
def logaddexp_(x: Any, y: Any):
    """numpy.logaddexp for finite x, y."""
    r = x + type(x)(LOGE2)
    if x != y:
        tmp = x - y
        if tmp > type(x)(0.0):
            r = x + log1p_(wp.exp(-tmp))
        else:
            r = y + log1p_(wp.exp(tmp))
    return r


@wp.func
def grid_point(lo: Any, hi: Any, m: int, num: int):
    """lo + (hi - lo) * numpy.linspace(0, 1, num)[m]."""
    u = type(lo)(1.0)
    if m < num - 1:
        u = type(lo)(m) * (type(lo)(1.0) / type(lo)(num - 1))
    return lo + (hi - lo) * u


@wp.func
def insert_bracket(lo: wp.array(dtype=Any), hi: wp.array(dtype=Any), base: int, cnt: int,
                   R: int, a: Any, b: Any):
    """Insert [a, b] into the row sorted by lo (ties keep the order found); keep the R lowest."""
    i = cnt
    while i > 0:
        if lo[base + i - 1] <= a:
            break
        if i < R:
            lo[base + i] = lo[base + i - 1]
            hi[base + i] = hi[base + i - 1]
        i -= 1
    if i < R:
        lo[base + i] = a
        hi[base + i] = b
    return wp.min(cnt + 1, R)


@wp.func
def partition_point(pts: wp.array(dtype=Any), row: int, i: int, q: int, end: Any):
    """The cascades' point after step i: pts[row + i] of the q kept zeros, else the interval's end."""
    x = end
    if i < q:
        x = pts[row + i]
    return x


@wp.func
def add_zero_point(lo: wp.array(dtype=Any), hi: wp.array(dtype=Any), row: int, cnt: int, k: int, x: Any):
    """The cascades' zero at a point x itself: slot cnt of lo (and of hi at the last level k = 0);
    the new count."""
    if k == 0:
        hi[row + cnt] = x
    lo[row + cnt] = x
    return cnt + 1


@wp.func
def clear_brackets(lo: wp.array(dtype=Any), hi: wp.array(dtype=Any), row: int, cnt: int, R: int, nan: Any):
    """lo/hi[row + cnt:row + R] = nan: the scratch a cascade left in a row's unused slots."""
    for i in range(cnt, R):
        lo[row + i] = nan
        hi[row + i] = nan


@wp.func
def sign_changes(tab: wp.array(dtype=Any), base: int, count: int, sign_tol: Any):
    """reference.sign_changes of tab[base:base+count]: S^- (zeros skipped), -1 if unsure."""
    zero = sign_tol * type(sign_tol)(0.0)
    last = zero
    sc = int(0)
    unsure = int(0)
    for m in range(count):
        v = tab[base + m]
        if wp.abs(v) < sign_tol:
            unsure = 1
        sv = sign_(v)
        if sv * last < zero:
            sc += 1
        if sv != zero:
            last = sv
    if unsure == 1:
        sc = -1
    return sc


@wp.func
def sign_changes_max(tab: wp.array(dtype=Any), base: int, count: int, sign_tol: Any):
    """The largest S^- of tab[base:base+count] over the signs of its entries within sign_tol of
    0, each of which may be positive or negative (docs/design_map.md (190); OpenCL dlac.h's
    sign_changes_max): bp / bm the most changes so far ending on a positive / a negative entry."""
    zero = sign_tol * type(sign_tol)(0.0)
    bp = int(-1)
    bm = int(-1)
    for m in range(count):
        v = tab[base + m]
        wild = wp.abs(v) < sign_tol
        np_ = wp.max(wp.max(bp, bm + 1), 0)
        nm_ = wp.max(wp.max(bm, bp + 1), 0)
        if wild or v > zero:
            bp = np_
        if wild or v < zero:
            bm = nm_
    return wp.max(wp.max(bp, bm), 0)


@wp.func
def derivatives(p: Any):
    """reference._derivatives: ceil(p) for p > 0, else 0."""
    m = int(0)
    if p > type(p)(0.0):
        m = int(wp.ceil(p))
    return m


@wp.func
def root_bound(changes: int, p: Any):
    """reference.s_root_bound / c_root_bound from S^- (reference._one_or_rolle): S^- where it is
    at most 1 (every p), else + ceil(p) for p > 0; -1 if unknown."""
    b = changes
    if changes >= 2:
        b = changes + derivatives(p)
    return b


@wp.func
def max_nan(r: Any, x: Any):
    """numpy.maximum: NaN wins."""
    out = wp.max(r, x)
    if wp.isnan(r) or wp.isnan(x):
        out = r + x
    return out


@wp.func
def riccati_(Qm: Any, Q: Any, Qp: Any):
    """(91) left side at one interior vertex: (u_k)^a + 1/(u_{k-1})^a."""
    return Qp / Q + type(Q)(1.0) / (Q / Qm)


@wp.kernel
def choose_min(problem: wp.array(dtype=wp.int32), energy: wp.array(dtype=Any),
               status: wp.array(dtype=wp.int32), best: wp.array(dtype=Any)):
    i = wp.tid()
    if status[i] == ST_OK:
        wp.atomic_min(best, problem[i], energy[i])


@wp.kernel
def choose_index(problem: wp.array(dtype=wp.int32), energy: wp.array(dtype=Any),
                 status: wp.array(dtype=wp.int32), best: wp.array(dtype=Any),
                 choice: wp.array(dtype=wp.int32)):
    i = wp.tid()
    e = energy[i]
    if status[i] == ST_OK and wp.isfinite(e) and e == best[problem[i]]:
        wp.atomic_min(choice, problem[i], i)


KERNELS = ("choose_min", "choose_index")


def register_overloads(module, real) -> None:
    """Instantiate every generic kernel of a module for one float type before the module is
    built, so that it (and Warp's kernel cache entry) does not depend on the order of launches."""
    for name in module.KERNELS:
        k = getattr(module, name)
        types = {}
        for arg in k.adj.args:
            t = arg.type
            if wp.types.is_array(t) and t.dtype is Any:
                t = wp.array(dtype=real)
            elif t is Any:
                t = real
            types[arg.label] = t
        wp.overload(k, types)
