"""Warp backend: the kernel operations on `warp:cpu` or `warp:cuda:N` (kernels/warp/*.py).

Warp is imported when a backend is made, never when `kernels` is imported.  Kernels are
compiled once per device and float type (Warp's kernel cache keeps them across runs; a first
run's build says so on a terminal, kernels/notice.py).
"""
from __future__ import annotations

import contextlib
import os
import platform
import sys
import tempfile
from typing import Any

import numpy as np

from ..host import KernelBackend
from ..notice import building

_wp = None
_modules: list = []          # the Warp modules holding the kernels
_kernels: dict = {}          # kernel name -> wp.Kernel
POOL = 6                     # pinned host arrays kept for reuse (WarpBackend._d2h)


@contextlib.contextmanager
def _quiet_stderr():
    """Warp's native start-up prints driver notices on fd 2; keep them out of the CLI output."""
    try:
        fd = os.dup(2)
    except OSError:
        yield
        return
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(fd, 2)
            os.close(fd)


def load_warp():
    """Import and initialise Warp once (quietly); returns the module.  The kernels are defined
    apart (load_kernels), when a backend is made: listing the devices needs none of them."""
    global _wp
    if _wp is None:
        import warp as wp
        wp.config.log_level = wp.LOG_WARNING
        with _quiet_stderr():
            wp.init()
        _wp = wp
    return _wp


def load_kernels():
    """Warp with the kernel modules registered (once); returns the module."""
    wp = load_warp()
    if not _modules:
        from . import c_shape as warp_c, common as warp_common, s_shape as warp_s
        for mod in (warp_common, warp_s, warp_c):
            wp.set_module_options({"enable_backward": False}, module=mod)
            for real in (wp.float64, wp.float32):       # one build and cache entry per module
                warp_common.register_overloads(mod, real)
            _modules.append(mod)
            _kernels.update({name: getattr(mod, name) for name in mod.KERNELS})
    return wp


def warp_devices() -> list[tuple[str, str]]:
    """(backend id, device name) of every Warp device here: warp:cpu, warp:cuda:N."""
    wp = load_warp()
    out = []
    for d in wp.get_devices():
        name = d.name if d.is_cuda else _cpu_name()
        out.append((f"warp:{d.alias}", name))
    return out


def _cpu_name() -> str:
    with contextlib.suppress(OSError):
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    return platform.processor() or "CPU"


class WarpBackend(KernelBackend):
    def __init__(self, device: str = "cpu", float32: bool = False):
        wp = load_kernels()
        self.wp = wp
        self.device = wp.get_device(device)
        self.name = f"warp:{self.device.alias}"
        self.device_name = self.device.name if self.device.is_cuda else _cpu_name()
        cuda = wp.get_cuda_driver_version() if self.device.is_cuda else None
        self.driver = f"Warp {wp.__version__}" + (f", CUDA driver {cuda}" if cuda else "")
        self.fp64 = True
        self.real = np.float32 if float32 else np.float64
        self._wreal = wp.float32 if float32 else wp.float64
        if self.device.is_cuda:                     # enough work-items to fill a GPU
            self.slice_candidates, self.slice_segments = 1 << 18, 1 << 26
            self.c_on_device = True                 # c_solve by KernelBackend._c_solve_device
            self.cells_on_device = True             # s_family_cells: s_solve's rows summarised on the device
        else:                                       # a CPU launch runs on one thread
            self.threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        with building(self.device_name):                # compiled once, then from Warp's kernel cache
            for mod in _modules:
                wp.load_module(mod, device=self.device)

    # ---- primitives ------------------------------------------------------------------------
    def _wtype(self, dtype):
        dtype = np.dtype(dtype)
        return {np.dtype(np.float64): self.wp.float64, np.dtype(np.float32): self.wp.float32,
                np.dtype(np.int32): self.wp.int32}[dtype]

    def _put(self, a):
        a = np.ascontiguousarray(a)
        return self.wp.array(a, dtype=self._wtype(a.dtype), device=self.device)

    def _put_many(self, *arrays):
        """One upload for arrays of one dtype (packed on the host, views of one device array):
        a transfer, and its implicit wait, instead of one each."""
        arrays = [np.ascontiguousarray(a) for a in arrays]
        if len(arrays) < 2 or len({a.dtype for a in arrays}) != 1 or any(a.ndim != 1 for a in arrays):
            return super()._put_many(*arrays)
        whole = self._put(np.concatenate(arrays))
        cuts = np.cumsum([0] + [len(a) for a in arrays])
        return [whole[int(a):int(b)] for a, b in zip(cuts[:-1], cuts[1:])]

    def _outs_mixed(self, size, *dtypes):
        """Views of one device array a dtype; the plan: per dtype the block and its members."""
        size = max(int(size), 1)
        plan, outs = {}, [None] * len(dtypes)
        for dt in dict.fromkeys(np.dtype(d) for d in dtypes):
            idx = [i for i, d in enumerate(dtypes) if np.dtype(d) == dt]
            whole = self._empty(len(idx) * size, dt)
            plan[dt] = (whole, idx)
            for k, i in enumerate(idx):
                outs[i] = whole[k * size:(k + 1) * size]
        return outs, plan

    def _get_mixed(self, outs, plan, size):
        """One copy back a dtype (its block), split on the host."""
        if plan is None:
            return super()._get_mixed(outs, plan, size)
        got = [None] * len(outs)
        size = int(size)
        for whole, idx in plan.values():
            h = self._get(whole, whole.shape[0]).reshape(len(idx), -1)
            for k, i in enumerate(idx):
                got[i] = h[k, :size].copy()
        return got

    def _outs_packed(self, size, dtype, k, fetch):
        """k views of one device array, the first `fetch` of them one view to copy back at once."""
        size = max(int(size), 1)
        whole = self._empty(k * size, dtype)
        return [whole[i * size:(i + 1) * size] for i in range(k)], whole[:fetch * size]

    def _empty(self, size, dtype):
        return self.wp.empty(max(int(size), 1), dtype=self._wtype(dtype), device=self.device)

    def _arg(self, v):
        if isinstance(v, np.floating):
            return self._wreal(float(v))
        if isinstance(v, np.integer):
            return int(v)
        return v

    def _kernel(self, name):
        """The kernel's overload of this backend's float type (register_overloads made it), so
        that a launch need not infer it from the arguments (a tenth of a small launch's cost)."""
        table = self.__dict__.setdefault("_resolved", {})
        k = table.get(name)
        if k is None:
            wp, g = self.wp, _kernels[name]
            types = [wp.array(dtype=self._wreal) if wp.types.is_array(a.type) and a.type.dtype is Any
                     else self._wreal if a.type is Any else a.type for a in g.adj.args]
            k = table[name] = (g.get_overload(types) if g.is_generic else None) or g
        return k

    def _launch(self, name, dim, args):
        if dim == 0:
            return
        self.wp.launch(kernel=self._kernel(name), dim=int(dim), inputs=[self._arg(v) for v in args],
                       device=self.device)

    def _sync(self):
        self.wp.synchronize_device(self.device)

    def _d2h(self, h, size, shape):
        """CUDA: into pinned host memory from a pool of POOL arrays, reused once the caller has
        dropped every view of one (fresh pages cost a fault and zeroing each); CPU: _get."""
        if not self.device.is_cuda:
            return super()._d2h(h, size, shape)
        pool = self.__dict__.setdefault("_pinned_pool", [])
        size = int(size)
        hit = None
        for k in range(len(pool)):
            # referenced by the pool and by getrefcount's argument only: nobody holds a view
            if pool[k][1].dtype == h.dtype and size <= len(pool[k][1]) <= 2 * size \
                    and sys.getrefcount(pool[k][1]) == 2:
                hit = pool[k]
                break
        if hit is None:
            pa = self.wp.empty(max(size, 1), dtype=h.dtype, device="cpu", pinned=True)
            hit = (pa, pa.numpy())
            pool.append(hit)
            del pool[:-POOL]
        if size:
            self.wp.copy(hit[0], h, count=size)
            self.wp.synchronize_device(self.device)
        return hit[1][:size].reshape(shape)

    def _get(self, h, size):
        return h.numpy()[: int(size)].copy()

    def _choose(self, problem, energy, status, P):
        best = self._put(np.full(P, np.inf, self.real))
        choice = self._put(np.full(P, np.iinfo(np.int32).max, np.int32))
        args = [self._put(problem), self._put(energy), self._put(status), best]
        self._launch("choose_min", len(problem), args)
        self._launch("choose_index", len(problem), args + [choice])
        return self._get(choice, P)
