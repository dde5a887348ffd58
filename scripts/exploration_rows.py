"""Issue 30's three exploration rows for one tree (PYTHONPATH picks it), in one process, offscreen:
the design map 256 x 256 from a changed alpha to the map on screen, a drag frame at N = 300 and the
11-point splines (the bench wave and a spiral), on each backend named.

    xvfb-run -a python scripts/exploration_rows.py TAG BACKEND[,BACKEND...] [map,overlap,frame,spline]

"overlap": the map with the map solved beside the frame off and on (ViewerState.map_overlap),
alternating twice, in this process.

Run two trees alternately (PYTHONPATH=tree_a, then tree_b, twice) to compare them in one session;
BENCHMARKS.md's exploration sections were measured so."""
import statistics
import sys
import time

import numpy as np

from explorer.figure import create_context
from explorer.model.splinespec import SplineSpec
from explorer.viewer.interactive import frame_time, map_frame_time
from kernels import get_backend
import explorer.splines as S

tag, backends = sys.argv[1], sys.argv[2].split(",")
what = sys.argv[3].split(",") if len(sys.argv) > 3 else ["map", "frame", "spline"]
ms = lambda v: np.round(1e3 * np.asarray(v), 1).tolist()          # noqa: E731
ctx = create_context()
for name in backends:
    if "map" in what:
        st = {}
        t = map_frame_time(name, 256, repeats=4, ctx=ctx, stats=st)
        print(f"{tag} map256 {name}: frames ms {ms(t)} solve {ms(st['solve'])}", flush=True)
    if "overlap" in what:
        for ov in (False, True, False, True):
            st = {}
            t = map_frame_time(name, 256, repeats=4, ctx=ctx, stats=st, overlap=ov)
            print(f"{tag} map256 {name} overlap={ov}: frames ms {ms(t)} solve {ms(st['solve'])}", flush=True)
    if "frame" in what:
        st = {}
        t = frame_time(name, 300, repeats=15, ctx=ctx, stats=st)
        print(f"{tag} frame300 {name}: median {1e3 * statistics.median(t):.1f} ms "
              f"solve {1e3 * statistics.median(st['solve']):.1f}", flush=True)
    if "spline" in what:
        wave, _ = S.bench_case()
        u = np.linspace(0.0, 1.5 * np.pi, 11)
        r = 1.0 + 0.3 * u
        spiral = SplineSpec.make(np.stack([r * np.cos(u), r * np.sin(u)], 1), alpha=-1.0, N=39, name="spiral")
        be = get_backend(name)
        for label, spec in (("wave", wave), ("spiral", spiral)):
            ts = []
            for _ in range(4):
                t0 = time.perf_counter()
                res = S.solve(spec, be, S.SearchOptions())
                ts.append(time.perf_counter() - t0)
            print(f"{tag} spline11 {name} {label}: ms {ms(ts)} J={res.energy:.6g} "
                  f"maxjump={res.max_relative_jump():.3g} problems={res.problems_solved}", flush=True)
ctx.release()
