"""Probes for a GPU host (scripts/gpu_check.sh runs the full check): run from the checkout.

    python3 scripts/gpu_probe.py transfer            host <-> device copy rates (OpenCL, Warp)
    python3 scripts/gpu_probe.py ptx DIR             the NVIDIA OpenCL driver's PTX of the scalar kernels
    python3 scripts/gpu_probe.py profile BACKEND     one s_evaluate and one s_solve batch (a target for ncu)
"""
from __future__ import annotations

import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))


def _rate(fn, nbytes, reps=5):
    fn()
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return nbytes / sorted(ts)[len(ts) // 2] / 1e9


def transfer():
    nbytes = 256 << 20
    host = np.random.default_rng(0).random(nbytes // 8)
    try:
        import pyopencl as cl
        from kernels.opencl.backend import opencl_devices, is_gpu
        for bid, dev in opencl_devices():
            if not is_gpu(dev):
                continue
            ctx = cl.Context([dev])
            q = cl.CommandQueue(ctx)
            mf = cl.mem_flags
            buf = cl.Buffer(ctx, mf.READ_WRITE, size=nbytes)
            out = np.empty_like(host)
            print(f"{bid} pageable H2D {_rate(lambda: cl.enqueue_copy(q, buf, host, is_blocking=True), nbytes):.1f} GB/s")
            print(f"{bid} pageable D2H {_rate(lambda: cl.enqueue_copy(q, out, buf, is_blocking=True), nbytes):.1f} GB/s")
            pin = cl.Buffer(ctx, mf.READ_WRITE | mf.ALLOC_HOST_PTR, size=nbytes)
            pa, _ = cl.enqueue_map_buffer(q, pin, cl.map_flags.READ | cl.map_flags.WRITE, 0, (nbytes // 8,),
                                          np.float64)
            pa[:] = host
            print(f"{bid} pinned H2D {_rate(lambda: cl.enqueue_copy(q, buf, pa, is_blocking=True), nbytes):.1f} GB/s")
            print(f"{bid} pinned D2H {_rate(lambda: cl.enqueue_copy(q, pa, buf, is_blocking=True), nbytes):.1f} GB/s")
            print(f"{bid} fresh np.empty + D2H {_rate(lambda: cl.enqueue_copy(q, np.empty_like(host), buf, is_blocking=True), nbytes):.1f} GB/s")
            break
    except Exception as e:  # noqa: BLE001
        print("opencl transfer:", type(e).__name__, e)
    try:
        import warp as wp
        wp.init()
        d = wp.array(host, dtype=wp.float64, device="cuda:0")
        pinned = wp.array(host, dtype=wp.float64, device="cpu", pinned=True)
        pageable = wp.array(host, dtype=wp.float64, device="cpu")

        def cp(dst, src):
            wp.copy(dst, src)
            wp.synchronize()
        print(f"warp pageable H2D {_rate(lambda: cp(d, pageable), nbytes):.1f} GB/s")
        print(f"warp pageable D2H {_rate(lambda: cp(pageable, d), nbytes):.1f} GB/s")
        print(f"warp pinned H2D {_rate(lambda: cp(d, pinned), nbytes):.1f} GB/s")
        print(f"warp pinned D2H {_rate(lambda: cp(pinned, d), nbytes):.1f} GB/s")
        print(f"warp d.numpy() {_rate(lambda: d.numpy(), nbytes):.1f} GB/s")
        print(f"warp wp.array(host) {_rate(lambda: wp.array(host, dtype=wp.float64, device='cuda:0'), nbytes):.1f} GB/s")
    except Exception as e:  # noqa: BLE001
        print("warp transfer:", type(e).__name__, e)


def ptx(outdir):
    import pyopencl as cl
    from kernels.opencl.backend import _build, is_gpu, opencl_devices
    out = pathlib.Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    for bid, dev in opencl_devices():
        if not is_gpu(dev):
            continue
        for f32 in (True, False):
            for name, prg in _build(dev, f32).items():
                for b in prg.get_info(cl.program_info.BINARIES):
                    (out / f"{name}.{'f32' if f32 else 'f64'}.ptx").write_bytes(b)
        print("ptx of", bid, "in", out)
        break


def profile(backend):
    from explorer.bench import run as bench
    from kernels import get_backend
    for f32 in (True, False):
        be = get_backend(backend, float32=f32)
        for N in (39, 300):
            fn = be.s_evaluate_resident(*bench.eval_workload(N, 10**6))
            fn()
        w = bench.s_problems(10**4, alphas=bench.S_MIXES[0][1])
        bench.run_s_family(be, w)
        w = bench.c_workload(10**4, alphas=bench.S_MIXES[0][1])
        bench.run_c_stage(be, w)
    print("profiled", backend)


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "transfer":
        transfer()
    elif cmd == "ptx":
        ptx(sys.argv[2])
    elif cmd == "profile":
        profile(sys.argv[2])
    else:
        sys.exit(__doc__)
