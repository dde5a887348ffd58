"""OpenCL backend: the kernel operations on any OpenCL device (PoCL on a CPU, a GPU driver...).

Backend ids are `opencl:<platform>:<device>`: <platform> is a short name of the OpenCL
platform (`pocl`, `nvidia`, `amd`, `intel`, `apple`, `rusticl`, `clover`, else the first word
of its name in lower case; a second platform of the same name gets a number: `intel2`) and
<device> the device's index within that platform, as the driver enumerates it.

Sources are package files (kernels/opencl/cl/*.cl, helpers in kernels/opencl/cl/dlac.h passed with -I),
built once per device and float type and reused.  float64 needs cl_khr_fp64; the device
reduction of s_choose needs cl_khr_int64_extended_atomics (without it s_choose runs on the
host, and `notes` says so).

PoCL's CPU driver runs kernels on one worker thread per core; loading OpenCL here sets
POCL_AFFINITY=1 (each worker pinned to its core: pin_pocl_workers) unless the environment
says otherwise.
"""
from __future__ import annotations

import importlib.resources
import json
import os
import re
import sys
import warnings
from pathlib import Path

import numpy as np

from ..errors import BackendError, InputError
from .. import reference as ref
from ..host import KernelBackend
from ..notice import building
from ..status import opencl_defines
from .c_shape import c_solve_vec
from .s_shape import s_family_device, s_family_device_cells, s_solve_vec

SOURCES = ("s_shape.cl", "s_vec.cl", "s_solve_vec.cl", "s_family.cl", "c_shape.cl", "c_vec.cl", "choose.cl")
HOST_POOL = 6             # host output arrays kept for reuse (_host_out): two c_solve calls' worth
LIGHT_KERNELS = {"s_angle_table", "c_angle_table", "choose_min", "choose_index", "s_family_gather",
                 "s_family_cells", "s_cells_of_rows", "c_cells"}
GPU_GROUP = 128           # work-items per work-group on GPUs (the launches split so that none is smaller)
FAMILY_MIN = 2048         # problems from which a GPU solves S families one work-item a problem (s_family_solve)
KNOWN_PLATFORMS = (("portable computing language", "pocl"), ("pocl", "pocl"), ("nvidia", "nvidia"),
                   ("amd", "amd"), ("intel", "intel"), ("apple", "apple"), ("rusticl", "rusticl"),
                   ("clover", "clover"))

_cl = None
_contexts: dict = {}       # cl.Device -> (Context, CommandQueue): the device's shared pair
_programs: dict = {}       # (cl.Device, float type) -> {file of SOURCES: Program} of the shared context, each
                           # built when needed (a context of its own keeps its programs: _Kernels.programs)
_sources: dict = {}        # file of SOURCES -> its text; None -> the include folder
_kernel_files: dict = {}   # kernel name -> the file of SOURCES that defines it
KERNEL_DECL = re.compile(r"__kernel\s+void\s+(\w+)\s*\(")


POCL_THREAD_LIMITS = ("POCL_MAX_PTHREAD_COUNT", "POCL_CPU_MAX_CU_COUNT")


def pin_pocl_workers(environ=os.environ, allowed=None, cpus=None) -> bool:
    """Set POCL_AFFINITY=1, which pins PoCL's worker thread i to CPU i, where this process may
    run on every CPU 0..n-1 (else pinning would name a CPU it may not use), PoCL runs a worker
    on each of them (a thread limit would pin every process's few workers to the same first
    CPUs) and the environment has no POCL_AFFINITY of its own.  Measured on the 2-core host of
    BENCHMARKS.md: unpinned, the two workers shared one core for seconds at a time (the process
    at 0.86 cores), and a launch of s_evaluate (N = 39, 10^4 points) took 1.8-2.0 ms instead of
    0.9-1.1, c_solve_vec on 10^3 curves 4.1 ms instead of 2.3; pinned, 0.9-1.1 ms in every round.
    Returns whether it set the variable."""
    if "POCL_AFFINITY" in environ or any(v in environ for v in POCL_THREAD_LIMITS):
        return False
    try:
        allowed = os.sched_getaffinity(0) if allowed is None else allowed
    except (AttributeError, OSError):
        return False
    cpus = os.cpu_count() if cpus is None else cpus
    if not cpus or set(allowed) != set(range(cpus)):
        return False
    environ["POCL_AFFINITY"] = "1"
    return True


def load_opencl():
    global _cl
    if _cl is None:
        pin_pocl_workers()      # before the first call into the ICD loader starts PoCL's workers
        import pyopencl
        _cl = pyopencl
    return _cl


def platform_slug(name: str) -> str:
    low = name.lower()
    for key, slug in KNOWN_PLATFORMS:
        if key in low:
            return slug
    words = re.findall(r"[a-z0-9]+", low)
    return words[0] if words else "platform"


def opencl_devices(slug_only: str | None = None) -> list[tuple[str, object]]:
    """(backend id, pyopencl Device) of every OpenCL device here; [] without OpenCL.
    slug_only: the devices of that platform only (opencl:SLUG:i): the others' drivers are not
    started (PoCL's takes 0.1-0.2 s)."""
    try:
        cl = load_opencl()
        platforms = cl.get_platforms()
    except Exception:  # noqa: BLE001 - no ICD loader, no platform: simply no OpenCL device
        return []
    out, seen = [], {}
    for plat in platforms:
        slug = platform_slug(plat.name)
        seen[slug] = seen.get(slug, 0) + 1
        if seen[slug] > 1:
            slug = f"{slug}{seen[slug]}"
        if slug_only is not None and slug != slug_only:
            continue
        try:
            devices = plat.get_devices()
        except Exception:  # noqa: BLE001 - a platform without devices
            continue
        out.extend((f"opencl:{slug}:{i}", d) for i, d in enumerate(devices))
    return out


def has_fp64(device) -> bool:
    return "cl_khr_fp64" in device.extensions.split()


def is_gpu(device) -> bool:
    return bool(device.type & load_opencl().device_type.GPU)


def _program_sources() -> tuple[str, dict[str, str]]:
    """(include folder, {file of SOURCES: its text}), read once."""
    if not _sources:
        root = importlib.resources.files("kernels.opencl") / "cl"
        _sources.update({name: (root / name).read_text() for name in SOURCES})
        _sources[None] = str(root)
    return _sources[None], {name: _sources[name] for name in SOURCES}


def _kernel_index() -> dict[str, str]:
    """kernel name -> the file of SOURCES that defines it (its `__kernel void NAME(`), read once."""
    if not _kernel_files:
        for name, src in _program_sources()[1].items():
            _kernel_files.update(dict.fromkeys(KERNEL_DECL.findall(src), name))
    return _kernel_files


def _usable(device, source: str) -> bool:
    """Whether the device can build a file of SOURCES: choose.cl needs cl_khr_int64_extended_atomics."""
    return source != "choose.cl" or "cl_khr_int64_extended_atomics" in device.extensions.split()


MAP_ROUTES = ("family", "rows")


def map_route(environ=os.environ) -> str:
    """The design map's S route on OpenCL GPUs: DLAC_MAP_ROUTE = family (default: s_family.cl, a
    work-item a problem) or rows (s_solve a work-item a candidate, then s_cells_of_rows on the
    device, as Warp on CUDA); anything else: InputError."""
    v = environ.get("DLAC_MAP_ROUTE", "family").strip().lower() or "family"
    if v not in MAP_ROUTES:
        raise InputError(f"DLAC_MAP_ROUTE={v!r}: expected one of {', '.join(MAP_ROUTES)}")
    return v


def build_verbose(environ=os.environ) -> bool:
    """Show the OpenCL build logs: DLAC_DEBUG or DLAC_VERBOSE set (`dlac -v` sets the latter)."""
    return bool(environ.get("DLAC_DEBUG") or environ.get("DLAC_VERBOSE"))


PROBE_SOURCE = "__kernel void dlac_probe(__global int *x) { x[0] = 1; }"
_compiler_problems: dict = {}  # cl.Device -> None or the first error line of its trivial build


def compiler_problem(device) -> str | None:
    """None where the device's OpenCL compiler builds a trivial kernel (PROBE_SOURCE); else the
    first error line of its build log, e.g. "unknown target CPU 'generic'" from a PyPI PoCL whose
    LLVM does not know this CPU (the platform lists a device that builds no program).  Once per
    device and process: a failing build returns in a few ms, a passing one costs a PoCL build."""
    key = device.int_ptr
    if key not in _compiler_problems:
        cl = load_opencl()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", getattr(cl, "CompilerWarning", Warning))
                cl.Program(_context(device)[0], PROBE_SOURCE).build(options=["-w"])
            _compiler_problems[key] = None
        except cl.Error as e:
            _compiler_problems[key] = _first_error(str(e))
    return _compiler_problems[key]


PROBE_FILE = "opencl-builds.json"


def probe_cache(environ=os.environ) -> Path:
    """The file that keeps compiler_problem's answers across processes: DLAC_CACHE_DIR, else
    XDG_CACHE_HOME/dlac-explorer, else ~/.cache/dlac-explorer; PROBE_FILE in it."""
    base = environ.get("DLAC_CACHE_DIR")
    if not base:
        base = os.path.join(environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
                            "dlac-explorer")
    return Path(base) / PROBE_FILE


def _device_key(device) -> str:
    """What a device's answer depends on: its platform, the platform's and driver's versions and
    the device (its name names the CPU for PoCL): a new driver or CPU is probed again."""
    plat = device.platform
    return " | ".join(v.strip() for v in (plat.name, plat.version, device.name, device.driver_version, device.version))


def remembered_problem(device, environ=os.environ) -> str | None:
    """compiler_problem, answered once per machine and driver: from probe_cache() where it holds
    this device, else probed and written there (atomically: a temporary file renamed; a cache
    that cannot be read or written is only not used).  `auto` asks it of the OpenCL CPU device
    it would take, so that a device that builds nothing is passed over at the cost of a small
    file's read (the probe's PoCL build, 0.05-1 s, once)."""
    if device.int_ptr in _compiler_problems:           # known in this process already
        return _compiler_problems[device.int_ptr]
    path, key = probe_cache(environ), _device_key(device)
    try:
        known = json.loads(path.read_text())
        known = known if isinstance(known, dict) else {}
    except (OSError, ValueError):
        known = {}
    if key in known and (known[key] is None or isinstance(known[key], str)):
        _compiler_problems.setdefault(device.int_ptr, known[key])
        return known[key]
    problem = compiler_problem(device)
    known[key] = problem
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(known, indent=1, sort_keys=True))
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
    return problem


def _first_error(log: str) -> str:
    lines = [ln.strip() for ln in log.splitlines() if ln.strip()]
    return next((ln.split("error:", 1)[1].strip() for ln in lines if "error:" in ln),
                lines[0] if lines else "the build failed")


def _build_program(device, float32: bool, source: str, ctx=None, built: dict | None = None):
    """The program of one file of SOURCES for this device and float type in the context ctx
    (None: the device's shared one, _context), built once per process (ctx given: once per
    `built`, its owner's own cache, so that a context of its own goes with its owner)
    (across processes the binary is cached: by PyOpenCL, or by the driver where PyOpenCL leaves
    it to the driver, as for PoCL and NVIDIA's; a build that takes long says so on a terminal,
    kernels/notice.py).

    A compiler's remarks (e.g. clang's -Wpsabi notes on double8 arguments where the CPU has no
    AVX-512) are not a user's concern: the build passes -w (the OpenCL option that inhibits
    warnings) and keeps pyopencl's CompilerWarning about a non-empty log to itself, unless
    build_verbose(), where the log goes to stderr."""
    if ctx is None:
        ctx, _ = _context(device)
        built = _programs.setdefault((device.int_ptr, float32), {})
    elif built is None:
        built = {}
    if source not in built:
        cl = load_opencl()
        inc, sources = _program_sources()
        verbose = build_verbose()
        opts = ["-I", inc] + (["-cl-single-precision-constant"] if float32 else ["-DDLAC_FP64"]) + opencl_defines()
        opts += [] if verbose else ["-w"]
        try:
            with warnings.catch_warnings(), building(device.name.strip()):
                warnings.simplefilter("ignore", getattr(cl, "CompilerWarning", Warning))
                built[source] = cl.Program(ctx, sources[source]).build(options=opts)
        except cl.Error:
            problem = compiler_problem(device)
            if problem is None:
                raise                   # the driver builds programs: the failure is this source's
            raise BackendError(f"the OpenCL device {device.name.strip()!r} ({device.platform.name.strip()}) "
                               f"builds no program here ({problem}); choose another backend "
                               "(dlac backends lists them)") from None
        if verbose:
            log = built[source].get_build_info(device, cl.program_build_info.LOG).strip()
            if log:
                print(f"dlac: OpenCL build log of {source} on {device.name.strip()}:\n{log}", file=sys.stderr)
    return built[source]


def _build(device, float32: bool) -> dict:
    """Every program the device can build, for this float type: {file of SOURCES: Program}.  A
    backend builds only the programs its calls need (_Kernels); this is for tools that want all
    (scripts/gpu_probe.py)."""
    for source in SOURCES:
        if _usable(device, source):
            _build_program(device, float32, source)
    return dict(_programs[(device.int_ptr, float32)])


class _Kernels(dict):
    """kernel name -> pyopencl Kernel, the program that defines it built on its first use: a
    call builds the programs it needs, not all of SOURCES (PoCL: 0.04-0.06 s a program from its
    cache, 0.2-1.0 s compiled).  `name in kernels` says whether the device has the kernel
    (choose.cl only with cl_khr_int64_extended_atomics) and builds nothing."""

    def __init__(self, device, float32: bool, ctx=None):
        """ctx: a context of its own (its programs kept here), None: the device's shared one."""
        super().__init__()
        self.device, self.float32, self.ctx = device, float32, ctx
        self.programs = {} if ctx is not None else None
        self.index = {k: f for k, f in _kernel_index().items() if _usable(device, f)}

    def __missing__(self, name):
        program = _build_program(self.device, self.float32, self.index[name], self.ctx, self.programs)
        for k in program.all_kernels():
            self.setdefault(k.function_name, k)
        return dict.__getitem__(self, name)

    def __contains__(self, name):
        return name in self.index


def _context(device, own: bool = False):
    """The device's (Context, CommandQueue): one shared pair a process, or (own) a new pair."""
    cl = load_opencl()
    if own:
        ctx = cl.Context([device])
        return ctx, cl.CommandQueue(ctx)
    key = device.int_ptr
    if key not in _contexts:
        ctx = cl.Context([device])
        _contexts[key] = (ctx, cl.CommandQueue(ctx))
    return _contexts[key]


class _Buf:
    __slots__ = ("buf", "dtype")

    def __init__(self, buf, dtype):
        self.buf, self.dtype = buf, np.dtype(dtype)


class OpenCLBackend(KernelBackend):
    def __init__(self, name: str, device, float32: bool = False, as_gpu: bool | None = None, own: bool = False):
        """as_gpu: take the GPU paths (True) or the CPU drivers' (False) whatever the device is
        (tests run the GPU paths on PoCL); None: by the device's type.  own: a context, queue
        and programs of its own (kernels.own_backend: for a second thread), else the device's
        shared ones."""
        cl = load_opencl()
        self.cl = cl
        self.name = name
        self.device = device
        self.device_name = device.name.strip()
        self.fp64 = has_fp64(device)
        if not float32 and not self.fp64:
            raise BackendError(f"{name} ({self.device_name}) does not support float64 (no cl_khr_fp64); "
                               f"use float32 (--float32) or another backend")
        self.real = np.float32 if float32 else np.float64
        self.driver = (f"{device.platform.name.strip()} {device.platform.version.strip()}, "
                       f"driver {device.driver_version.strip()}")
        self.gpu = is_gpu(device) if as_gpu is None else bool(as_gpu)
        self.ctx, self.queue = _context(device, own)
        self._kernels = _Kernels(device, float32, self.ctx if own else None)   # each program built on first use
        self._arg_types = {}       # kernel name -> the scalar types its arguments were set with
        self.notes = []
        if "choose_min" not in self._kernels:
            self.notes.append("no cl_khr_int64_extended_atomics: s_choose reduces on the host")
        if self.gpu:                                # enough work-items to fill a GPU
            self.slice_candidates, self.slice_segments = 1 << 18, 1 << 26
        self.family_on_device = self.gpu            # s_family_solve by kernels/opencl/cl/s_family.cl
        self.c_on_device = self.gpu                 # c_solve by KernelBackend._c_solve_device
        # the design map's S cells on GPUs: "family" (s_family.cl, a work-item a problem) or
        # "rows" (Warp's route: s_solve a work-item a candidate, s_cells_of_rows where the rows
        # lie, KernelBackend._s_family_cells_rows); DLAC_MAP_ROUTE picks (docs/design_map.md)
        route = map_route()                         # read on every device: a wrong value is never silent
        self.cells_on_device = self.gpu and route == "rows"

    # ---- primitives ------------------------------------------------------------------------
    def _put(self, a):
        a = np.ascontiguousarray(a)
        mf = self.cl.mem_flags
        if a.size == 0:
            return self._empty(0, a.dtype)
        return _Buf(self.cl.Buffer(self.ctx, mf.READ_WRITE | mf.COPY_HOST_PTR, hostbuf=a), a.dtype)

    def _empty(self, size, dtype):
        dtype = np.dtype(dtype)
        return _Buf(self.cl.Buffer(self.ctx, self.cl.mem_flags.READ_WRITE, size=max(int(size), 1) * dtype.itemsize),
                    dtype)

    def _host_out(self, size, dtype):
        """An output buffer over a host array, 128-byte aligned so that a CPU driver writes into
        it in place (no copy on the way back): returns (array, buffer); read the array after
        _host_sync.  The memory comes from a pool of the last HOST_POOL such arrays where the
        caller has dropped every view of one (fresh pages cost a page fault and zeroing each),
        else it is new."""
        dtype = np.dtype(dtype)
        nbytes = max(int(size), 1) * dtype.itemsize
        raw = self._pooled(nbytes + 128)
        off = (-raw.ctypes.data) % 128
        arr = raw[off:off + nbytes].view(dtype)
        mf = self.cl.mem_flags
        return arr[:int(size)], _Buf(self.cl.Buffer(self.ctx, mf.READ_WRITE | mf.USE_HOST_PTR, hostbuf=arr), dtype)

    def _pooled(self, nbytes):
        pool = self.__dict__.setdefault("_host_pool", [])
        for k in range(len(pool)):
            # referenced by the pool and by getrefcount's argument only: nobody holds a view
            if nbytes <= pool[k].nbytes <= 2 * nbytes and sys.getrefcount(pool[k]) == 2:
                return pool[k]
        raw = np.empty(nbytes, np.uint8)
        pool.append(raw)
        del pool[:-HOST_POOL]
        return raw

    def _host_sync(self, *hs):
        """Map and unmap _host_out buffers: their host arrays then hold what the kernels wrote."""
        maps = [self.cl.enqueue_map_buffer(self.queue, h.buf, self.cl.map_flags.READ, 0, (h.buf.size,), np.uint8,
                                           is_blocking=False)[0] for h in hs]
        for m in maps:
            m.base.release(self.queue)
        self.queue.finish()

    def _launch(self, name, dim, args):
        if dim == 0:
            return
        k = self._kernels[name]
        # scalars set through their declared types: pyopencl's untyped path costs about 17 us
        # an argument on PoCL (measured; 0.5 us typed), 0.12 ms a c_solve_vec launch
        types = tuple(a.dtype if isinstance(a, np.generic) else None for a in args)
        if self._arg_types.get(name) != types:
            k.set_scalar_arg_dtypes(types)
            self._arg_types[name] = types
        k.set_args(*[a.buf if isinstance(a, _Buf) else a for a in args])
        if self.gpu:
            self._launch_gpu(k, int(dim))
            return
        self.cl.enqueue_nd_range_kernel(self.queue, k, (int(dim),), self._local_size(name, int(dim)))

    def _launch_gpu(self, k, dim):
        """GPUs: work-groups of GPU_GROUP work-items, the remainder as one smaller group at a
        global offset (left to the driver, a global size with no divisor near GPU_GROUP -- a
        prime number of candidates, say -- gets tiny work-groups)."""
        main = dim // GPU_GROUP * GPU_GROUP
        if main:
            self.cl.enqueue_nd_range_kernel(self.queue, k, (main,), (GPU_GROUP,))
        if dim > main:
            self.cl.enqueue_nd_range_kernel(self.queue, k, (dim - main,), (dim - main,), global_work_offset=(main,))

    def _local_size(self, name: str, dim: int):
        """GPU: the driver's choice.  CPU (PoCL): one work-item per work-group for the kernels
        with long inner loops (measured: wider groups make PoCL's work-group loops slower, and
        its own choice may put a small launch on one core); the driver's choice otherwise."""
        if self.gpu or name in LIGHT_KERNELS:
            return None
        return (1,)

    def _vector_width(self) -> int:
        return 8 if self.real == np.float64 else 16

    def _s_evaluate_kernel(self, M) -> tuple[str, int]:
        """CPU drivers: VW deltas of a candidate per work-item on vectors (kernels/opencl/cl/s_vec.cl),
        the M deltas of a candidate padded to a multiple of VW (8 in float64, 16 in float32) by
        its last one: measured at 5000 candidates, N = 39, 6.5x faster than the scalar kernel
        for M = 1 and 26x for M = 100 (N = 300, M = 100: 57x); GPUs: the scalar kernel."""
        if self.gpu:
            return "s_evaluate", M
        vw = self._vector_width()
        return "s_evaluate_vec", -(-M // vw) * vw

    def c_solve(self, N, theta0, kappa, a, ell, max_roots=8):
        """CPU drivers: the vector kernel of kernels/opencl/cl/c_vec.cl (kernels/opencl/c_shape.py); GPUs
        (c_on_device): every step on the device (KernelBackend._c_solve_device)."""
        if self.c_on_device:
            return self._c_solve_device(N, theta0, kappa, a, ell, max_roots)
        return c_solve_vec(self, N, theta0, kappa, a, ell, max_roots)

    def _c_solve_rows(self, N, theta0, kappa, a, ell, max_roots=8):
        """CPU drivers: c_solve_vec without the vertices (c_solve_cells)."""
        if self.c_on_device:
            return super()._c_solve_rows(N, theta0, kappa, a, ell, max_roots)
        return c_solve_vec(self, N, theta0, kappa, a, ell, max_roots, vertices=False)

    def s_solve(self, n, N, theta_i, kappa, p, ell, status, grid=384, max_roots=8):
        """CPU drivers: the vector kernel of kernels/opencl/cl/s_solve_vec.cl (kernels/opencl/s_shape.py), the
        scalar fused kernel for the candidates it flags; GPUs: the scalar fused kernel."""
        if self.gpu:
            return super().s_solve(n, N, theta_i, kappa, p, ell, status, grid=grid, max_roots=max_roots)
        return s_solve_vec(self, n, N, theta_i, kappa, p, ell, status, grid=grid, max_roots=max_roots)

    def s_family_solve(self, theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False):
        """GPUs (family_on_device) from FAMILY_MIN problems: one work-item per problem
        (kernels/opencl/cl/s_family.cl, kernels/opencl/s_shape.py); CPU drivers, and fewer problems
        on a GPU: the composition of s_solve and s_choose (measured on PoCL, 2*10^4 problems: 0.29 s
        composed, 5.1 s one work-item a problem; on an H200, N = 39: 256 problems 2.9 ms composed
        against 12.4 ms one work-item a problem - a work-item's serial time is the floor -, 1 024
        7.3 / 14.2 ms, 4 096 15.6 / 14.9 ms, 65 536 248 / 55 ms)."""
        if not self.family_on_device or len(np.atleast_1d(theta0)) < FAMILY_MIN:
            return super().s_family_solve(theta0, theta1, N, p, ell, origin, grid=grid, max_roots=max_roots,
                                          solve_all=solve_all)
        return s_family_device(self, theta0, theta1, N, p, ell, origin, grid=grid, max_roots=max_roots,
                               solve_all=solve_all)

    def s_family_cells(self, theta0, theta1, N, p, ell, origin=None, grid=384, max_roots=8, solve_all=False):
        """GPUs (family_on_device): s_family.cl's s_family and its summary s_family_cells on the
        device, P values a field copied back (kernels/opencl/s_shape.py); CPU drivers: the
        summary of the composition (KernelBackend)."""
        if not self.family_on_device or self.cells_on_device:      # CPU drivers, or the rows route
            return super().s_family_cells(theta0, theta1, N, p, ell, origin, grid=grid, max_roots=max_roots,
                                          solve_all=solve_all)
        return s_family_device_cells(self, theta0, theta1, N, p, ell, origin, grid=grid, max_roots=max_roots,
                                     solve_all=solve_all)

    def _d2h(self, h, size, shape):
        """GPUs: into pinned host memory (a mapped ALLOC_HOST_PTR buffer, kept mapped) from a
        pool of HOST_POOL, reused once the caller has dropped every view of it (fresh pages
        cost a fault and zeroing each, pageable memory a staging copy); CPU drivers: _get."""
        if not self.gpu:
            return super()._d2h(h, size, shape)
        nbytes = max(int(size), 1) * h.dtype.itemsize
        pool = self.__dict__.setdefault("_pinned_pool", [])
        raw = None
        for k in range(len(pool)):
            # referenced by the pool and by getrefcount's argument only: nobody holds a view
            if nbytes <= pool[k][1].nbytes <= 2 * nbytes and sys.getrefcount(pool[k][1]) == 2:
                raw = pool[k][1]
                break
        if raw is None:
            mf = self.cl.mem_flags
            buf = self.cl.Buffer(self.ctx, mf.READ_WRITE | mf.ALLOC_HOST_PTR, size=nbytes)
            raw, _ = self.cl.enqueue_map_buffer(self.queue, buf, self.cl.map_flags.READ | self.cl.map_flags.WRITE,
                                                0, (nbytes,), np.uint8, is_blocking=True)
            pool.append((buf, raw))
            del pool[:-HOST_POOL]
        arr = raw[:int(size) * h.dtype.itemsize].view(h.dtype)
        if size:
            self.cl.enqueue_copy(self.queue, arr, h.buf, is_blocking=True)
        return arr.reshape(shape)

    def _sync(self):
        self.queue.finish()

    def _get(self, h, size):
        out = np.empty(int(size), h.dtype)
        if out.size:
            self.cl.enqueue_copy(self.queue, out, h.buf, is_blocking=True)
        return out

    def _choose(self, problem, energy, status, P):
        if "choose_min" not in self._kernels:
            c = ref.s_choose(problem, energy, status, P)
            return np.where(c < 0, np.iinfo(np.int32).max, c)
        best = self._put(np.full(P, np.iinfo(np.uint64).max, np.uint64))
        choice = self._put(np.full(P, np.iinfo(np.int32).max, np.int32))
        args = [self._put(problem), self._put(energy), self._put(status), best]
        self._launch("choose_min", len(problem), args)
        self._launch("choose_index", len(problem), args + [choice])
        return self._get(choice, P)
