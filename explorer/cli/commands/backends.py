"""List the kernel backends and devices here (name, device, kind, float64 support, and whether
the device builds programs: an OpenCL device whose compiler fails a trivial build is listed with
the compiler's error, e.g. a PyPI PoCL whose LLVM does not know this CPU).

`auto` takes the first of: CUDA > OpenCL GPU > OpenCL CPU > warp:cpu > numpy (with float64
where asked for, passing over an OpenCL CPU device that builds nothing); for small batches in
sequence (`dlac spline`, the viewer's one problem) the OpenCL CPU device first.  The list marks
both (* and +).
"""
from __future__ import annotations

import json
import sys


def add_arguments(p):
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args):
    from kernels import AUTO_ORDER, AUTO_SMALL_ORDER, auto_choice, backend_infos, backend_problem
    infos = backend_infos()
    problems = {b.name: backend_problem(b.name) for b in infos}
    auto, small = auto_choice(), auto_choice(batches="small")
    if args.json:
        json.dump({"backends": [dict(name=b.name, device=b.device_name, kind=b.kind, fp64=b.fp64, family=b.family,
                                     problem=problems[b.name]) for b in infos],
                   "auto": auto, "auto_small_batches": small}, sys.stdout)
        sys.stdout.write("\n")
        return 0
    w = max(len(b.name) for b in infos)
    d = max(len(b.device_name) for b in infos)
    print(f"   {'backend':<{w}}  {'device':<{d}}  kind  float64  builds")
    for b in infos:
        mark = ("*" if b.name == auto else " ") + ("+" if b.name == small else " ")
        builds = "yes" if problems[b.name] is None else f"no: {problems[b.name]}"
        print(f"{mark} {b.name:<{w}}  {b.device_name:<{d}}  {b.kind:<4}  {'yes' if b.fp64 else 'no':<7}  {builds}")
    print(f"*  auto ({AUTO_ORDER})")
    print(f" + auto for small batches in sequence: dlac spline, the viewer's one problem ({AUTO_SMALL_ORDER})")
    return 0
