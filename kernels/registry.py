"""The backend registry: backend ids -> backend objects (see the package doc, kernels/__init__.py)."""
from __future__ import annotations

import ctypes
import sys
from dataclasses import dataclass

from . import reference
from .errors import BackendError
from .extras import missing


class NumpyBackend:
    """The reference as a backend object: every operation is kernels.reference's own."""

    name = "numpy"
    device_name = "numpy reference (host CPU)"
    driver = f"numpy {reference.np.__version__}"
    fp64 = True
    float_type = "float64"
    real = reference.np.float64
    slice_candidates = 1 << 12          # candidates per call in a sweep: (C, 384) temporaries
    slice_segments = 1 << 22            # (C, N + 1) temporaries

    def __getattr__(self, op):
        return getattr(reference, op)

    def __repr__(self):
        return "<NumpyBackend numpy (float64)>"

# float32 against float64 (relative), measured on Fig. 11 and on a seeded batch of 1000 random G1
# problems (tests/test_families.py): same n, statuses and choice in every family there; largest
# errors delta 5.6e-4, z 1.1e-3, energy 1.8e-5 (99th percentile about 1e-5 for all three).
FLOAT32_TOLERANCE = {"delta": 2e-3, "z": 2e-3, "energy": 1e-4}

AUTO_ORDER = "CUDA > OpenCL GPU > OpenCL CPU > warp:cpu > numpy"
# work that comes as small batches one after another, each waiting for the last (a spline's tangent
# search: about 60 batches of 10^2 .. 10^4 problems; the viewer's one problem): a GPU's launch and
# copy latency a batch outweighs its throughput there, so the host's OpenCL CPU device comes first
AUTO_SMALL_ORDER = "OpenCL CPU > CUDA > OpenCL GPU > warp:cpu > numpy"
BATCHES = ("large", "small")


@dataclass(frozen=True)
class BackendInfo:
    name: str
    device_name: str
    kind: str           # "cpu" or "gpu"
    fp64: bool
    family: str         # "numpy", "warp" or "opencl"


_probes: dict = {}          # device discovery, once per process: "cuda" -> bool, "warp" / "opencl" ->
                            # [BackendInfo], "warp_devices" / "opencl_devices" -> the backends' lists


def _devices(family: str) -> list:
    """warp_devices() or opencl_devices() (kernels/<family>/backend.py), asked once per process;
    ImportError where the package is missing, any other error where it does not start."""
    key = f"{family}_devices"
    if key not in _probes:
        if family == "warp":
            from .warp.backend import warp_devices as found
        else:
            from .opencl.backend import opencl_devices as found
        _probes[key] = found()
    return list(_probes[key])


def cuda_driver_present() -> bool:
    """Whether this machine has a CUDA driver, found without importing Warp (which takes most of
    a second to import): the driver library opens (libcuda.so.1 on Linux, nvcuda.dll on Windows;
    macOS has none).  Opening it runs no CUDA code: cuInit is Warp's.  Asked once per process."""
    if "cuda" not in _probes:
        names = {"win32": ("nvcuda.dll",), "darwin": ()}.get(sys.platform, ("libcuda.so.1", "libcuda.so"))
        found = False
        for lib in names:
            try:
                ctypes.CDLL(lib)
            except OSError:
                continue
            found = True
            break
        _probes["cuda"] = found
    return _probes["cuda"]


def _warp_infos() -> list[BackendInfo]:
    """Warp's devices (this imports and initialises Warp); found once per process."""
    if "warp" not in _probes:
        try:
            devices = _devices("warp")
        except Exception:  # noqa: BLE001 - Warp not installed or not initialisable: no Warp backend
            devices = []
        _probes["warp"] = [BackendInfo(bid, name, "gpu" if ":cuda" in bid else "cpu", True, "warp")
                           for bid, name in devices]
    return list(_probes["warp"])


def _opencl_infos() -> list[BackendInfo]:
    """The OpenCL devices (this imports PyOpenCL); found once per process."""
    if "opencl" not in _probes:
        try:
            from .opencl.backend import has_fp64, is_gpu
            infos = [BackendInfo(bid, d.name.strip(), "gpu" if is_gpu(d) else "cpu", has_fp64(d), "opencl")
                     for bid, d in _devices("opencl")]
        except Exception:  # noqa: BLE001 - Warp not installed or not initialisable: no Warp backend
            infos = []
        _probes["opencl"] = infos
    return list(_probes["opencl"])


def backend_infos() -> list[BackendInfo]:
    """Every backend usable here (this imports Warp and PyOpenCL; the devices are found once per process)."""
    return ([BackendInfo("numpy", NumpyBackend.device_name, "cpu", True, "numpy")]
            + _warp_infos() + _opencl_infos())


def backend_problem(name: str) -> str | None:
    """Why a listed backend cannot run here, or None: for an OpenCL device, the first error line
    of a trivial build where its compiler builds nothing (kernels/opencl/backend.py
    compiler_problem); the others (numpy, Warp) None.  This builds on the device once per
    process (a PoCL build costs 0.05-1 s): `dlac backends`, `dlac bench` and the test suite ask
    it; `auto` asks the answer kept across processes (_builds)."""
    if not name.startswith("opencl:"):
        return None
    from .opencl.backend import compiler_problem
    device = dict(_devices("opencl")).get(name)
    if device is None:
        raise _unknown(name)
    return compiler_problem(device)


def _builds(b: BackendInfo) -> bool:
    """auto's test of a candidate: an OpenCL CPU device whose compiler builds nothing (a PyPI
    PoCL whose LLVM does not know this CPU) is passed over; its answer is remembered across
    processes (kernels/opencl/backend.py remembered_problem).  Others are taken as they are."""
    if b.family != "opencl" or b.kind != "cpu":
        return True
    from .opencl.backend import remembered_problem
    device = dict(_devices("opencl")).get(b.name)
    return device is None or remembered_problem(device) is None


def available_backends() -> list[str]:
    return [b.name for b in backend_infos()]


def auto_choice(float32: bool = False, batches: str = "large") -> str:
    """The backend `auto` takes here: CUDA > OpenCL GPU > OpenCL CPU > warp:cpu > numpy; with
    batches="small" (many small batches in sequence: the spline search, the viewer's one problem)
    the OpenCL CPU device first (AUTO_SMALL_ORDER).

    Each step looks only as far as it must: Warp is imported for CUDA only where a CUDA driver
    is present (cuda_driver_present), and for warp:cpu only where OpenCL has no usable device.
    An OpenCL CPU device whose compiler builds nothing is passed over (_builds)."""
    if batches not in BATCHES:
        raise BackendError(f"batches must be one of {', '.join(BATCHES)}, got {batches!r}")

    def first(infos, pred):
        return next((b.name for b in infos if pred(b) and (b.fp64 or float32) and _builds(b)), None)

    cuda = (lambda: _warp_infos() if cuda_driver_present() else [], lambda b: b.kind == "gpu")
    gpu = (_opencl_infos, lambda b: b.kind == "gpu")
    cpu = (_opencl_infos, lambda b: b.kind == "cpu")
    steps = (cuda, gpu, cpu) if batches == "large" else (cpu, cuda, gpu)
    for infos, pred in steps + ((_warp_infos, lambda b: b.name == "warp:cpu"),):
        name = first(infos(), pred)
        if name:
            return name
    return "numpy"


def _unknown(name: str, what: str = "unknown backend") -> BackendError:
    return BackendError(f"{what} {name!r}; available: {', '.join(available_backends())}, auto")


_cache: dict = {}


def get_backend(name: str, float32: bool = False, batches: str = "large"):
    """The backend object for an id (see the module doc); made once per (id, float type).

    Args:
        name: a backend id: "numpy" (the float64 reference), "warp:cpu", "warp:cuda[:K]",
            "opencl:P:D" (platform P, device D; `dlac backends` lists those of this machine), or
            "auto" (the fastest available for the float type and the batches).
        float32: the float32 kernels (Warp and OpenCL only) instead of float64.
        batches: what "auto" is for: "large" batches (sweeps, maps) or "small" ones in sequence
            (splines, the viewer's one problem; auto_choice).

    Returns:
        The backend (s_solve, c_solve, ... over columns; .name, .float_type), the same object
        for every call with the same id and float type.

    Raises:
        BackendError: a name that is not a string, an unknown id, a missing device, a backend
            package that is not installed (its message names the extra), float32 on numpy.

    Example:
        >>> from kernels import get_backend
        >>> be = get_backend("numpy")
        >>> be.name, be.float_type, be is get_backend("numpy")
        ('numpy', 'float64', True)
    """
    if not isinstance(name, str):
        raise BackendError(f"backend must be a name, got {name!r}")
    name = name.strip()
    if name == "auto":
        name = auto_choice(float32, batches)
    key = (name, bool(float32))
    if key not in _cache:
        _cache[key] = _make(name, bool(float32))
    return _cache[key]


def own_backend(name: str, float32: bool = False):
    """A backend object of its own for the id, not get_backend's shared one: on OpenCL its own
    context, queue and programs, so that a second thread may use it beside the first (the live
    viewer's design map, explorer.viewer.state.ViewerState.live_map); numpy's reference holds
    no state.  BackendError for Warp (two threads do not share its runtime) and "auto"."""
    if not isinstance(name, str) or not (name.strip() == "numpy" or name.strip().startswith("opencl")):
        raise BackendError(f"a backend of its own is made for numpy and OpenCL devices only, not {name!r}")
    return _make(name.strip(), bool(float32), own=True)


def _make(name: str, float32: bool, own: bool = False):
    if name == "numpy":
        if float32:
            raise BackendError("the numpy reference is float64 only; use a Warp or OpenCL backend for float32")
        return NumpyBackend()
    family, _, rest = name.partition(":")
    if family == "warp":
        return _make_warp(name, rest or "cpu", float32)
    if family == "opencl":
        return _make_opencl(name, rest, float32, own)
    raise _unknown(name)


def _make_warp(name: str, device: str, float32: bool):
    if device == "cuda":
        device = "cuda:0"
    if device != "cpu" and not (device.startswith("cuda:") and device[5:].isdigit()):
        raise _unknown(name)
    try:
        from .warp.backend import WarpBackend
        known = {bid for bid, _ in _devices("warp")}
    except ImportError:
        raise missing("warp", f"the {name} backend", BackendError) from None
    except Exception as e:  # noqa: BLE001 - a broken install or driver: one line, not a traceback
        raise BackendError(f"{name}: Warp did not start ({type(e).__name__}: {e})") from None
    if f"warp:{device}" not in known:
        raise _unknown(name, "no such device")
    return WarpBackend(device, float32)


def _require_pyopencl(name: str) -> None:
    """PyOpenCL imported as the backend imports it (PoCL's workers pinned first), or the
    one-line error naming the 'opencl' extra."""
    try:
        from .opencl.backend import load_opencl
        load_opencl()
    except ImportError:
        raise missing("pyopencl", f"the {name} backend", BackendError) from None


def _make_opencl(name: str, rest: str, float32: bool, own: bool = False):
    _require_pyopencl(name)
    try:
        from .opencl.backend import OpenCLBackend
    except ImportError:
        raise missing("pyopencl", f"the {name} backend", BackendError) from None
    if rest == "":
        devices = _devices("opencl")
        devices.sort(key=lambda item: not _is_gpu(item[1]))
        if not devices:
            raise _unknown(name, "no OpenCL device for")
        bid, dev = devices[0]
        return OpenCLBackend(bid, dev, float32, own=own)
    full = rest if rest.count(":") == 1 else f"{rest}:0"
    devices = _probes.get("opencl_devices")
    if devices is None:                 # a named device: only its platform's driver is started
        slug = full.split(":")[0]
        key = f"opencl_devices:{slug}"
        if key not in _probes:
            from .opencl.backend import opencl_devices
            _probes[key] = opencl_devices(slug)
        devices = _probes[key]
    for bid, dev in devices:
        if bid == f"opencl:{full}":
            return OpenCLBackend(bid, dev, float32, own=own)
    raise _unknown(name, "no such device")


def _is_gpu(device) -> bool:
    from .opencl.backend import is_gpu
    return is_gpu(device)
