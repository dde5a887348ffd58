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
  mix of S_MIXES: the pipeline's S stage (explorer.pipeline.solve.solve_s), problems in, rows
  out: s_family_solve in slices (candidates (82)-(85), roots of (80), z, energies, statuses,
  the collapse check, the choice) and the rows assembled with the host's checks.
- s_family: the backend's s_family_solve alone on the same problems' arrays.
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
the output says so; where only the repeats exceed it (one estimated call fits), one call is
made and its measured time decides (a rate from a small size overstates a larger one: its
fixed costs are counted once per problem).
"""
from __future__ import annotations

import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from kernels import BackendError, backend_infos, backend_problem, get_backend

from ..io.parquet import sweep_scene
from ..io.scene import load_scene
from ..pipeline.candidates import c_inputs
from ..pipeline.solve import c_kernel_calls, s_family_calls, solve_c, solve_s
from ..splines import bench_case as spline_bench_case, solve as solve_spline
from .workloads import (POINTS_PER_CANDIDATE, S_MIXES, c_workload, eval_workload, s_problems, s_workload,
                        sweep_scene_text)

WARMUP_S = 0.05           # untimed calls after the first until this much time has passed (Bench.measure)
FULL = dict(N=(39, 300, 3000), points=(10**4, 10**5, 10**6, 10**7), s_problems=(10**3, 10**4, 10**5),
            s_problems_gpu=(10**6,), s_family=(10**3, 10**4, 10**5), s_family_gpu=(10**6,),
            c_curves=(10**2, 10**3, 10**4), repeats=5, budget_s=10.0, peer_fits=2000,
            e2e_s=(10**4, 10**5), e2e_s_gpu=(10**6,), e2e_c=(10**4,), e2e_repeats=3, e2e_peer_max=10**5,
            memory_problems=10**6)
QUICK = dict(N=(39, 300), points=(10**3, 10**4), s_problems=(10,), s_problems_gpu=(), s_family=(10,),
             s_family_gpu=(), c_curves=(3,), repeats=5, budget_s=0.5, peer_fits=50, e2e_s=(100,), e2e_s_gpu=(),
             e2e_c=(100,), e2e_repeats=3, e2e_peer_max=100, memory_problems=0, viewer_N=(39,), viewer_frames=5,
             map_resolution=16, map_reference_resolution=8, map_frames=2, held_seconds=0.3)
# GPU hosts (dlac bench --gpu): sizes that fill a GPU; the numpy reference row at small sizes only
# (the ratios then take numpy's largest measured size, as for skipped sizes)
GPU = dict(N=(39, 300, 3000), points=(10**6, 10**7), s_problems=(10**5,), s_problems_gpu=(10**6,),
           s_family=(10**4, 10**5), s_family_gpu=(10**6,), c_curves=(10**4, 10**5), repeats=5, budget_s=10.0,
           peer_fits=2000, e2e_s=(10**5, 10**6), e2e_s_gpu=(), e2e_c=(10**4, 10**5), e2e_repeats=3,
           e2e_peer_max=10**5, memory_problems=10**6,
           reference=dict(points=(10**4,), s_problems=(100,), s_family=(100,), c_curves=(100,), e2e_s=(),
                          e2e_c=()))
WORKLOADS = ("throughput", "s_solve", "s_family", "c_solve", "end_to_end", "memory", "spline", "viewer",
             "design_map")


# ---------------------------------------------------------------------------------------------
# the timed calls: the pipeline's own stages (explorer.pipeline.solve), not copies of them
# ---------------------------------------------------------------------------------------------

def run_s_stage(be, w):
    """The S stage of solve_batch on the workload's problems (explorer.pipeline.solve.solve_s):
    s_family_solve in slices, the rows assembled, the host's checks."""
    rows, _ = solve_s(w["problems"], w["frames"], w["rows"], be)
    return len(rows["problem"]), int(len(np.unique(rows["problem"][rows["chosen"]])))


def run_c_stage(be, w):
    """The C kernel stage of solve_batch: c_solve (roots of (72), evaluation, vertices) per
    (N, a) group, the roots gathered."""
    rows, _ = solve_c(w["curves"], be)
    return len(rows["problem"])


def run_s_family(be, w):
    """s_family_solve on the problems' arrays: (roots, problems with a choice)."""
    fam = be.s_family_solve(w["theta0"], w["theta1"], w["N"], w["p"], w["ell"])
    return len(fam.problem), int(np.sum(fam.choice >= 0))


def run_kernels_only(be, s=None, curves=None):
    """The backend's fused calls alone, as solve_batch makes them (inputs built beforehand;
    s: (problems, frames, the S problems' indices))."""
    for _ in s_family_calls(*s[:3], be) if s is not None else ():
        pass
    for _ in c_kernel_calls(curves, be) if curves is not None else ():
        pass


def run_peer(problems):
    """pyclothoids' Clothoid.G1Hermite on the same world-frame data (Problems columns)."""
    from pyclothoids import Clothoid
    cols = [getattr(problems, k).tolist() for k in ("x0", "y0", "theta0", "x1", "y1", "theta1")]
    for args in zip(*cols):
        Clothoid.G1Hermite(*args)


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
        self.entry: dict = {}     # {(name, float_type): the backend's entry of the result} (run_bench)

    def note_compile(self, be, warm: float, median: float) -> None:
        """The first call of a backend builds its kernels: its excess over the median (compile_s)."""
        e = self.entry[(be.name, be.float_type)]
        if not e.get("_first_done"):
            e["compile_s"] = max(0.0, warm - median)
            e["_first_done"] = True

    def over_budget(self, est: float | None, repeats: int | None = None) -> str | None:
        """The skip reason where the estimated time per call exceeds the budget, else None."""
        budget = self.cfg["budget_s"]
        calls = (repeats or self.repeats) + 1
        if est is not None and est * calls > budget:
            return f"skipped: about {est:.3g} s per call, {calls} calls exceed the {budget:g} s budget"
        return None

    def measure(self, fn, est: float | None, repeats: int | None = None):
        """(median, times, warm-up, result) or a skip reason when the estimate exceeds the
        budget (or the call fails: a size a device cannot hold)."""
        skip = self.over_budget(est, repeats)
        if skip and not (est is not None and est <= self.cfg["budget_s"]):
            return None, skip
        try:
            t = time.perf_counter()
            result = fn()
            warm = time.perf_counter() - t
            if skip:      # an estimate (linear in the size, from a smaller one) whose one call fits: probed once
                skip = self.over_budget(warm, repeats)
                if skip:
                    return None, skip.replace("about", "measured", 1)
                est = warm
            if est is None or est < WARMUP_S:             # short calls: more of them, results dropped
                t = time.perf_counter()
                while time.perf_counter() - t < WARMUP_S:
                    fn()
            times = _times(fn, repeats or self.repeats)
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
    from .. import __version__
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


def run_bench(backends: list[str] | None = None, quick: bool = False, floats=("float64",),
              budget_s: float | None = None, log=None, gpu: bool = False, workloads=WORKLOADS) -> dict:
    """Every workload on every backend (see the module doc); returns one JSON-able dict.
    gpu: the GPU preset (GPU-sized workloads, the numpy reference at small sizes); workloads:
    a subset of WORKLOADS (the peer row comes with c_solve)."""
    bench = Bench(quick, budget_s, log, gpu=gpu)
    out = _header(bench.cfg, quick, gpu)
    objs = _start_backends(backends, floats, out["backends"])
    bench.entry = {(b["name"], b["float_type"]): b for b in out["backends"]}
    log = bench.log
    if "throughput" in workloads:
        out["throughput"] = throughput_rows(bench, objs)
    if "s_solve" in workloads:
        out["s_solve"] = s_solve_rows(bench, objs)
    if "s_family" in workloads:
        out["s_family"] = s_family_rows(bench, objs)
    peer = Peer(bench, bench.cfg["peer_fits"] if "c_solve" in workloads else 0)
    if "c_solve" in workloads:
        out["c_solve"] = c_solve_rows(bench, objs, peer)
    rates = _stage_rates(out)
    if "end_to_end" in workloads:
        out["end_to_end"] = end_to_end(bench, objs, bench.entry, log=log, rates=rates)
    if "memory" in workloads:
        out["memory"] = sweep_memory(bench.cfg["memory_problems"], objs, bench.entry, log=log)
    if "spline" in workloads:
        out["spline"] = spline_rows(bench, objs, rates, log=log)
    if "viewer" in workloads:
        out["viewer"] = viewer_rows(bench, objs, log=log)
    if "design_map" in workloads:
        out["design_map"] = design_map_rows(bench, objs, log=log)
        out["held"] = held_rows(bench, log=log)
    for b in out["backends"]:
        b.pop("_first_done", None)
    out["peer"] = peer.rows()
    if not out["peer"] and "c_solve" in workloads:
        out["notes"].append("pyclothoids is not installed: no peer row")
    return out


def _header(cfg: dict, quick: bool, gpu: bool) -> dict:
    """The result's head (date, host, versions, settings, notes) and its empty sections, in the
    order the JSON keeps."""
    return dict(version=1, date=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                quick=bool(quick), preset="gpu" if gpu else ("quick" if quick else "full"),
                host=dict(cpu=_cpu_name(), cores=os.cpu_count(), platform=platform.platform()),
                versions=_versions(), settings={k: list(v) if isinstance(v, tuple) else v for k, v in cfg.items()},
                points_per_candidate=POINTS_PER_CANDIDATE, backends=[], throughput=[], s_solve=[], s_family=[],
                c_solve=[], peer=[], end_to_end=[], memory=[], spline=[], viewer=[], design_map=[], held=[],
                notes=_notes(cfg["repeats"]))


def _notes(repeats: int) -> list[str]:
    return [
        f"each measurement: one untimed call (the first of a backend builds its kernels: compile_s), "
        f"where calls are short more untimed calls for {WARMUP_S:g} s (idle cores come up to speed), "
        f"then the median of {repeats} timed calls",
        "segment-evaluations: N + 1 per evaluation point (the paper's terms of (79)/(80)), "
        "whatever a kernel skips",
        "device backends: throughput timed with inputs resident on the device; s_solve and c_solve "
        "timed as host calls (numpy in, numpy out)",
        "s_solve: the pipeline's S stage on the problems (solve_s: s_family_solve in slices, the rows "
        "assembled, the host's checks), as a sweep runs it; one row per alpha mix: alpha<1 = "
        f"{S_MIXES[0][1]}, alpha>1 = {S_MIXES[1][1]} (the design range of LACs is mostly alpha < 1)",
        "s_family: the backend's s_family_solve alone, problems in (theta0, theta1, N, p, ell built "
        "beforehand, untimed): the candidates (82) near (85) and their constraints, those inside (85) "
        "solved, every root, z, q0, energies, the collapse check, the choice; one work-item per problem "
        "on GPUs, the composition of s_solve and s_choose elsewhere",
        "c_solve includes the vertices; one row per alpha mix as s_solve (either alpha: the signs of (72) "
        "at -S and S, since one sign change of the sines means at most one root; no grid)",
        "c_solve on OpenCL CPU drivers writes the vertices and outputs into arrays of a pool of six (two "
        "calls' worth), reused once the caller drops them: the warm-up call's result is held while the timed calls' results are dropped, "
        "as a sweep drops each batch after writing it (a caller that keeps every result pays fresh pages: "
        "measured 2.6-2.9 against 2.1-2.2 us/curve, float64, 10^4 curves, alpha < 1)",
        "s_solve and c_solve rows time the pipeline's stages (explorer.pipeline.solve.solve_s / "
        "solve_c: the backend's calls in slices, the rows gathered)",
        "end_to_end: `dlac sweep SCENE -o OUT` as the command runs it (explorer.io.parquet.sweep_scene: "
        "scene file -> problem columns -> solve -> Parquet file, atomically), in this warm process "
        "(interpreter start and kernel builds apart), median of e2e_repeats; kernel_only_us: the "
        "backend's fused calls alone on the same problems, inputs built beforehand; ratio = "
        "end-to-end / kernel-only; scene_share: the scene's expansion over the end-to-end time; "
        "the peer on the same world data (at most e2e_peer_max fits)",
        "memory: peak resident memory (ru_maxrss) of a fresh `dlac sweep` process of memory_problems "
        "S problems (N = 39), interpreter, libraries and kernel builds included"]


def _start_backends(backends: list[str] | None, floats, entries: list) -> dict:
    """{(name, float32): backend} for every run (numpy always, float64 only: every ratio's
    basis); one entry per run appended to entries (its load time, or the error that stopped it)."""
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
    objs = {}
    for name, f32 in runs:
        t = time.perf_counter()
        try:
            problem = backend_problem(name) if name in infos else None
            if problem is not None:
                raise BackendError(f"its device builds no program here ({problem})")
            be = get_backend(name, float32=f32)
        except Exception as e:  # noqa: BLE001 - a backend that cannot start is reported, not fatal
            entries.append(dict(name=name, float_type="float32" if f32 else "float64", error=str(e)))
            continue
        objs[(name, f32)] = be
        info = infos.get(be.name)
        entries.append(dict(name=be.name, float_type=be.float_type, device=be.device_name,
                            kind=info.kind if info else "cpu", load_s=time.perf_counter() - t, compile_s=0.0))
    return objs


def _failed(e: Exception) -> str:
    return f"failed: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"


def _timed_row(bench, be, rows: list, label: str, row: dict, res, skip: str | None, keys, text) -> float | None:
    """One measured row of a workload: the skip reason, or the median, the times and keys(median,
    result); logged as `label: ` the skip reason or text(row), appended to rows. Returns the
    median (None where skipped)."""
    if skip:
        row.update(skipped=skip)
    else:
        med, times, warm, result = res
        bench.note_compile(be, warm, med)
        row.update(median_s=med, times_s=times, **keys(med, result))
    bench.log(f"{label}: " + (row.get("skipped") or text(row)))
    rows.append(row)
    return None if skip else med


def throughput_rows(bench, objs) -> list[dict]:
    """s_evaluate at every N and number of points (device backends: inputs resident); a backend's
    larger sizes estimated from its last rate, the rest skipped after the first skip."""
    rows = []
    for N in bench.cfg["N"]:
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
                res, skip = ((None, _failed(fn)) if isinstance(fn, Exception)
                             else bench.measure(fn, segs / rate if rate else None))
                med = _timed_row(bench, be, rows, f"throughput {be.name} {be.float_type} N={N} points={points}", row,
                                 res, skip, lambda med, _, segs=segs: dict(seg_per_s=segs / med),
                                 lambda r: f"{r['seg_per_s']:.3g} seg/s")
                del fn
                if med is None:
                    break
                rate = segs / med
    _ratios(rows, ("N", "points"), "seg_per_s", higher=True)
    return rows


def _s_sizes(bench, be, key: str) -> list:
    """A workload's sizes for a backend, GPUs' extra sizes (key_gpu) included."""
    on_gpu = bench.entry[(be.name, be.float_type)].get("kind") == "gpu"
    return bench.sizes(key, be.name) + (list(bench.cfg[f"{key}_gpu"]) if on_gpu else [])


def _per_problem(med, result, P):
    roots, chosen = result
    return dict(us_per_problem=1e6 * med / P, roots=roots, chosen=chosen)


def _us_per_problem(r):
    return f"{r['us_per_problem']:.4g} us/problem"


def s_solve_rows(bench, objs) -> list[dict]:
    """The pipeline's S stage (run_s_stage) per backend, alpha mix and size (each workload built
    once, shared by the backends; a size the last rate says cannot fit is neither built nor run)."""
    rows, cache = [], {}
    for (name, f32), be in objs.items():
        for mix, alphas in S_MIXES:
            per = None
            for P in _s_sizes(bench, be, "s_problems"):
                label = f"s_solve {be.name} {be.float_type} {mix} problems={P}"
                row = dict(backend=be.name, float_type=be.float_type, N=39, mix=mix, alphas=list(alphas), problems=P)
                est = per * P if per else None
                res, skip = None, bench.over_budget(est)
                if not skip:
                    if (P, mix) not in cache:
                        cache[(P, mix)] = s_workload(P, alphas=alphas)
                    w = cache[(P, mix)]
                    row.update(candidates=P * 38, solved=len(w["cands"]))
                    res, skip = bench.measure(lambda w=w, be=be: run_s_stage(be, w), est)
                med = _timed_row(bench, be, rows, label, row, res, skip, lambda m, r, P=P: _per_problem(m, r, P),
                                 _us_per_problem)
                if med is None:
                    break
                per = med / P
    _ratios(rows, ("mix", "problems"), "us_per_problem", higher=False)
    return rows


def s_family_rows(bench, objs) -> list[dict]:
    """The backend's s_family_solve alone on the problems' arrays (built beforehand, untimed)."""
    rows = []
    for (name, f32), be in objs.items():
        for mix, alphas in S_MIXES:
            per = None
            for P in _s_sizes(bench, be, "s_family"):
                row = dict(backend=be.name, float_type=be.float_type, N=39, mix=mix, alphas=list(alphas), problems=P)
                res, skip = None, bench.over_budget(per * P if per else None)
                if not skip:
                    w = s_problems(P, alphas=alphas)
                    res, skip = bench.measure(lambda w=w, be=be: run_s_family(be, w), None)
                med = _timed_row(bench, be, rows, f"s_family {be.name} {be.float_type} {mix} problems={P}", row,
                                 res, skip, lambda m, r, P=P: _per_problem(m, r, P), _us_per_problem)
                if med is None:
                    break
                per = med / P
    _ratios(rows, ("mix", "problems"), "us_per_problem", higher=False)
    return rows


class Peer:
    """pyclothoids' G1Hermite on the world-frame data of a C workload of `fits` curves, timed on
    demand (none without pyclothoids or with fits = 0)."""

    def __init__(self, bench, fits: int):
        self.bench, self.w = bench, None
        try:
            import pyclothoids  # noqa: F401
            self.w = c_workload(fits) if fits else None
        except ImportError:
            pass

    def measure(self):
        """(median s, times) of the peer's fits, None without pyclothoids."""
        if self.w is None:
            return None
        med, times, *_ = self.bench.measure(lambda: run_peer(self.w["problems"]), None)[0]
        return med, times

    def beside(self, per_curve_s: float) -> dict:
        """The peer timed now, beside a C row of per_curve_s: its keys of that row."""
        peer = self.measure()
        if peer is None:
            return {}
        pu = 1e6 * peer[0] / len(self.w["problems"])
        return dict(peer_us_per_fit=pu, vs_peer=pu / (1e6 * per_curve_s))

    def rows(self) -> list[dict]:
        """The peer's own row (timed now), none without pyclothoids."""
        peer = self.measure()
        if peer is None:
            return []
        med, times = peer
        fits = len(self.w["problems"])
        self.bench.log(f"peer pyclothoids: {1e6 * med / fits:.4g} us/fit")
        return [dict(name="pyclothoids Clothoid.G1Hermite", fits=fits, median_s=med, times_s=times,
                     us_per_fit=1e6 * med / fits, note="same world-frame G1 data as c_solve; parameters only, no vertices")]


def c_solve_rows(bench, objs, peer: Peer) -> list[dict]:
    """The pipeline's C kernel stage (run_c_stage) per backend, alpha mix and size, each timed row
    with the peer timed beside it (the same seconds of this machine)."""
    rows, cache = [], {}
    for (name, f32), be in objs.items():
        for mix, alphas in S_MIXES:
            per = None
            for B in bench.sizes("c_curves", be.name):
                row = dict(backend=be.name, float_type=be.float_type, N=300, mix=mix, alphas=list(alphas), curves=B)
                est = per * B if per else None
                res, skip = None, bench.over_budget(est)
                if not skip:                                    # not built otherwise
                    if (B, mix) not in cache:
                        cache[(B, mix)] = c_workload(B, alphas=alphas)
                    w = cache[(B, mix)]
                    res, skip = bench.measure(lambda w=w, be=be: run_c_stage(be, w), est)
                med = _timed_row(bench, be, rows, f"c_solve {be.name} {be.float_type} {mix} curves={B}", row, res,
                                 skip, lambda m, roots, B=B: dict(us_per_curve=1e6 * m / B, roots=roots,
                                                                  **peer.beside(m / B)),
                                 lambda r: f"{r['us_per_curve']:.4g} us/curve")
                if med is None:
                    break
                per = med / B
    _ratios(rows, ("mix", "curves"), "us_per_curve", higher=False)
    return rows


def _stage_rates(out: dict) -> dict:
    """{(backend, float_type, shape): seconds a problem} of the S and C stage rows, their largest size."""
    rates = {}
    for key, shape, metric in (("s_solve", "S", "us_per_problem"), ("c_solve", "C", "us_per_curve")):
        for r in sorted((r for r in out[key] if metric in r), key=lambda r: r.get("problems", r.get("curves"))):
            rates[(r["backend"], r["float_type"], shape)] = 1e-6 * r[metric]
    return rates


def end_to_end(bench, objs, entry, log, rates: dict | None = None) -> list[dict]:
    """The path users run, `dlac sweep SCENE -o OUT` (explorer.io.parquet.sweep_scene: the scene
    file expanded to columns, solved, written as Parquet), timed in this warm process beside the
    kernel-only solve of the same problems (the backend's fused calls as solve_batch makes them,
    inputs built beforehand) and the peer on as many problems (up to e2e_peer_max)."""
    cfg = bench.cfg
    rates = rates or {}
    rows = []
    with tempfile.TemporaryDirectory(prefix="dlac-bench-") as tmp:
        for shape, sizes, gpu_sizes in (("S", cfg["e2e_s"], cfg["e2e_s_gpu"]), ("C", cfg["e2e_c"], ())):
            for count in sorted(set(sizes) | set(gpu_sizes)):
                path = Path(tmp) / f"{shape}{count}.toml"
                path.write_text(sweep_scene_text(count, shape))
                scene = load_scene(path)
                problems, frames = scene.problems, scene.problems.frames()
                s_in = (problems, frames, np.flatnonzero(frames.is_s & ~frames.straight))
                curves = c_inputs(problems, frames, np.flatnonzero(~frames.is_s))
                peer = None
                for (name, f32), be in objs.items():
                    gpu = entry[(be.name, be.float_type)].get("kind") == "gpu"
                    if (count not in sizes and not gpu) or count not in bench.sizes(f"e2e_{shape.lower()}", be.name) \
                            + (list(gpu_sizes) if gpu else []):
                        continue
                    row = dict(backend=be.name, float_type=be.float_type, shape=shape, problems=len(problems),
                               N=int(problems.N[0]))
                    per = rates.get((be.name, be.float_type, shape))   # from the stage rows: skip what cannot fit
                    res, skip = bench.measure(lambda be=be: run_kernels_only(be, s_in, curves),
                                              per * len(problems) if per else None)
                    if skip is None:
                        kernel = res[0]
                        out = Path(tmp) / "sweep.parquet"
                        res, skip = bench.measure(lambda be=be: sweep_scene(path, out, be), kernel * 1.2,
                                                  repeats=cfg["e2e_repeats"])
                    if skip:
                        row.update(skipped=skip)
                    else:
                        med, times, _, summary = res
                        row.update(median_s=med, times_s=times, per_problem_us=1e6 * med / len(problems),
                                   kernel_only_us=1e6 * kernel / len(problems), ratio=med / kernel,
                                   scene_share=summary["scene_s"] / summary["total_s"], rows=summary["rows"],
                                   chosen=summary["chosen"])
                        if peer is None and cfg["e2e_peer_max"]:
                            sample = problems.take(np.arange(min(len(problems), cfg["e2e_peer_max"])))
                            peer = _peer_us(bench, sample)
                        if peer is not None:
                            row.update(peer_us_per_fit=peer, vs_peer=peer / row["per_problem_us"])
                    log(f"end-to-end {be.name} {be.float_type} {shape} problems={len(problems)}: "
                        + (row.get("skipped") or f"{row['per_problem_us']:.4g} us/problem, "
                                                  f"x{row['ratio']:.2f} of the kernels alone"))
                    rows.append(row)
    return rows


def _peer_us(bench, problems) -> float | None:
    try:
        import pyclothoids  # noqa: F401
    except ImportError:
        return None
    med = bench.measure(lambda: run_peer(problems), None, repeats=1)[0][0]
    return 1e6 * med / len(problems)


def spline_rows(bench, objs, rates: dict, log) -> list[dict]:
    """A 10-span dLAC spline (explorer.splines.bench_case: N = 39 a span, alpha = -1): the default
    call (search "auto": the direct G2 solve, and where the spline inflects also the grid search +
    polish, the G2 state of lower J; `taken` says whose), search "direct" alone (the G2 equations
    from the cubic's tangents, the grid at M = 64 and the polish where they do not converge;
    `fallback` says which ran), beside the M = 64 grid search
    with the G2 polish and "fast", per spline, on every backend, and the grid without the polish
    (g2 = False: the grid's own share); skipped where the S stage's rate (the s_solve rows, 3e4
    problems a spline) says it cannot fit the budget, and where no S stage was timed."""
    spec, base = spline_bench_case()
    rows = []
    for ((name, f32), be), (search, g2) in ((item, v) for item in objs.items()
                                           for v in (("auto", True), ("direct", True), ("grid", True), ("grid", False),
                                                     ("fast", True))):
        options = replace(base, search=search, g2=g2)
        per = rates.get((be.name, be.float_type, "S"))
        row = dict(backend=be.name, float_type=be.float_type, search=search, g2=g2, spans=len(spec.points) - 1,
                   M=options.M, N=int(spec.N[0]))
        res, skip = (bench.measure(lambda be=be: solve_spline(spec, be, options), per * 3e4, repeats=3) if per
                     else (None, "skipped: no S solve row to estimate it from (--workloads s_solve)"))
        if skip:
            row.update(skipped=skip)
        else:
            med, times, _, result = res
            row.update(median_s=med, times_s=times, ms_per_spline=1e3 * med, problems_solved=result.problems_solved,
                       energy=result.energy, max_jump=float(max(abs(j) for j in result.joint_curvature_jumps)),
                       max_relative_jump=result.max_relative_jump())
            if search == "direct":
                row.update(fallback=result.route == "grid")
            if search == "auto":
                row.update(taken=result.route)
        log(f"spline {be.name} {be.float_type} {search}{'' if g2 else ' (no G2)'}: " + (row.get("skipped") or f"{row['ms_per_spline']:.4g} ms/spline, "
                                                                         f"{row['problems_solved']} problems"))
        rows.append(row)
    return rows


def viewer_rows(bench, objs, log) -> list[dict]:
    """A `dlac view` drag frame (explorer.viewer.interactive.frame_time: the end-tangent handle
    moved, the family re-solved and the figure redrawn offscreen at 1280 x 800) for N = 39 and
    300, on every float64 backend of the run and on `auto` (what the viewer takes: the fastest
    of its probe)."""
    return _with_gl(lambda ctx, viewer: _viewer_rows(bench, objs, ctx, log, viewer.frame_time))


def _with_gl(make_rows) -> list[dict]:
    """make_rows(ctx, explorer.viewer.interactive) on an offscreen GL context made for it and
    released after; where none can be made (or the viewer does not import), one row saying so."""
    try:
        from ..figure.gl import create_context
        from ..viewer import interactive
        ctx = create_context()
    except Exception as e:  # noqa: BLE001 - no GL here: the rows say so
        return [dict(backend="auto", error=f"no offscreen GL context: {type(e).__name__}: {e}")]
    try:
        return make_rows(ctx, interactive)
    finally:
        ctx.release()


def _viewer_rows(bench, objs, ctx, log, frame_time) -> list[dict]:
    rows = []
    repeats = bench.cfg.get("viewer_frames", 30)
    names = ["auto"] + [be.name for (name, f32), be in objs.items() if not f32]
    for N in bench.cfg.get("viewer_N", (39, 300)):
        for name in names:
            stats: dict = {}
            frame_time(name, N, 3, ctx=ctx)                        # warm: kernels built, glyph tables filled
            times = frame_time(name, N, repeats, ctx=ctx, stats=stats)
            solve = np.asarray(stats.get("solve", []), float)
            draw = np.asarray(stats.get("draw", []), float)
            row = dict(backend=name, used=stats.get("backend", name), N=N, frames=repeats,
                       median_ms=1e3 * float(np.median(times)), max_ms=1e3 * float(np.max(times)),
                       solve_median_ms=1e3 * float(np.median(solve)) if solve.size else None,
                       draw_median_ms=1e3 * float(np.median(draw)) if draw.size else None)
            log(f"viewer frame {name} ({row['used']}) N={N}: {row['median_ms']:.3g} ms median, "
                f"{row['max_ms']:.3g} ms max")
            rows.append(row)
    return rows


def design_map_rows(bench, objs, log) -> list[dict]:
    """The live design map (explorer.viewer.interactive.map_frame_time): a changed alpha to the
    new map_resolution^2 map on screen (1280 x 800), on every float64 backend of the run; the
    numpy reference at map_reference_resolution^2 (65 536 problems take it minutes on a CPU)."""
    return _with_gl(lambda ctx, viewer: _design_map_rows(bench, objs, ctx, log, viewer.map_frame_time))


def held_rows(bench, log) -> list[dict]:
    """alpha held on with the map shown (explorer.viewer.interactive.held_key_time, `auto` as
    `dlac view` takes it): the frames that wait for their map (scripts, screenshots) and the
    window's by hand (live_map), side by side in one process."""
    seconds = bench.cfg.get("held_seconds", 2.0)
    if not seconds:
        return []
    return _with_gl(lambda ctx, viewer: _held_rows(bench, ctx, log, seconds, viewer.held_key_time))


def _held_rows(bench, ctx, log, seconds, held_key_time) -> list[dict]:
    rows = []
    for live in (False, True):
        r = held_key_time("auto", live, bench.cfg.get("map_resolution", 256), seconds=seconds, ctx=ctx)
        f = r["frames"]
        row = dict(backend="auto", live=bool(r["live"]), map_backend=r["map_backend"],
                   curve_backend=r["backend"], seconds=seconds, frames=len(f),
                   frame_median_ms=1e3 * float(np.median(f)), frame_max_ms=1e3 * float(np.max(f)),
                   maps=int(r["maps"]), previews=int(r["previews"]), last_ms=1e3 * float(r["last"]))
        log(f"alpha held {seconds:g} s ({'by hand: frames that do not wait for the map' if row['live'] else 'frames that wait for their map'}): "
            f"{row['frames']} frames, {row['frame_median_ms']:.3g} ms median, {row['maps']} maps, {row['previews']} previews; "
            f"the last key's map "
            f"{row['last_ms']:.3g} ms after it")
        rows.append(row)
    return rows


def _design_map_rows(bench, objs, ctx, log, map_frame_time) -> list[dict]:
    rows = []
    R = bench.cfg.get("map_resolution", 256)
    for (name, f32), be in objs.items():
        if f32:
            continue
        res = bench.cfg.get("map_reference_resolution", 64) if be.name == "numpy" else R
        stats: dict = {}
        times = map_frame_time(be.name, res, repeats=bench.cfg.get("map_frames", 3), ctx=ctx, stats=stats)
        row = dict(backend=be.name, device=getattr(be, "device_name", ""), resolution=res,
                   problems=res * res, frames=len(times), median_ms=1e3 * float(np.median(times)),
                   max_ms=1e3 * float(np.max(times)), solve_median_ms=1e3 * float(np.median(stats["solve"])),
                   draw_median_ms=1e3 * float(np.median(stats["draw"])), back_ms=1e3 * float(stats["back"]),
                   overlap=bool(stats["overlap"]))
        log(f"design map {be.name} {res}x{res}: {row['median_ms']:.4g} ms median (solve {row['solve_median_ms']:.4g}"
            f" ms, draw {row['draw_median_ms']:.4g} ms; a key back, the map kept: {row['back_ms']:.4g} ms"
            f"{'; the map beside the frame' if row['overlap'] else ''})")
        rows.append(row)
    return rows


def sweep_memory(count: int, objs, entry, log) -> list[dict]:
    """Peak resident memory of `dlac sweep` of `count` S problems (N = 39) in a fresh process,
    on the fastest device backend of the run (a GPU's, else PoCL's; the kernels' own build
    included)."""
    if not count:
        return []
    names = [be.name for (name, f32), be in objs.items() if be.name != "numpy" and not f32]
    be_name = next((n for pref in ("opencl:nvidia", "warp:cuda", "opencl:pocl", "opencl", "warp:cpu")
                    for n in names if n.startswith(pref)), None)
    if be_name is None:
        log("memory: skipped (no device backend in this run; numpy would take hours at this size)")
        return []
    with tempfile.TemporaryDirectory(prefix="dlac-bench-") as tmp:
        path = Path(tmp) / "big.toml"
        path.write_text(sweep_scene_text(count, "S"))
        out = Path(tmp) / "big.parquet"
        code = ("import resource, sys; from explorer.cli import main; rc = main(sys.argv[1:]); "
                "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)")
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", code, "sweep", str(path), "--out", str(out), "--quiet",
                            "--backend", be_name], capture_output=True, text=True)
        wall = time.perf_counter() - t
        if r.returncode != 0:
            return [dict(backend=be_name, problems=count, error=r.stderr.strip().splitlines()[-1:])]
        peak = int(r.stdout.strip().splitlines()[-1]) * 1024
        row = dict(backend=be_name, problems=count, peak_bytes=peak, peak_gib=peak / 2**30, wall_s=wall,
                   file_bytes=out.stat().st_size)
    log(f"memory: dlac sweep of {count} S problems on {be_name}: peak {peak / 2**20:.0f} MiB, {wall:.1f} s")
    return [row]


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


def _s_text(rows: list[dict]) -> list[str]:
    """The lines of an S section (s_solve, s_family): per problem, the ratio, roots and choices."""
    lines = []
    for r in rows:
        head = f"  {r['backend']:<16} {r['float_type']:<8} {r['mix']:<8} problems={r['problems']:<8}"
        lines.append(head + (f" {r['skipped']}" if "skipped" in r else
                             f" {r['us_per_problem']:>10.4g} us/problem  x{_fmt(r.get('ratio_vs_numpy'), '.2f')}"
                             f"  ({r['roots']} roots, {r['chosen']} chosen)"))
    return lines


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
    lines += _s_text(res["s_solve"])
    lines += ["", "S family solve, problems in (N = 39: candidates, selection, roots, energies, choice):"]
    lines += _s_text(res.get("s_family", []))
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
    lines += ["", "end to end, `dlac sweep SCENE -o OUT` (scene file in, Parquet out; vs the kernels alone):"]
    for r in res.get("end_to_end", []):
        head = f"  {r['backend']:<16} {r['float_type']:<8} {r['shape']} N={r['N']:<4} problems={r['problems']:<8}"
        lines.append(head + (f" {r['skipped']}" if "skipped" in r else
                             f" {r['per_problem_us']:>9.4g} us/problem  kernels {r['kernel_only_us']:.4g}  "
                             f"x{r['ratio']:.2f}  scene {100 * r['scene_share']:.1f} %"
                             + (f"  vs peer x{r['vs_peer']:.2f} ({r['peer_us_per_fit']:.3g} us/fit)"
                                if "vs_peer" in r else "")))
    lines += ["", "viewer frame (a drag: re-solve + redraw offscreen, 1280 x 800; design map: a changed alpha "
              "to the new map on screen):"]
    for r in res.get("held", []):
        lines.append(f"  {r['backend']:<16} " + (f"alpha held: failed: {r['error']}" if "error" in r else
                     f"alpha held {r['seconds']:g} s, map on {r['map_backend']}, "
                     f"{'by hand (live_map)' if r['live'] else 'frames that wait'}: {r['frames']} frames, "
                     f"{r['frame_median_ms']:.4g} ms median, {r['maps']} maps and {r.get('previews', 0)} previews shown, "
                     f"the last key's full map "
                     f"{r['last_ms']:.4g} ms after it"))
    for r in res.get("design_map", []):
        lines.append(f"  {r['backend']:<16} " + (f"design map failed: {r['error']}" if "error" in r else
                     f"design map {r['resolution']}x{r['resolution']} ({r['problems']} problems"
                     f"{', ' + r['device'] if r['device'] else ''}): {r['median_ms']:>7.4g} ms median "
                     f"(solve {r['solve_median_ms']:.4g} ms, draw {r['draw_median_ms']:.4g} ms"
                     + (f"; a key back, the map kept: {r['back_ms']:.4g} ms" if "back_ms" in r else "")
                     + ("; the map solved beside the frame: solve is the worker's, draw the rest)" if r.get("overlap")
                        else ")")))
    for r in res.get("viewer", []):
        lines.append(f"  {r['backend']:<16} " + (f"failed: {r['error']}" if "error" in r else
                     f"N={r['N']:<4} {r['median_ms']:>7.3g} ms median, {r['max_ms']:.3g} ms max "
                     f"(solve {_fmt(r['solve_median_ms'])} ms, draw {_fmt(r.get('draw_median_ms'))} ms; "
                     f"backend used {r['used']})"))
    lines += ["", "dLAC spline, 10 spans at M = 64 (N = 39 a span; the whole tangent search):"]
    for r in res.get("spline", []):
        head = f"  {r['backend']:<16} {r['float_type']:<8} {r.get('search', 'grid'):<5} {'+G2 ' if r.get('g2', True) else 'no G2'}"
        lines.append(head + (f" {r['skipped']}" if "skipped" in r else
                             f" {r['ms_per_spline']:>9.4g} ms/spline  ({r['problems_solved']} problems, J = {r['energy']:.4g})"))
    for m in res.get("memory", []):
        lines.append(f"  memory: {m['problems']} S problems on {m['backend']}: "
                     + (f"peak {m['peak_gib']:.2f} GiB, {m['wall_s']:.1f} s" if "peak_bytes" in m
                        else f"failed: {m['error']}"))
    lines += ["", "notes:"] + [f"  {n}" for n in res["notes"]]
    return "\n".join(lines)
