"""Host side shared by the device backends: the operations of kernels.reference, written once.

A device backend (Warp, OpenCL) supplies six primitives -- `_put` (numpy -> device), `_empty`,
`_launch(kernel_name, dim, args)`, `_sync` (wait for the launches), `_get` (device -> numpy)
and `_choose` -- and inherits every
operation with the reference's name and signature: numpy arrays in, numpy arrays out (in the
backend's float type).  Kernel names and argument orders are the same in every backend.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import reference as ref

T_LIMIT = {np.float64: ref.T_LIMIT, np.float32: 80.0}         # |log delta| inside the float range
REFINE_TOL = {np.float64: ref.REFINE_TOL, np.float32: 1e-6}
DIP_TOL = {np.float64: ref.DIP_TOL, np.float32: 1e-5}         # rounding noise of the sums
SIGN_TOL = {np.float64: ref.SIGN_TOL, np.float32: 1e-6}       # untrusted signs of the root bound

END_TOL = {np.float64: 1e-12, np.float32: 1e-5}            # (72) at -S or S this close to 0: no trusted sign


def sign_count(N, theta0, kappa):
    """reference.c_sign_changes without the sines of every k: S^-(c) of c_k = sin(theta0 -
    k kappa), k = 0..N, is the number of multiples of pi strictly between theta0 - N kappa and
    theta0 (the angles are monotone in k, and a step |kappa| < pi/2 crosses at most one).  A
    sine within SIGN_TOL of 0 can only be an end's (c_0, c_N) or, where one multiple m pi lies
    inside the range (S^- = 1; more go to the grid anyway), at the k next to k* = (theta0 -
    m pi) / kappa, where |sin(theta0 - k kappa)| is the distance |kappa| |k* - k| to within its
    cube and the rounding: 1.01 SIGN_TOL on it finds every sine the reference flags (and the
    few within 1 % above it).  Such a sine is harmless when it is the only one near 0 (S^- is 1
    whatever its sign: symmetric data, theta1 = -theta0, put it at k = N/2); the reference
    (c_sign_changes) sends every curve with a sine near 0 to the grid.  Returns (S^-, unsure,
    c_0, c_N), unsure also where |kappa| >= pi/2 (the grid decides there)."""
    N = np.asarray(N, np.float64)
    theta0, kappa = np.asarray(theta0, np.float64), np.asarray(kappa, np.float64)
    end = theta0 - N * kappa
    c0, cN = np.sin(theta0), np.sin(end)
    mA = np.floor(np.minimum(theta0, end) / np.pi)
    changes = np.maximum(0.0, np.ceil(np.maximum(theta0, end) / np.pi) - mA - 1.0).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # kappa subnormal: inf
        ks = (theta0 - (mA + 1.0) * np.pi) / kappa                 # the one multiple inside
        frac = ks - np.floor(ks)
        d = np.abs(kappa) * np.minimum(frac, 1.0 - frac)
    unsure = (np.abs(c0) < ref.SIGN_TOL) | (np.abs(cN) < ref.SIGN_TOL) | (np.abs(kappa) >= 0.5 * np.pi)
    # a sine near 0 at the one interior crossing lies between trusted sines of opposite signs
    # (its neighbours are |kappa| - d from the crossing): S^- = 1 whatever its sign, so only a
    # |kappa| small enough to leave a neighbour untrusted too makes the count unsure
    lone = np.abs(kappa) > 2.02 * ref.SIGN_TOL
    unsure |= (changes == 1) & (d < 1.01 * ref.SIGN_TOL) & ~lone
    return changes, unsure, c0, cN



def s_cells_composed(be, idx, cells, theta0, theta1, N, p, ell, origin, grid, max_roots, solve_all) -> ref.SFamily:
    """Problems idx of a map's batch through reference.s_family_compose on be's s_solve and
    s_choose (those flagged for the host's checks, or beyond a device kernel's reach): their cells
    written into `cells` (the first eight fields of reference.SCells, indexed by the batch's
    problems) and their roots returned as a part of the batch's SFamily (choice -1 elsewhere)."""
    fb = ref.s_family_compose(be.s_solve, be.s_choose, theta0[idx], theta1[idx], N[idx], p[idx], ell[idx],
                              origin[idx], grid=grid, max_roots=max_roots, solve_all=solve_all)
    sc = ref.s_cells_of(fb, len(idx))
    for dst, v in zip(cells, sc[:8]):
        dst[idx] = v
    r = sc.roots
    pc = np.full(len(cells[0]), -1, np.int64)
    pc[idx] = r.choice
    return ref.SFamily(pc, idx[np.asarray(r.problem, np.int64)], *r[2:14], cells[7])


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """a and b are the same array bit for bit: dtype, shape and bytes (np.array_equal would take
    -0.0 for 0.0 and never match a NaN)."""
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(
        np.ascontiguousarray(a).reshape(-1).view(np.uint8), np.ascontiguousarray(b).reshape(-1).view(np.uint8))

class KernelBackend:
    """Base of the device backends; subclasses set name, device_name, fp64, real."""

    name = "?"
    device_name = "?"
    driver = ""             # the framework's and the device driver's versions (provenance)
    fp64 = True
    real = np.float64
    # work per kernel call in a sweep (explorer.pipeline.sweep.Limits): candidates, and candidate-segments
    # (each candidate of N has N + 1 terms; the angle tables take 16 bytes per segment in float64)
    slice_candidates = 1 << 14
    slice_segments = 1 << 22
    # host threads that split a fused solve's rows (a backend whose launches run on one CPU
    # thread, as Warp's CPU device, sets it to the cores); MIN_ROWS_PER_THREAD keeps small
    # batches whole
    threads = 1
    MIN_ROWS_PER_THREAD = 512
    # s_choose of at most this many rows runs on the host (reference.s_choose, the same index):
    # a device's two launches and copies cost more (0.25 ms on warp:cpu for 48 rows, a drag's family)
    HOST_CHOOSE_ROWS = 4096

    @property
    def float_type(self) -> str:
        return np.dtype(self.real).name

    def __repr__(self):
        return f"<{type(self).__name__} {self.name} ({self.device_name}, {self.float_type})>"

    # ---- conversions -----------------------------------------------------------------------
    def _r(self, v, shape=None):
        a = np.ascontiguousarray(np.asarray(v, dtype=self.real))
        return a if shape is None else a.reshape(shape)

    @staticmethod
    def _i(v):
        return np.ascontiguousarray(np.asarray(v, dtype=np.int32))

    def _scalar(self, v):
        return self.real(v)

    # ---- inputs kept on the device between calls (the design map's frames) ----------------
    KEEP_SLOTS = 64

    def _keep(self, slot, host):
        """A device copy of `host` kept under `slot` across calls: the kept one where `host`
        equals the kept host copy exactly (dtype, shape, np.array_equal: never stale), else a
        fresh upload, kept.  A map's frames change alpha only: its angles, N, n, ell, origin
        stay on the device, only p (and C's brackets) go up again."""
        host = np.ascontiguousarray(host)
        kept = self.__dict__.setdefault("_kept", {})
        k = kept.get(slot)
        if k is not None and _same_bits(k[0], host):
            return k[1]
        if len(kept) >= self.KEEP_SLOTS and slot not in kept:
            kept.pop(next(iter(kept)))
        dev = self._put(host)
        kept[slot] = (host.copy(), dev)
        return dev

    def _kept_table(self, slot, make, *host):
        """make()'s device arrays kept under `slot` while the host arrays it depends on equal the
        kept copies exactly (as _keep): a map's angle tables, not launched again a frame."""
        host = [np.ascontiguousarray(h) for h in host]
        kept = self.__dict__.setdefault("_kept", {})
        k = kept.get(slot)
        if k is not None and len(k[0]) == len(host) and all(_same_bits(a, b) for a, b in zip(k[0], host)):
            return k[1]
        out = make()
        kept[slot] = ([h.copy() for h in host], out)
        return out

    def _put_many(self, *arrays):
        """Device copies of several host arrays (a backend may pack them into one upload)."""
        return [self._put(a) for a in arrays]

    def _dev(self, a, slot=None):
        """A kernel argument: a device array as it is, a host array put (kept under slot if any)."""
        if not isinstance(a, np.ndarray):
            return a
        return self._put(a) if slot is None else self._keep(slot, a)

    # ---- angle tables ----------------------------------------------------------------------
    def _s_table(self, n, N, theta_i, kappa, keep=None):
        """sin/cos(theta_I + j kappa), j = 0..J-1 per candidate, J = max(n, N - n) + 1 (keep: a
        slot name, the tables kept on the device while n, N, theta_I, kappa are the same)."""
        J = int(np.max(np.maximum(n, N - n))) + 1
        C = len(n)

        def make():
            sin_t, cos_t = self._empty(C * J, self.real), self._empty(C * J, self.real)
            self._launch("s_angle_table", C * J, [self._dev(self._r(theta_i) if isinstance(theta_i, np.ndarray)
                                                            else theta_i),
                                                  self._dev(self._r(kappa) if isinstance(kappa, np.ndarray) else kappa),
                                                  np.int32(J), sin_t, cos_t])
            return sin_t, cos_t, J
        if keep is None:
            return make()
        return self._kept_table(keep + ".s_table", make, self._i(n), self._i(N), self._r(theta_i), self._r(kappa))

    def _c_table(self, N, theta0, kappa):
        """sin/cos(theta0 - k kappa), k = 0..max N per problem."""
        J = int(np.max(N)) + 1
        B = len(N)
        sin_t, cos_t = self._empty(B * J, self.real), self._empty(B * J, self.real)
        self._launch("c_angle_table", B * J, [self._put(self._r(theta0)), self._put(self._r(kappa)),
                                              np.int32(J), sin_t, cos_t])
        return sin_t, cos_t, J

    def _in_threads(self, fn, rows, arrays, **kw):
        """fn(*arrays, **kw) -> tuple of arrays with `rows` leading rows, computed on up to
        self.threads contiguous row ranges at once (the launches release the GIL)."""
        T = min(self.threads, rows // self.MIN_ROWS_PER_THREAD)
        if T <= 1:
            return fn(*arrays, **kw)
        cuts = np.linspace(0, rows, T + 1).astype(int)
        with ThreadPoolExecutor(T) as pool:
            parts = list(pool.map(lambda i: fn(*(a[cuts[i]:cuts[i + 1]] for a in arrays), **kw), range(T)))
        return tuple(np.concatenate(col) for col in zip(*parts))

    def _deltas(self, delta, n, N):
        """(delta, n, N, d) of a per-candidate call: n, N as the kernels' ints, d the deltas as a
        (candidates, deltas per candidate) array of the real type ((0, 0) where there are none)."""
        delta = np.asarray(delta)
        n, N = self._i(n), self._i(N)
        d = self._r(delta, (len(n), -1)) if len(n) else np.zeros((0, 0), self.real)
        return delta, n, N, d

    def _outs(self, size, *dtypes):
        return [self._empty(size, dt) for dt in dtypes]

    def _outs_mixed(self, size, *dtypes):
        """Device arrays of `size` each for the dtypes, and a plan for _get_mixed."""
        return self._outs(size, *dtypes), None

    def _get_mixed(self, outs, plan, size):
        """The host copies of _outs_mixed's arrays (one copy back a dtype where the backend packs)."""
        return [self._get(h, size) for h in outs]

    def _outs_packed(self, size, dtype, k, fetch):
        """k device arrays of `size` each; and one array holding the first `fetch` of them, one
        after another, to copy back at once (None where the backend does not pack)."""
        return self._outs(size, *(dtype,) * k), None

    # ---- S-shaped --------------------------------------------------------------------------
    def s_residual(self, delta, n, N, theta_i, kappa, p):
        delta, n, N, d = self._deltas(delta, n, N)
        C, M = d.shape
        if C * M == 0:
            z = np.zeros(delta.shape, self.real)
            return z, z.copy(), z.copy()
        sin_t, cos_t, J = self._s_table(n, N, theta_i, kappa)
        f, g, df = self._outs(C * M, self.real, self.real, self.real)
        self._launch("s_residual", C * M, [self._put(d.ravel()), self._put(n), self._put(N), self._put(self._r(p)),
                                           sin_t, cos_t, np.int32(J), np.int32(M), f, g, df])
        return tuple(self._get(h, C * M).reshape(delta.shape) for h in (f, g, df))

    def s_tail_bounds(self, n, N, theta_i, kappa, p):
        n, N, C = self._i(n), self._i(N), len(n)
        if C == 0:
            e = np.zeros(0, self.real)
            return e, e.copy(), np.zeros(0, bool)
        lo, hi, cert = self._outs(C, self.real, self.real, np.int32)
        self._launch("s_tail_bounds", C, [self._put(n), self._put(N), self._put(self._r(theta_i)),
                                          self._put(self._r(kappa)), self._put(self._r(p)),
                                          self._scalar(T_LIMIT[self.real]), lo, hi, cert])
        return self._get(lo, C), self._get(hi, C), self._get(cert, C).astype(bool)

    def s_bracket_roots(self, n, N, theta_i, kappa, p, t_lo, t_hi, grid=384, max_roots=8):
        n, N, C = self._i(n), self._i(N), len(n)
        R = int(max_roots)
        if C == 0:
            e = np.full((0, R), np.nan, self.real)
            return e, e.copy(), np.zeros(0, np.int32)
        sin_t, cos_t, J = self._s_table(n, N, theta_i, kappa)
        lo = self._put(np.full(C * R, np.nan, self.real))
        hi = self._put(np.full(C * R, np.nan, self.real))
        count = self._empty(C, np.int32)
        self._launch("s_bracket_roots", C, [self._put(n), self._put(N), self._put(self._r(p)),
                                            self._put(self._r(t_lo)), self._put(self._r(t_hi)), sin_t,
                                            np.int32(J), np.int32(grid), np.int32(R),
                                            self._scalar(DIP_TOL[self.real]), self._scalar(SIGN_TOL[self.real]),
                                            self._scalar(REFINE_TOL[self.real]), np.int32(ref.REFINE_MAXITER),
                                            lo, hi, count])
        return self._get(lo, C * R).reshape(C, R), self._get(hi, C * R).reshape(C, R), self._get(count, C)

    def s_refine_roots(self, n, N, theta_i, kappa, p, lo, hi):
        n, N = self._i(n), self._i(N)
        lo, hi = np.asarray(lo), np.asarray(hi)
        C, R = lo.shape
        if C * R == 0:
            return np.full((C, R), np.nan, self.real)
        sin_t, cos_t, J = self._s_table(n, N, theta_i, kappa)
        out = self._empty(C * R, self.real)
        self._launch("s_refine_roots", C * R, [self._put(n), self._put(N), self._put(self._r(p)), sin_t,
                                               np.int32(J), np.int32(R), self._scalar(REFINE_TOL[self.real]),
                                               np.int32(ref.REFINE_MAXITER), self._put(self._r(lo).ravel()),
                                               self._put(self._r(hi).ravel()), out])
        return self._get(out, C * R).reshape(C, R)

    def s_evaluate(self, delta, n, N, theta_i, kappa, p, ell, status):
        return self.s_evaluate_resident(delta, n, N, theta_i, kappa, p, ell, status)(fetch=True)

    def _vector_width(self) -> int:
        return 1

    def _s_evaluate_kernel(self, M) -> tuple[str, int]:
        """The s_evaluate kernel for M deltas per candidate and the deltas per candidate it
        takes (a backend may vectorise it, padding each candidate's deltas by its last one)."""
        return "s_evaluate", M

    def s_energy_direct(self, delta, z, n, N, p):
        n, N, S = self._i(n), self._i(N), len(n)
        if S == 0:
            return np.zeros(0, self.real), np.zeros(0, self.real)
        e, r = self._outs(S, self.real, self.real)
        self._launch("s_energy_direct", S, [self._put(self._r(delta)), self._put(self._r(z)), self._put(n),
                                            self._put(N), self._put(self._r(p)), e, r])
        return self._get(e, S), self._get(r, S)

    def s_solve(self, n, N, theta_i, kappa, p, ell, status, grid=384, max_roots=8):
        """Fused: tail bounds, brackets, roots, evaluation, direct energy; one work-item per candidate."""
        arrays = (self._i(n), self._i(N), *(self._r(v) for v in (theta_i, kappa, p, ell)), self._i(status))
        return self._in_threads(self._s_solve, len(arrays[0]), arrays, grid=grid, max_roots=max_roots)

    def _s_solve(self, n, N, theta_i, kappa, p, ell, status, grid=384, max_roots=8):
        n, N, C = self._i(n), self._i(N), len(n)
        R = int(max_roots)
        if C == 0:
            e = np.full((0, R), np.nan, self.real)
            return (np.zeros(0, np.int32), e, e.copy(), e.copy(), e.copy(), np.zeros((0, R), np.int32),
                    e.copy(), e.copy())
        count, delta, res80, z, energy, st, e_dir, res91, blk = self._s_solve_launch(
            n, N, theta_i, kappa, p, ell, status, grid, R, block=True)
        if blk is not None:                               # one copy back for the six real outputs
            delta, res80, z, energy, e_dir, res91 = self._get(blk, 6 * C * R).reshape(6, C, R)
            return self._get(count, C), delta, res80, z, energy, self._get(st, C * R).reshape(C, R), e_dir, res91
        rows = lambda h: self._get(h, C * R).reshape(C, R)  # noqa: E731
        return (self._get(count, C), rows(delta), rows(res80), rows(z), rows(energy), rows(st), rows(e_dir),
                rows(res91))

    def _s_solve_launch(self, n, N, theta_i, kappa, p, ell, status, grid, R, keep=None, block=False):
        """The kernel s_solve on C >= 1 candidates: its outputs' device buffers (count (C,), then
        delta, (80), z, energy, status, (87), (91), C * R each).  keep: a slot name, the inputs
        other than p kept on the device (_keep); p may be a device array already.  The inputs go
        up one upload a dtype (_put_many) and the six real outputs lie in one block where the
        backend packs (_outs_packed); block: that block (or None) appended to the result."""
        C = len(n)
        k = (lambda name: None) if keep is None else (lambda name: f"{keep}.{name}")
        if keep is None:
            reals = [self._r(theta_i), self._r(kappa), self._r(ell)] + ([self._r(p)] if isinstance(p, np.ndarray) else [])
            ti_d, ka_d, ell_d, *pd = self._put_many(*reals)
            pd = pd[0] if pd else p
            n_d, N_d, st_d = self._put_many(self._i(n), self._i(N), self._i(status))
            sin_t, cos_t, J = self._s_table(n, N, ti_d, ka_d)
        else:
            pd = p if not isinstance(p, np.ndarray) else self._put(self._r(p))
            n_d, N_d, ti_d, ka_d = (self._dev(self._i(n), k("n")), self._dev(self._i(N), k("N")),
                                    self._dev(self._r(theta_i), k("theta_i")), self._dev(self._r(kappa), k("kappa")))
            ell_d, st_d = self._dev(self._r(ell), k("ell")), self._dev(self._i(status), k("status"))
            sin_t, cos_t, J = self._s_table(n, N, theta_i, kappa, keep)
        outs, blk = self._outs_packed(C * R, self.real, 8, 6)        # the kernel fills them; lo, hi scratch
        delta, res80, z, energy, e_dir, res91, lo, hi = outs
        st = self._empty(C * R, np.int32)
        count = self._empty(C, np.int32)
        self._launch("s_solve", C, [n_d, N_d, ti_d, ka_d, pd, ell_d, st_d,
                                    sin_t, cos_t, np.int32(J), np.int32(grid), np.int32(R),
                                    self._scalar(T_LIMIT[self.real]), self._scalar(DIP_TOL[self.real]),
                                    self._scalar(SIGN_TOL[self.real]), self._scalar(REFINE_TOL[self.real]), np.int32(ref.REFINE_MAXITER),
                                    lo, hi, count, delta, res80, z, energy, st, e_dir, res91])
        out = (count, delta, res80, z, energy, st, e_dir, res91)
        return out + (blk,) if block else out

    def s_evaluate_resident(self, delta, n, N, theta_i, kappa, p, ell, status):
        """s_evaluate with its inputs put on the device once: returns run(fetch=False), which
        launches the kernel and waits for it (what `dlac bench` times as the kernel), and with
        fetch=True returns the results as s_evaluate does.  The kernels turn the angles
        theta_I + j kappa themselves (78): no tables."""
        delta, n, N, d = self._deltas(delta, n, N)
        C, M = d.shape
        if C * M == 0:
            z = np.zeros(delta.shape, self.real)
            return lambda fetch=False: (z, z.copy(), z.copy(), np.zeros(delta.shape, np.int32)) if fetch else None
        kernel, Mp = self._s_evaluate_kernel(M)
        if Mp > M:                                    # each candidate's last delta repeated
            d = np.concatenate([d, np.repeat(d[:, -1:], Mp - M, axis=1)], axis=1)
        args = [self._put(d.ravel()), self._put(n), self._put(N), self._put(self._r(p)), self._put(self._r(ell)),
                self._put(self._i(status)), self._put(self._r(theta_i)), self._put(self._r(kappa))]
        J = int(np.max(np.maximum(n, N - n))) + 1
        outs = self._outs(C * Mp, self.real, self.real, self.real, np.int32)
        dim = C * Mp // (1 if kernel == "s_evaluate" else self._vector_width())

        def run(fetch=False):
            self._launch(kernel, dim, args + [np.int32(J), np.int32(Mp)] + outs)
            if fetch:
                return tuple(self._get(h, C * Mp).reshape(C, Mp)[:, :M].reshape(delta.shape) for h in outs)
            self._sync()
        return run

    def s_family_solve(self, theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False):
        """reference.s_family_solve through this backend's s_solve and s_choose (a GPU backend
        fuses it)."""
        return ref.s_family_compose(self.s_solve, self.s_choose, theta0, theta1, N, p, ell, origin, grid=grid,
                                    max_roots=max_roots, solve_all=solve_all)

    def s_choose(self, problem, energy, status, num_problems):
        problem = np.asarray(problem, np.int64)
        if len(problem) == 0 or num_problems == 0:
            return np.full(num_problems, -1, np.int64)
        if num_problems >= 2**31 or len(problem) >= 2**31:
            raise ValueError("s_choose: more than 2^31 problems or solutions in one call")
        if len(problem) <= self.HOST_CHOOSE_ROWS:          # a few rows: the reference's lexsort, no device round trip
            return ref.s_choose(problem, self._r(energy), self._i(status), num_problems)
        choice = self._choose(self._i(problem), self._r(energy), self._i(status), int(num_problems))
        return np.where(choice == np.iinfo(np.int32).max, -1, choice).astype(np.int64)

    # ---- C-shaped --------------------------------------------------------------------------
    def c_residual(self, s, N, theta0, kappa, a):
        s = np.asarray(s)
        N, B = self._i(N), len(N)
        x = self._r(s, (B, -1))
        M = x.shape[1] if B else 0
        if B * M == 0:
            z = np.zeros(s.shape, self.real)
            return z, z.copy(), z.copy()
        sin_t, cos_t, J = self._c_table(N, theta0, kappa)
        F, G, dF = self._outs(B * M, self.real, self.real, self.real)
        self._launch("c_residual", B * M, [self._put(x.ravel()), self._put(N), self._put(self._r(a)), sin_t, cos_t,
                                           np.int32(J), np.int32(M), F, G, dF])
        return tuple(self._get(h, B * M).reshape(s.shape) for h in (F, G, dF))

    def c_bracket_roots(self, N, theta0, kappa, a, grid_step=0.25, max_roots=8):
        N, B = self._i(N), len(N)
        R = int(max_roots)
        if B == 0:
            e = np.full((0, R), np.nan, self.real)
            return e, e.copy(), np.zeros(0, np.int32)
        S = ref.c_span(N, a)
        M = int(np.ceil(2 * np.max(S / ref.c_grid_step(a, grid_step)))) + 1   # one grid size per batch, as the reference
        sin_t, cos_t, J = self._c_table(N, theta0, kappa)
        lo = self._put(np.full(B * R, np.nan, self.real))
        hi = self._put(np.full(B * R, np.nan, self.real))
        count = self._empty(B, np.int32)
        self._launch("c_bracket_roots", B, [self._put(N), self._put(self._r(a)), self._put(self._r(S)), sin_t,
                                            cos_t, np.int32(J), np.int32(M), np.int32(R),
                                            self._scalar(DIP_TOL[self.real]), self._scalar(SIGN_TOL[self.real]),
                                            self._scalar(REFINE_TOL[self.real]), np.int32(ref.REFINE_MAXITER),
                                            lo, hi, count])
        return self._get(lo, B * R).reshape(B, R), self._get(hi, B * R).reshape(B, R), self._get(count, B)

    def c_refine_roots(self, N, theta0, kappa, a, lo, hi):
        N = self._i(N)
        lo, hi = np.asarray(lo), np.asarray(hi)
        B, R = lo.shape
        if B * R == 0:
            return np.full((B, R), np.nan, self.real)
        sin_t, cos_t, J = self._c_table(N, theta0, kappa)
        out = self._empty(B * R, self.real)
        self._launch("c_refine_roots", B * R, [self._put(N), self._put(self._r(a)), sin_t, cos_t, np.int32(J),
                                               np.int32(R), self._scalar(REFINE_TOL[self.real]),
                                               np.int32(ref.REFINE_MAXITER), self._put(self._r(lo).ravel()),
                                               self._put(self._r(hi).ravel()), out])
        return self._get(out, B * R).reshape(B, R)

    def c_evaluate(self, s, ell, N, theta0, kappa, a):
        N, B = self._i(N), len(N)
        if B == 0:
            e = np.zeros(0, self.real)
            return e, e.copy(), e.copy(), e.copy(), e.copy(), np.zeros(0, np.int32)
        sin_t, cos_t, J = self._c_table(N, theta0, kappa)
        outs = self._outs(B, self.real, self.real, self.real, self.real, self.real, np.int32)
        self._launch("c_evaluate", B, [self._put(self._r(s)), self._put(self._r(ell)), self._put(N),
                                       self._put(self._r(a)), sin_t, cos_t, np.int32(J), *outs])
        return tuple(self._get(h, B) for h in outs)

    def c_solve(self, N, theta0, kappa, a, ell, max_roots=8):
        """reference.c_solve (same outputs, in the backend's float type): a backend may fuse it;
        with c_on_device (GPUs) every step on the device (_c_solve_device)."""
        if self.c_on_device:
            return self._c_solve_device(N, theta0, kappa, a, ell, max_roots)
        return self._c_solve_ops(N, theta0, kappa, a, ell, max_roots)

    def _c_one_root(self, N, theta0, kappa, a, S):
        """The curves whose roots of (72) need no grid (c_vec.cl's rule, for the device paths):
        S^-(c) <= 1 trusted (sign_count), a finite and away from 0 (|1/a| <= P_BIG): at most
        one root, and one iff the signs of (72) at -S and S differ -- those of c_0 and c_N for
        a < 0, of c_residual at the two ends (one work-item each) for a > 0, where no end lies
        within END_TOL (N + 1) of 0 (the scaled sum has no more than N + 1 terms of at most 1).
        Returns (one, none): the curves with one root and those with none; the others go to
        the grid (c_bracket_roots)."""
        changes, unsure, c0, cN = sign_count(N, theta0, kappa)
        sure = ~unsure & (changes <= 1) & (np.abs(a) * ref.P_BIG >= 1.0) & np.isfinite(theta0 + kappa + a + S)
        cross = c0 * cN < 0
        pos = np.flatnonzero(sure & (a > 0))
        if len(pos):
            F = self.c_residual(np.stack([-S[pos], S[pos]], axis=1), N[pos], theta0[pos], kappa[pos], a[pos])[0]
            F = np.asarray(F, np.float64)
            clear = np.all(np.abs(F) > END_TOL[self.real] * (N[pos, None] + 1.0), axis=1)
            sure[pos[~clear]] = False
            cross[pos] = F[:, 0] * F[:, 1] < 0
        return sure & cross, sure & ~cross

    def c_solve_cells(self, N, theta0, kappa, a, ell, world_ell, origin, max_roots=8):
        """reference.c_solve_cells: with c_on_device (GPUs) c_solve's steps on the device up to
        c_evaluate_rows, then the kernel c_cells, and only its six values a curve come back (no
        vertices, no rows); else reference.c_cells of this backend's c_solve."""
        if self.c_on_device and len(N) and int(max_roots) >= 1:
            return self._c_solve_device(N, theta0, kappa, a, ell, max_roots, cells=(world_ell, origin))
        out = self._c_solve_rows(N, theta0, kappa, a, ell, max_roots)
        return ref.c_cells(out[1], out[2], out[3], out[4], out[7], N, world_ell, origin)

    def _c_solve_rows(self, N, theta0, kappa, a, ell, max_roots=8):
        """c_solve's rows where the vertices are not wanted (a backend may skip them)."""
        return self.c_solve(N, theta0, kappa, a, ell, max_roots)

    def c_cells(self, s, beta, q0, energy, status, N, ell, origin):
        """reference.c_cells by the kernel c_cells (the rows (B, R) put on the device)."""
        s = np.asarray(s)
        B = len(np.asarray(N))
        R = s.shape[1] if s.ndim == 2 and B else 0
        if B == 0 or R == 0:
            return ref.c_cells(s, beta, q0, energy, status, N, ell, origin)
        rows = [self._put(self._r(v).ravel()) for v in (s, beta, q0, energy)]
        return self._c_cells(B, R, *rows, self._put(self._i(np.asarray(status).ravel())), self._put(self._i(N)),
                             ell, origin)

    def _c_cells(self, B, R, s, beta, q0, energy, status, N, ell, origin, keep=None):
        """The kernel c_cells on device rows (B * R each) and N: the CCells on the host (keep: a
        slot name, ell and origin kept on the device, _keep)."""
        cc, plan = self._outs_mixed(B, np.int32, np.int32, np.int32, np.int32, self.real, self.real)
        k = (lambda name: None) if keep is None else (lambda name: f"{keep}.c_cells_{name}")
        self._launch("c_cells", B, [s, beta, q0, energy, status, N, self._dev(self._r(ell), k("ell")),
                                    self._dev(self._r(origin), k("origin")),
                                    np.int32(R), self._scalar(ref.MIN_SEGMENT), self._scalar(ref.CLEAR_ULPS * ref.EPS)]
                     + cc)
        got = self._get_mixed(cc, plan, B)
        return ref.CCells(*(g.astype(np.int64) for g in got[:3]), got[3].astype(np.int8),
                          *(np.asarray(g, np.float64) for g in got[4:]))

    def _c_solve_device(self, N, theta0, kappa, a, ell, max_roots=8, cells=None):
        """c_solve with the data on the device: the brackets [-S, S] of the curves with one root
        (_c_one_root), c_bracket_roots on the others per (N, a) (the grid: every (72) there is a
        pass over N + 1 terms, one work-item a curve), c_refine_roots, c_evaluate_rows at every slot and
        c_vertices for the root rows (curve-major, as numpy.nonzero, picked on the host between
        the launches); the vertices come back into reused pinned host memory (_d2h)."""
        N = self._i(N)
        B, R = len(N), int(max_roots)
        if B == 0 or R < 1:
            return self._c_solve_ops(N, theta0, kappa, a, ell, max_roots)
        real = self.real
        theta0, kappa, a, ell = (np.asarray(v, np.float64) for v in (theta0, kappa, a, ell))
        S = ref.c_span(N, a)
        lo_h, hi_h = np.full((2, B, R), np.nan, real)
        count_h = np.zeros(B, np.int32)
        one, none = self._c_one_root(N, theta0, kappa, a, S)
        lo_h[one, 0], hi_h[one, 0], count_h[one] = -S[one], S[one], 1
        grid = np.flatnonzero(~(one | none))
        grid = grid[np.lexsort((a[grid], N[grid]))]      # the grid per (N, a): a curve's brackets whatever its batch
        cuts = np.flatnonzero((np.diff(N[grid]) != 0) | (np.diff(a[grid]) != 0)) + 1
        for g in np.split(grid, cuts) if len(grid) else ():
            lo_h[g], hi_h[g], count_h[g] = self.c_bracket_roots(N[g], theta0[g], kappa[g], a[g], max_roots=R)
        keep = cells is not None                          # the design map: its angles, N, ell, origin kept
        if keep:
            sin_t, cos_t, J = self._kept_table("map.c_table", lambda: self._c_table(N, theta0, kappa), N,
                                               self._r(theta0), self._r(kappa))
            Nd = self._keep("map.c_N", N)
        else:
            sin_t, cos_t, J = self._c_table(N, theta0, kappa)
            Nd = self._put(N)
        ad, lo, hi = self._put_many(self._r(a), lo_h.ravel(), hi_h.ravel())    # what alpha changes: one upload
        s = self._empty(B * R, real)
        self._launch("c_refine_roots", B * R, [Nd, ad, sin_t, cos_t, np.int32(J), np.int32(R),
                                               self._scalar(REFINE_TOL[real]), np.int32(ref.REFINE_MAXITER), lo, hi, s])
        outs = self._outs(B * R, real, real, real, real, real, np.int32)
        self._launch("c_evaluate_rows", B * R, [s, self._dev(self._r(ell), "map.c_ell" if keep else None), Nd, ad,
                                                cos_t, np.int32(J), np.int32(R)] + outs)
        if cells is not None:                            # the design map's summary (reference.c_cells)
            return self._c_cells(B, R, s, outs[0], outs[1], outs[2], outs[5], Nd, *cells, keep="map")
        s_h = self._get(s, B * R).reshape(B, R)
        rows = [self._get(h, B * R).reshape(B, R) for h in outs]
        bi, ri = np.nonzero(np.isfinite(s_h))
        V = int(np.max(N)) + 2
        K = len(bi)
        if K:
            out = self._empty(K * V * 2, real)
            self._launch("c_vertices", K, [self._put(self._i(bi)), self._put(s_h[bi, ri]), Nd, ad, sin_t, cos_t,
                                           np.int32(J), np.int32(V), out])
            vertices = self._d2h(out, K * V * 2, (K, V, 2))
        else:
            vertices = np.full((0, V, 2), np.nan, real)
        return (count_h, s_h, *rows[:5], rows[5], vertices)

    # ---- device -> host into reused host memory ---------------------------------------------
    c_on_device = False               # c_solve by _c_solve_device (GPU backends set it)

    def _d2h(self, h, size, shape):
        """A device buffer's first `size` values as a host array of `shape` (a backend may
        return a view of reused pinned memory)."""
        return self._get(h, size).reshape(shape)

    def _c_solve_ops(self, N, theta0, kappa, a, ell, max_roots=8, vertices=True):
        """c_solve as the composition of this backend's c_bracket_roots, c_refine_roots and
        c_evaluate; the vertices (73) on the host (reference.c_vertices; vertices=False: none,
        (0, max N + 2, 2))."""
        N = self._i(N)
        B, R = len(N), int(max_roots)
        nan = np.full((B, R), np.nan, self.real)
        outs = [nan.copy() for _ in range(5)]
        status = np.full((B, R), -1, np.int32)
        maxN = int(np.max(N, initial=0))
        if B == 0:
            return (np.zeros(0, np.int32), nan, *outs, status, np.zeros((0, maxN + 2, 2), self.real))
        theta0, kappa, a, ell = (np.asarray(v, np.float64) for v in (theta0, kappa, a, ell))
        lo, hi, count = self.c_bracket_roots(N, theta0, kappa, a, max_roots=R)
        s = self.c_refine_roots(N, theta0, kappa, a, lo, hi)
        bi, ri = np.nonzero(np.isfinite(s))
        ev = self.c_evaluate(s[bi, ri], ell[bi], N[bi], theta0[bi], kappa[bi], a[bi])
        for o, v in zip(outs, ev[:5]):
            o[bi, ri] = v
        status[bi, ri] = ev[5]
        v = np.full((len(bi) if vertices else 0, maxN + 2, 2), np.nan, self.real)
        if len(bi) and vertices:
            pts = ref.c_vertices(np.asarray(s[bi, ri], np.float64), N[bi], theta0[bi], kappa[bi], a[bi])
            v[:, :pts.shape[1]] = pts
        return (count, s, *outs, status, v)

    # ---- the design map's fetch ------------------------------------------------------------
    cells_on_device = False           # s_family_cells by _s_family_cells_rows (Warp on CUDA sets it)

    def s_family_cells(self, theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False):
        """reference.s_family_cells: the summary per problem of this backend's s_family_solve;
        with cells_on_device, s_solve's rows summarised where they lie (_s_family_cells_rows)."""
        if self.cells_on_device and int(max_roots) >= 1:
            return self._s_family_cells_rows(theta0, theta1, N, p, ell, origin, grid, int(max_roots), solve_all)
        fam = self.s_family_solve(theta0, theta1, N, p, ell, origin, grid=grid, max_roots=max_roots,
                                  solve_all=solve_all)
        return ref.s_cells_of(fam, len(np.asarray(N)))

    def s_cells_of_rows(self, start, n, N, p, origin, delta, z, energy, status):
        """reference.s_cells_of_rows by the kernel s_cells_of_rows (the rows put on the device)."""
        delta = np.asarray(delta)
        C, R = delta.shape
        if C == 0 or R == 0:
            return ref.s_cells_of_rows(start, n, N, p, origin, delta, z, energy, status)
        rows = [self._put(self._r(v).ravel()) for v in (delta, z, energy)]
        return self._s_cells_of_rows(start, n, N, p, origin, *rows, self._put(self._i(np.asarray(status).ravel())), R)

    def _s_cells_of_rows(self, start, n, N, p, origin, delta, z, energy, status, R, keep=None):
        P = len(start) - 1
        outs, plan = self._outs_mixed(P, np.int32, np.int32, np.int32, np.int32, self.real, np.int32, self.real,
                                      self.real)
        k = (lambda name: None) if keep is None else (lambda name: f"{keep}.{name}")
        pd = p if not isinstance(p, np.ndarray) else self._put(self._r(p))
        self._launch("s_cells_of_rows", P, [self._dev(self._i(start), k("start")), self._dev(self._i(n), k("n")),
                                            self._dev(self._i(N), k("N")), pd,
                                            self._dev(self._r(origin), k("origin")), delta, z, energy,
                                            status, np.int32(R), self._scalar(ref.MIN_SEGMENT),
                                            self._scalar(ref.CLEAR_ULPS * ref.EPS)] + outs)
        got = self._get_mixed(outs, plan, P)
        return ref.SRowCells(*(g.astype(np.int64) for g in got[:4]), np.asarray(got[4], np.float64),
                             got[5].astype(np.int8), *(np.asarray(g, np.float64) for g in got[6:]))

    def _s_family_cells_rows(self, theta0, theta1, N, p, ell, origin, grid, R, solve_all):
        """s_family_cells with s_solve's rows left on the device: s_solve, then the kernel
        s_cells_of_rows (a work-item a problem) and only its P values a field come back; the
        chosen root's excess and n on the host (reference.s_energy_excess: the rows' own
        formula, so that the cells equal the sweep's rows); the problems flagged for the host's
        checks solved again by the composition, their roots in SCells.roots."""
        theta0, theta1, p, ell = (np.asarray(v, np.float64) for v in (theta0, theta1, p, ell))
        N = np.asarray(N, np.int64)
        P = len(N)
        origin = np.zeros(P) if origin is None else np.asarray(origin, np.float64)
        cand = self._kept_table("map.candidates", lambda: ref.s_family_candidates(theta0, theta1, N, solve_all),
                                theta0, theta1, N, np.array([bool(solve_all)]))    # the same (82) while only p changes
        n, kappa, theta_i, status, idx, pi = cand
        if not len(idx):
            return ref.s_cells_of(self.s_family_solve(theta0, theta1, N, p, ell, origin, grid=grid, max_roots=R,
                                                      solve_all=solve_all), P)
        nc, Nc = self._i(n[idx]), self._i(N[pi])
        pd = self._put(self._r(p[pi]))                    # the one input of a map frame that changes (alpha)
        out = self._s_solve_launch(nc, Nc, theta_i[idx], kappa[idx], pd, ell[pi], status[idx], grid, R, keep="map")
        start = np.searchsorted(pi, np.arange(P + 1))
        rc = self._s_cells_of_rows(start, nc, Nc, pd, origin[pi], out[1], out[3], out[4], out[5], R, keep="map")
        solved = np.bincount(pi, minlength=P).astype(np.int64)
        has = rc.choice_c >= 0
        cn = np.where(has, n[idx][np.maximum(rc.choice_c, 0)], -1)
        with np.errstate(divide="ignore", invalid="ignore"):
            excess = np.where(has, ref.s_energy_excess(rc.delta, cn, N), np.nan)
        cells = [rc.count, rc.energy, excess, cn, rc.first_status, rc.q0_max, rc.check.copy(), solved]
        flag = np.flatnonzero(rc.check != 0)
        parts = []
        if len(flag):                                     # their roots, for the host's checks
            parts.append(s_cells_composed(self, flag, cells, theta0, theta1, N, p, ell, origin, grid, R, solve_all))
        return ref.SCells(*cells, ref.s_family_join(parts, solved, self.real))

    # ---- closed forms and host-side helpers, shared with the reference ---------------------
    s_candidates = staticmethod(ref.s_candidates)
    s_energy = staticmethod(ref.s_energy)
    c_span = staticmethod(ref.c_span)
    c_segment_lengths = staticmethod(ref.c_segment_lengths)
    c_energy = staticmethod(ref.c_energy)
