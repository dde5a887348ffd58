"""Kernel operations for the dLAC explorer, one name per operation across backends.

Backend ids (`dlac backends` lists those usable here):

    numpy                    the float64 reference (kernels.reference), always available
    warp:cpu                 Warp on the CPU (one thread per launch)
    warp:cuda:N              Warp on CUDA device N (`warp:cuda` = `warp:cuda:0`)
    opencl:<platform>:<dev>  OpenCL: <platform> a short platform name (pocl, nvidia, amd,
                             intel, apple, ...), <dev> the device index in that platform,
                             e.g. opencl:pocl:0, opencl:nvidia:0 (`opencl:<platform>` = device 0)
    auto                     the first usable of: CUDA > OpenCL GPU > OpenCL CPU > warp:cpu > numpy;
                             for small batches in sequence (get_backend(..., batches="small"):
                             splines, the viewer's one problem) OpenCL CPU first

own_backend(name) makes another object for an OpenCL device (its own context and queue: a
second thread's).  get_backend(name, float32=False, batches="large") returns an object with every operation of kernels.reference
as an attribute (numpy arrays in, numpy arrays out) and `name`, `device_name`, `fp64`,
`float_type`.  Device operations: s_residual, s_tail_bounds, s_bracket_roots, s_refine_roots,
s_evaluate, s_energy_direct, s_solve (all of these fused, one work-item per candidate; one
candidate per SIMD lane on OpenCL CPU drivers for alpha < 1), s_family_solve (problems in:
candidates, solve and choice; one work-item per problem on OpenCL GPUs, the composition of
s_solve and s_choose elsewhere),
s_choose (atomics), c_residual, c_bracket_roots, c_refine_roots, c_evaluate, c_solve (fused:
roots, evaluation and vertices; vector kernel on OpenCL CPU drivers, whose outputs are views of
reused host arrays, the vertices a view with rows padded to 64-byte lines; on GPUs every step on
the device, the vertices into reused pinned host memory); the closed forms
(s_candidates, s_energy, c_energy, c_span, c_segment_lengths) are the reference's own.  float32
(Warp, OpenCL) is accurate to FLOAT32_TOLERANCE.  Warp and PyOpenCL are imported only when such
a backend is asked for.  An unknown name or a missing device raises BackendError naming what is
available.

Importing `kernels` costs nothing beyond the standard library: the names above resolve on first
use (a module __getattr__, PEP 562), so that kernels.errors and kernels.status, which every
layer imports, come without numpy; kernels.registry (and with it numpy) loads on the first use
of a backend name or operation.
"""
import importlib

_LAZY = {"BackendError": "errors", "STATUS": "status", "STATUS_NAMES": "status",
         **{name: "registry" for name in ("AUTO_ORDER", "AUTO_SMALL_ORDER", "FLOAT32_TOLERANCE", "BackendInfo",
                                          "NumpyBackend", "auto_choice", "available_backends", "backend_infos", "backend_problem",
                                          "get_backend", "own_backend")}}

__all__ = sorted(_LAZY)


def __getattr__(name):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'kernels' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
