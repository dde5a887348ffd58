"""`dlac bench`: the same workloads on every backend, in one process, side by side.

    run_bench(backends=None, quick=False, floats=("float64",), budget_s=None, log=None) -> dict

Workloads (seeded, identical for every backend):
- throughput: the candidate-evaluation kernel s_evaluate -- (80), (79), z, energy (89) and the
  status at given delta -- for N = 39, 300, 3000 and 1e4..1e7 evaluation points (a point is one
  (candidate n, delta) pair; 16 deltas per candidate).  One segment-evaluation is one term of
  the sums (79)/(80); a point counts N + 1 of them, as in the paper, whatever the kernel skips.
  Device backends are timed with the inputs resident on the device (angle table + s_evaluate
  launches, then a wait); numpy is timed as the op itself.
- s_solve: time per G1 problem for a batch of S-shaped problems (N = 39), one row per alpha
  mix of S_MIXES: every n in 1..N-1, the candidates inside (85) (status ok, as a sweep solves
  them; the selection is timed), the fused s_solve (tail bounds, roots of (80), z, energies, direct energy) and the
  minimum-energy choice s_choose.  The candidates are built on the host beforehand (untimed).
- c_solve: time per curve for a batch of C-shaped problems (N = 300): the fused op c_solve --
  roots of (72), their evaluation (as c_evaluate) and the N + 2 vertices of every root (73).
- peer: pyclothoids' Clothoid.G1Hermite (Bertolazzi-Frego clothoid fit, alpha = -1) on the
  world-frame data of the c_solve batch, parameters only: once as its own row, and right after
  each timed c_solve row (vs_peer = the peer's time per fit over that row's time per curve,
  both from the same seconds of a machine whose speed drifts).

Each measurement: one warm-up call (the first call of a backend also builds its kernels: that
time is reported separately as compile_s); where a call is short (or its length not yet known),
more untimed calls until WARMUP_S has passed (this machine's idle cores take a few calls to
come up to speed: s_evaluate at N = 39, 10^4 points took 0.70-0.85 ms a call for its first
five calls after a pause, 0.45-0.55 ms from then on); then the median of `repeats` (>= 5) timed
calls.
A size whose time, estimated from the last measured rate, exceeds the budget is skipped and
the output says so.
"""
from __future__ import annotations

import datetime
import math
import os
import platform
import statistics
import time

import numpy as np

from kernels import backend_infos, get_backend
from kernels import reference as ref

from .problem import G1Problem

ALPHAS = (-2.0 / 3.0, -0.5, -2.0, 0.5, 1.5, 3.0)
# S family solve workload mixes: the design range of LACs (alpha < 1) and alpha > 1; with one
# sign change of the coefficients (80) has at most one root per n for either (s_root_bound), so
# the signs at the tail bounds decide and no grid is needed
S_MIXES = (("alpha<1", (-2.0 / 3.0, -0.5, -2.0, 0.5)), ("alpha>1", (1.5, 3.0)))
POINTS_PER_CANDIDATE = 16
WARMUP_S = 0.05           # untimed calls after the first until this much time has passed (Bench.measure)
FULL = dict(N=(39, 300, 3000), points=(10**4, 10**5, 10**6, 10**7), s_problems=(10**3, 10**4, 10**5),
            s_problems_gpu=(10**6,), s_family=(10**3, 10**4, 10**5), s_family_gpu=(10**6,),
            c_curves=(10**2, 10**3, 10**4), repeats=5, budget_s=10.0, peer_fits=2000)
QUICK = dict(N=(39, 300), points=(10**3, 10**4), s_problems=(10,), s_problems_gpu=(), s_family=(10,),
             s_family_gpu=(), c_curves=(3,),
             repeats=5, budget_s=0.5, peer_fits=50)
# GPU hosts (dlac bench --gpu): sizes that fill a GPU; the numpy reference row at small sizes only
# (the ratios then take numpy's largest measured size, as for skipped sizes)
GPU = dict(N=(39, 300, 3000), points=(10**6, 10**7), s_problems=(10**5,), s_problems_gpu=(10**6,),
           s_family=(10**4, 10**5), s_family_gpu=(10**6,), c_curves=(10**4, 10**5), repeats=5, budget_s=10.0,
           peer_fits=2000, reference=dict(points=(10**4,), s_problems=(100,), s_family=(100,), c_curves=(100,)))


# ---------------------------------------------------------------------------------------------
# workloads
# ---------------------------------------------------------------------------------------------

def eval_workload(N: int, points: int, seed: int = 1):
    """Candidates of one N with POINTS_PER_CANDIDATE deltas each, about `points` in all."""
    rng = np.random.default_rng(seed + N)
    C = max(1, math.ceil(points / POINTS_PER_CANDIDATE))
    theta0, theta1 = rng.uniform(0.05, 1.45, C), rng.uniform(0.05, 1.45, C)
    n = rng.integers(1, N, C)
    kappa, theta_i, status = ref.s_candidates(theta0, theta1, np.full(C, N), n)
    p = 1.0 / (rng.choice(ALPHAS, C) - 1.0)
    delta = np.exp(rng.uniform(-6.0, 6.0, (C, POINTS_PER_CANDIDATE)))
    return (delta, n, np.full(C, N), theta_i, kappa, p, np.ones(C), status)


def g1_problems(count: int, shape: str, N: int, seed: int = 2, alphas=ALPHAS) -> list[G1Problem]:
    """Random G1 problems of one shape on random chords; alpha from `alphas`."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        x0, y0 = rng.uniform(-2, 2, 2)
        ang, length = rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 5.0)
        t0, t1 = rng.uniform(0.05, 1.45, 2)
        t1 = -t1 if shape == "S" else t1                    # S: tangents on opposite sides of the chord
        out.append(G1Problem(float(x0), float(y0), float(ang + t0), float(x0 + length * math.cos(ang)),
                             float(y0 + length * math.sin(ang)), float(ang - t1), float(rng.choice(alphas)),
                             N, f"b{i}"))
    return out


_S_PROBLEMS: dict = {}


def s_problems(count: int, N: int = 39, alphas=ALPHAS) -> dict:
    """`count` S-shaped problems (seed 3) as the arrays of s_family_solve: theta0, theta1 (the
    normalised frame's), N, p = 1/a, ell; the last two workloads' kept (s_workload builds on
    the same)."""
    key = (count, N, tuple(alphas))
    if key not in _S_PROBLEMS:
        pbs = g1_problems(count, "S", N, seed=3, alphas=alphas)
        frames = [pb.frame() for pb in pbs]
        assert all(fr.shape == "S" for fr in frames)
        _S_PROBLEMS[key] = dict(theta0=np.array([fr.theta0 for fr in frames]),
                                theta1=np.array([fr.theta1 for fr in frames]), N=np.full(count, N),
                                p=np.array([1.0 / pb.a for pb in pbs]), ell=np.array([fr.ell for fr in frames]))
        while len(_S_PROBLEMS) > 8:
            del _S_PROBLEMS[next(iter(_S_PROBLEMS))]
    return _S_PROBLEMS[key]


def s_workload(count: int, N: int = 39, alphas=ALPHAS):
    """Every n of `count` S-shaped problems: the candidate arrays of s_solve, vectorised."""
    sp = s_problems(count, N, alphas)
    th0, th1, p = sp["theta0"], sp["theta1"], sp["p"]
    n = np.tile(np.arange(1, N), count)
    rep = lambda v: np.repeat(v, N - 1)  # noqa: E731
    kappa, theta_i, status = ref.s_candidates(rep(th0), rep(th1), np.full(len(n), N), n)
    problem = rep(np.arange(count))
    return dict(problem=problem, n=n, N=np.full(len(n), N), theta_i=theta_i, kappa=kappa, p=rep(p),
                ell=np.ones(len(n)), status=status, count=count, candidates_per_problem=N - 1)


def c_workload(count: int, N: int = 300, alphas=ALPHAS):
    pbs = g1_problems(count, "C", N, seed=4, alphas=alphas)
    frames = [pb.frame() for pb in pbs]
    from .cshape import c_kappa
    return dict(problems=pbs, N=np.full(count, N), a=np.array([pb.a for pb in pbs]),
                theta0=np.array([fr.theta0 for fr in frames]), ell=np.array([fr.ell for fr in frames]),
                kappa=np.array([c_kappa(fr, N) for fr, pb in zip(frames, pbs)]))


# ---------------------------------------------------------------------------------------------
# the timed calls
# ---------------------------------------------------------------------------------------------

def run_s_batch(be, w, slice_candidates: int):
    """s_solve + s_choose over whole problems, in slices of at most slice_candidates: the
    candidates inside (85) (status ok), as explorer.sweep solves them."""
    per = w["candidates_per_problem"]
    step = max(per, slice_candidates // per * per)
    roots = 0
    chosen = 0
    for start in range(0, len(w["n"]), step):
        sl = slice(start, start + step)
        take = np.nonzero(w["status"][sl] == ref.STATUS["ok"])[0] + start
        count, delta, res, z, energy, status, e_dir, r91 = be.s_solve(
            w["n"][take], w["N"][take], w["theta_i"][take], w["kappa"][take], w["p"][take], w["ell"][take],
            w["status"][take])
        ci, ri = np.nonzero(np.isfinite(delta))
        prob = w["problem"][take][ci]
        choice = be.s_choose(prob - prob.min(initial=0), energy[ci, ri], status[ci, ri],
                             int(prob.max(initial=-1) - prob.min(initial=0) + 1))
        roots += len(ci)
        chosen += int(np.sum(choice >= 0))
    return roots, chosen


def run_s_family(be, w):
    """s_family_solve on the problems' arrays: (roots, problems with a choice)."""
    choice, problem, *_ = be.s_family_solve(w["theta0"], w["theta1"], w["N"], w["p"], w["ell"])
    return len(problem), int(np.sum(choice >= 0))


def run_c_batch(be, w):
    """The fused c_solve: roots of (72), their evaluation and the vertices (73) of every root."""
    count, s, *_, vertices = be.c_solve(w["N"], w["theta0"], w["kappa"], w["a"], w["ell"])
    return int(np.count_nonzero(np.isfinite(s))), vertices


def run_peer(problems):
    from pyclothoids import Clothoid
    for pb in problems:
        Clothoid.G1Hermite(pb.x0, pb.y0, pb.theta0, pb.x1, pb.y1, pb.theta1)


def _times(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


class Bench:
    def __init__(self, quick: bool, budget_s: float | None, log, gpu: bool = False):
        self.cfg = dict(GPU if gpu else (QUICK if quick else FULL))
        if budget_s is not None:
            self.cfg["budget_s"] = float(budget_s)
        self.repeats = self.cfg["repeats"]
        self.log = log or (lambda msg: None)

    def over_budget(self, est: float | None) -> str | None:
        """The skip reason where the estimated time per call exceeds the budget, else None."""
        budget = self.cfg["budget_s"]
        if est is not None and est * (self.repeats + 1) > budget:
            return f"skipped: about {est:.3g} s per call, {self.repeats + 1} calls exceed the {budget:g} s budget"
        return None

    def measure(self, fn, est: float | None):
        """(median, times, warm-up) or a skip reason when the estimate exceeds the budget."""
        skip = self.over_budget(est)
        if skip:
            return None, skip
        try:
            t = time.perf_counter()
            result = fn()
            warm = time.perf_counter() - t
            if est is None or est < WARMUP_S:             # short calls: more of them, results dropped
                t = time.perf_counter()
                while time.perf_counter() - t < WARMUP_S:
                    fn()
            times = _times(fn, self.repeats)
        except Exception as e:  # noqa: BLE001 - a size a device cannot hold (memory) is reported, not fatal
            return None, f"failed: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        return (statistics.median(times), times, warm, result), None

    def sizes(self, key: str, backend: str) -> list:
        """The sizes of one workload for a backend: the preset's reference sizes for numpy."""
        ref_sizes = self.cfg.get("reference", {})
        return list(ref_sizes[key] if backend == "numpy" and key in ref_sizes else self.cfg[key])


# ---------------------------------------------------------------------------------------------
# the run
# ---------------------------------------------------------------------------------------------

def _versions() -> dict:
    out = {"python": platform.python_version(), "numpy": np.__version__}
    from . import __version__
    out["dlac"] = __version__
    for mod, attr in (("warp", "__version__"), ("pyopencl", "VERSION_TEXT"), ("pyclothoids", "__version__")):
        try:
            m = __import__(mod)
            out[mod] = str(getattr(m, attr, "installed"))
        except Exception:  # noqa: BLE001 - a missing optional package is simply absent
            pass
    return out


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "CPU"


def _ratio(rate, ref_rate):
    return None if rate is None or not ref_rate else rate / ref_rate


WORKLOADS = ("throughput", "s_solve", "s_family", "c_solve")


def run_bench(backends: list[str] | None = None, quick: bool = False, floats=("float64",),
              budget_s: float | None = None, log=None, gpu: bool = False, workloads=WORKLOADS) -> dict:
    """Every workload on every backend (see the module doc); returns one JSON-able dict.
    gpu: the GPU preset (GPU-sized workloads, the numpy reference at small sizes); workloads:
    a subset of WORKLOADS (the peer row comes with c_solve)."""
    bench = Bench(quick, budget_s, log, gpu=gpu)
    cfg = bench.cfg
    infos = {b.name: b for b in backend_infos()}
    names = backends or list(infos)
    if "numpy" not in names:
        names = ["numpy"] + names                       # the reference row of every ratio
    runs = []
    for name in names:
        if name == "numpy":                             # float64 only, whatever floats asks for
            runs.append((name, False))
            continue
        runs.extend((name, ft == "float32") for ft in floats)
    out = dict(version=1, date=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
               quick=bool(quick), preset="gpu" if gpu else ("quick" if quick else "full"), host=dict(cpu=_cpu_name(), cores=os.cpu_count(), platform=platform.platform()),
               versions=_versions(), settings={k: list(v) if isinstance(v, tuple) else v for k, v in cfg.items()},
               points_per_candidate=POINTS_PER_CANDIDATE, backends=[], throughput=[], s_solve=[], s_family=[], c_solve=[],
               peer=[], notes=[
                   f"each measurement: one untimed call (the first of a backend builds its kernels: compile_s), "
                   f"where calls are short more untimed calls for {WARMUP_S:g} s (idle cores come up to speed), "
                   f"then the median of {cfg['repeats']} timed calls",
                   "segment-evaluations: N + 1 per evaluation point (the paper's terms of (79)/(80)), "
                   "whatever a kernel skips",
                   "device backends: throughput timed with inputs resident on the device; s_solve and c_solve "
                   "timed as host calls (numpy in, numpy out)",
                   "s_solve: candidates (every n) built on the host beforehand (untimed); those inside (85) "
                   "solved, as a sweep does (selection timed); one row per alpha mix: alpha<1 = "
                   f"{S_MIXES[0][1]}, alpha>1 = {S_MIXES[1][1]} (the design range of LACs is mostly alpha < 1)",
                   "s_family: the fused s_family_solve, problems in (theta0, theta1, N, p, ell built beforehand, "
                   "untimed): every n, the candidates (82) and their constraints, those inside (85) solved, every "
                   "root, z, energies, the choice; one work-item per problem on GPUs, the composition of s_solve and "
                   "s_choose elsewhere",
                   "c_solve includes the vertices; one row per alpha mix as s_solve (either alpha: the signs of (72) "
                   "at -S and S, since one sign change of the sines means at most one root; no grid)",
                   "c_solve on OpenCL CPU drivers writes the vertices and outputs into arrays of a pool of six (two "
                   "calls' worth), reused once the caller drops them: the warm-up call's result is held while the timed calls' results are dropped, "
                   "as a sweep drops each batch after writing it (a caller that keeps every result pays fresh pages: "
                   "measured 2.6-2.9 against 2.1-2.2 us/curve, float64, 10^4 curves, alpha < 1)"])
    objs = {}
    for name, f32 in runs:
        t = time.perf_counter()
        try:
            be = get_backend(name, float32=f32)
        except Exception as e:  # noqa: BLE001 - a backend that does not start is reported, not fatal
            out["backends"].append(dict(name=name, float_type="float32" if f32 else "float64", error=str(e)))
            continue
        objs[(name, f32)] = be
        info = infos.get(be.name)
        out["backends"].append(dict(name=be.name, float_type=be.float_type, device=be.device_name,
                                    kind=info.kind if info else "cpu", load_s=time.perf_counter() - t,
                                    compile_s=0.0))
    entry = {(b["name"], b["float_type"]): b for b in out["backends"]}

    def note_compile(be, warm, median):
        """The first call of a backend builds its kernels: its excess over the median."""
        e = entry[(be.name, be.float_type)]
        if not e.get("_first_done"):
            e["compile_s"] = max(0.0, warm - median)
            e["_first_done"] = True

    # throughput
    for N in (cfg["N"] if "throughput" in workloads else ()):
        eval_ws = {}
        for (name, f32), be in objs.items():
            rate = None
            for pts in bench.sizes("points", be.name):
                if pts not in eval_ws:
                    eval_ws[pts] = eval_workload(N, pts)
                w = eval_ws[pts]
                points = w[0].size
                segs = points * (N + 1)
                row = dict(backend=be.name, float_type=be.float_type, N=N, points=points, segments=segs)
                if be.name == "numpy":
                    fn = lambda w=w, be=be: be.s_evaluate(*w)  # noqa: E731
                else:
                    try:
                        fn = be.s_evaluate_resident(*w)
                    except Exception as e:  # noqa: BLE001 - inputs the device cannot hold: reported
                        fn = e
                if isinstance(fn, Exception):
                    res, skip = None, f"failed: {type(fn).__name__}: {str(fn).splitlines()[0] if str(fn) else ''}"
                else:
                    res, skip = bench.measure(fn, segs / rate if rate else None)
                if skip:
                    row.update(skipped=skip)
                else:
                    med, times, warm, _ = res
                    note_compile(be, warm, med)
                    rate = segs / med
                    row.update(median_s=med, times_s=times, seg_per_s=rate)
                bench.log(f"throughput {be.name} {be.float_type} N={N} points={points}: "
                          + (row.get("skipped") or f"{rate:.3g} seg/s"))
                out["throughput"].append(row)
                if skip:
                    break
            del fn
    _ratios(out["throughput"], ("N", "points"), "seg_per_s", higher=True)

    # S solve (each workload built once, shared by the backends)
    s_cache: dict = {}
    for (name, f32), be in (objs.items() if "s_solve" in workloads else ()):
        on_gpu = entry[(be.name, be.float_type)].get("kind") == "gpu"
        for mix, alphas in S_MIXES:
            per_prob = None
            for P in bench.sizes("s_problems", be.name) + (list(cfg["s_problems_gpu"]) if on_gpu else []):
                skip = bench.over_budget(per_prob * P if per_prob else None)
                if skip:                                    # not built either
                    row = dict(backend=be.name, float_type=be.float_type, N=39, mix=mix, alphas=list(alphas),
                               problems=P, skipped=skip)
                    bench.log(f"s_solve {be.name} {be.float_type} {mix} problems={P}: {skip}")
                    out["s_solve"].append(row)
                    break
                if (P, mix) not in s_cache:
                    s_cache[(P, mix)] = s_workload(P, alphas=alphas)
                w = s_cache[(P, mix)]
                row = dict(backend=be.name, float_type=be.float_type, N=39, mix=mix, alphas=list(alphas), problems=P,
                           candidates=len(w["n"]), solved=int(np.sum(w["status"] == ref.STATUS["ok"])))
                sl = getattr(be, "slice_candidates", 1 << 14)
                res, skip = bench.measure(lambda w=w, be=be, sl=sl: run_s_batch(be, w, sl),
                                          per_prob * P if per_prob else None)
                if skip:
                    row.update(skipped=skip)
                else:
                    med, times, warm, (roots, chosen) = res
                    note_compile(be, warm, med)
                    per_prob = med / P
                    row.update(median_s=med, times_s=times, us_per_problem=1e6 * per_prob, roots=roots, chosen=chosen)
                bench.log(f"s_solve {be.name} {be.float_type} {mix} problems={P}: "
                          + (row.get("skipped") or f"{1e6 * per_prob:.4g} us/problem"))
                out["s_solve"].append(row)
                if skip:
                    break
    del s_cache
    _ratios(out["s_solve"], ("mix", "problems"), "us_per_problem", higher=False)

    # S family solve, problems in (the problems' arrays built beforehand, untimed)
    for (name, f32), be in (objs.items() if "s_family" in workloads else ()):
        on_gpu = entry[(be.name, be.float_type)].get("kind") == "gpu"
        for mix, alphas in S_MIXES:
            per_prob = None
            for P in bench.sizes("s_family", be.name) + (list(cfg["s_family_gpu"]) if on_gpu else []):
                row = dict(backend=be.name, float_type=be.float_type, N=39, mix=mix, alphas=list(alphas), problems=P)
                skip = bench.over_budget(per_prob * P if per_prob else None)
                if not skip:
                    w = s_problems(P, alphas=alphas)
                    res, skip = bench.measure(lambda w=w, be=be: run_s_family(be, w), None)
                if skip:
                    row.update(skipped=skip)
                else:
                    med, times, warm, (roots, chosen) = res
                    note_compile(be, warm, med)
                    per_prob = med / P
                    row.update(median_s=med, times_s=times, us_per_problem=1e6 * per_prob, roots=roots, chosen=chosen)
                bench.log(f"s_family {be.name} {be.float_type} {mix} problems={P}: "
                          + (row.get("skipped") or f"{1e6 * per_prob:.4g} us/problem"))
                out["s_family"].append(row)
                if skip:
                    break
    _ratios(out["s_family"], ("mix", "problems"), "us_per_problem", higher=False)

    # C solve, each timed row with the peer timed beside it (the same seconds of this machine)
    try:
        import pyclothoids  # noqa: F401
        peer_w = c_workload(cfg["peer_fits"]) if "c_solve" in workloads else None
    except ImportError:
        peer_w = None

    def measure_peer():
        """(median s, times) of the peer's fits, None without pyclothoids."""
        if peer_w is None:
            return None
        med, times, *_ = bench.measure(lambda: run_peer(peer_w["problems"]), None)[0]
        return med, times

    c_cache: dict = {}
    for (name, f32), be in (objs.items() if "c_solve" in workloads else ()):
        for mix, alphas in S_MIXES:
            per = None
            for B in bench.sizes("c_curves", be.name):
                row = dict(backend=be.name, float_type=be.float_type, N=300, mix=mix, alphas=list(alphas), curves=B)
                skip = bench.over_budget(per * B if per else None)
                if skip:                                    # not built either
                    row.update(skipped=skip)
                    bench.log(f"c_solve {be.name} {be.float_type} {mix} curves={B}: {skip}")
                    out["c_solve"].append(row)
                    break
                if (B, mix) not in c_cache:
                    c_cache[(B, mix)] = c_workload(B, alphas=alphas)
                w = c_cache[(B, mix)]
                res, skip = bench.measure(lambda w=w, be=be: run_c_batch(be, w), per * B if per else None)
                if skip:
                    row.update(skipped=skip)
                else:
                    med, times, warm, (roots, vertices) = res
                    note_compile(be, warm, med)
                    per = med / B
                    row.update(median_s=med, times_s=times, us_per_curve=1e6 * per, roots=roots,
                               vertices=int(vertices.shape[0] * vertices.shape[1]))
                    peer = measure_peer()
                    if peer is not None:
                        pu = 1e6 * peer[0] / len(peer_w["problems"])
                        row.update(peer_us_per_fit=pu, vs_peer=pu / (1e6 * per))
                bench.log(f"c_solve {be.name} {be.float_type} {mix} curves={B}: "
                          + (row.get("skipped") or f"{1e6 * per:.4g} us/curve"))
                out["c_solve"].append(row)
                if skip:
                    break
    _ratios(out["c_solve"], ("mix", "curves"), "us_per_curve", higher=False)
    for b in out["backends"]:
        b.pop("_first_done", None)

    # peer
    peer = measure_peer()
    if peer is not None:
        med, times = peer
        out["peer"].append(dict(name="pyclothoids Clothoid.G1Hermite", fits=len(peer_w["problems"]), median_s=med,
                                times_s=times, us_per_fit=1e6 * med / len(peer_w["problems"]),
                                note="same world-frame G1 data as c_solve; parameters only, no vertices"))
        bench.log(f"peer pyclothoids: {1e6 * med / len(peer_w['problems']):.4g} us/fit")
    elif "c_solve" in workloads:
        out["notes"].append("pyclothoids is not installed: no peer row")
    return out


def _ratios(rows: list[dict], keys: tuple, metric: str, higher: bool) -> None:
    """ratio_vs_numpy: the numpy row of the same size, else numpy's largest measured size."""
    base = {}
    for r in rows:
        if r["backend"] == "numpy" and metric in r:
            base[tuple(r.get(k) for k in keys[:-1])] = base.get(tuple(r.get(k) for k in keys[:-1]), [])
            base[tuple(r.get(k) for k in keys[:-1])].append(r)
    for r in rows:
        if metric not in r:
            continue
        cands = base.get(tuple(r.get(k) for k in keys[:-1]), [])
        same = [b for b in cands if b[keys[-1]] == r[keys[-1]]]
        b = same[0] if same else (max(cands, key=lambda b: b[keys[-1]]) if cands else None)
        if b is None:
            continue
        r["ratio_vs_numpy"] = (r[metric] / b[metric]) if higher else (b[metric] / r[metric])
        if not same:
            r["ratio_basis"] = f"numpy at {keys[-1]}={b[keys[-1]]}"


# ---------------------------------------------------------------------------------------------
# text output
# ---------------------------------------------------------------------------------------------

def _fmt(v, spec=".3g"):
    return "-" if v is None else format(v, spec)


def format_text(res: dict) -> str:
    lines = [f"dlac bench {'(quick) ' if res['quick'] else ''}{res['date']}  host: {res['host']['cpu']}, "
             f"{res['host']['cores']} cores", ""]
    lines.append("backends:")
    for b in res["backends"]:
        if "error" in b:
            lines.append(f"  {b['name']} ({b['float_type']}): not started: {b['error']}")
        else:
            lines.append(f"  {b['name']:<16} {b['float_type']:<8} {b['device']}  load {b['load_s']:.2f} s, "
                         f"compile/first call {b['compile_s']:.2f} s")
    lines += ["", "throughput of s_evaluate (segment-evaluations/s; ratio vs numpy float64):"]
    for r in res["throughput"]:
        head = f"  {r['backend']:<16} {r['float_type']:<8} N={r['N']:<5} points={r['points']:<9}"
        lines.append(head + (f" {r['skipped']}" if "skipped" in r else
                             f" {r['seg_per_s']:>10.3g}  x{_fmt(r.get('ratio_vs_numpy'), '.2f')}"))
    lines += ["", "S family solve (N = 39, every n inside (85), every root, z, energy, choice; per alpha mix):"]
    for r in res["s_solve"]:
        head = f"  {r['backend']:<16} {r['float_type']:<8} {r['mix']:<8} problems={r['problems']:<8}"
        lines.append(head + (f" {r['skipped']}" if "skipped" in r else
                             f" {r['us_per_problem']:>10.4g} us/problem  x{_fmt(r.get('ratio_vs_numpy'), '.2f')}"
                             f"  ({r['roots']} roots, {r['chosen']} chosen)"))
    lines += ["", "S family solve, problems in (N = 39: candidates, selection, roots, energies, choice):"]
    for r in res.get("s_family", []):
        head = f"  {r['backend']:<16} {r['float_type']:<8} {r['mix']:<8} problems={r['problems']:<8}"
        lines.append(head + (f" {r['skipped']}" if "skipped" in r else
                             f" {r['us_per_problem']:>10.4g} us/problem  x{_fmt(r.get('ratio_vs_numpy'), '.2f')}"
                             f"  ({r['roots']} roots, {r['chosen']} chosen)"))
    lines += ["", "C solve (N = 300, vertices included):"]
    for r in res["c_solve"]:
        head = f"  {r['backend']:<16} {r['float_type']:<8} {r.get('mix', ''):<8} curves={r['curves']:<8}"
        lines.append(head + (f" {r['skipped']}" if "skipped" in r else
                             f" {r['us_per_curve']:>10.4g} us/curve  x{_fmt(r.get('ratio_vs_numpy'), '.2f')}"
                             f"  ({r['roots']} roots)"
                             + (f"  vs peer x{r['vs_peer']:.2f} (the peer beside it: {r['peer_us_per_fit']:.4g} us/fit)"
                                if "vs_peer" in r else "")))
    for p in res["peer"]:
        lines.append(f"  peer: {p['name']}: {p['us_per_fit']:.4g} us/fit ({p['fits']} fits; {p['note']})")
    lines += ["", "notes:"] + [f"  {n}" for n in res["notes"]]
    return "\n".join(lines)
