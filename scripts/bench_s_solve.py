"""s_solve before/after on OpenCL CPU drivers, side by side in one process: the scalar fused kernel
(KernelBackend.s_solve, before), the vector kernel s_solve_vec (after) and warp:cpu, float64 and
float32, on explorer.bench.s_workload(1000) with run_s_batch.  Usage: python scripts/bench_s_solve.py [alpha<1,alpha>1]"""
import sys, time, numpy as np
sys.path.insert(0, '.')
from explorer.bench.run import s_workload, run_s_batch, S_MIXES
from kernels import get_backend
from kernels.host import KernelBackend
P = 1000
ws = {m: s_workload(P, alphas=a) for m, a in S_MIXES}
class Old:            # the scalar fused kernel (before): base KernelBackend.s_solve
    def __init__(s, be): s.be, s.slice_candidates = be, be.slice_candidates
    def s_solve(s, *a, **k): return KernelBackend.s_solve(s.be, *a, **k)
    def s_choose(s, *a, **k): return s.be.s_choose(*a, **k)
runs = []
for f32 in (False, True):
    ocl = get_backend("opencl:pocl:0", float32=f32); wp = get_backend("warp:cpu", float32=f32)
    runs += [("opencl:pocl:0 before", f32, Old(ocl)), ("opencl:pocl:0 after", f32, ocl), ("warp:cpu", f32, wp)]
mixes = sys.argv[1].split(",") if len(sys.argv) > 1 else ["alpha<1"]
for m in mixes:
    w = ws[m]
    for _, _, be in runs: run_s_batch(be, w, be.slice_candidates)
    res = {i: [] for i in range(len(runs))}
    for rep in range(5):
        for i, (_, _, be) in enumerate(runs):
            t = time.perf_counter(); run_s_batch(be, w, be.slice_candidates); res[i].append(time.perf_counter() - t)
    for i, (nm, f32, _) in enumerate(runs):
        print(f"{m:8s} {nm:22s} {'float32' if f32 else 'float64'}  median {np.median(res[i])/P*1e6:7.1f} us/problem  min {min(res[i])/P*1e6:7.1f}")
