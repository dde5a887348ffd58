"""Splines as an Arrow table (one row per span) and as export files (JSON, CSV).

    spans_table(results) -> pyarrow.Table         SPAN_SCHEMA, for `dlac spline -o out.parquet`
    to_json(results) / to_csv(results) -> str      `dlac spline --export out.json|out.csv`

Angles in radians; lengths in the points' units; curvature in 1/length (counter-clockwise
positive).  jump_start: the curvature jump c0 - c1 at the span's start point where that point
is a joint (null at an open spline's first point).  two_sided: an S span that is the two-sided
S-dLAC of docs/two_sided_s.md (97)-(112) (the G2 polish's, docs/spline.md (145)-(151)): kappa and
delta before its inflection edge, kappa_r and delta_r after it (null for the paper's members).
"""
from __future__ import annotations

import io
import json

import pyarrow as pa

from ..model.numbers import json_safe

FORMAT = "dlac-spline/1"
SPAN_SCHEMA = pa.schema([
    ("spline", pa.int32()), ("name", pa.string()), ("span", pa.int32()), ("start", pa.int32()),
    ("end", pa.int32()), ("closed", pa.bool_()), ("x0", pa.float64()), ("y0", pa.float64()),
    ("theta0", pa.float64()), ("x1", pa.float64()), ("y1", pa.float64()), ("theta1", pa.float64()),
    ("alpha", pa.float64()), ("weight", pa.float64()), ("N", pa.int32()), ("shape", pa.string()),
    ("n", pa.int32()), ("delta", pa.float64()), ("z", pa.float64()), ("beta", pa.float64()),
    ("q0", pa.float64()), ("kappa", pa.float64()), ("two_sided", pa.bool_()), ("kappa_r", pa.float64()),
    ("delta_r", pa.float64()), ("energy", pa.float64()), ("excess", pa.float64()),
    ("curvature_start", pa.float64()), ("curvature_end", pa.float64()), ("jump_start", pa.float64()),
    ("spline_energy", pa.float64()), ("spline_problems_solved", pa.int64()),
])


def spans_table(results, names=None) -> pa.Table:
    cols = {f.name: [] for f in SPAN_SCHEMA}
    for i, r in enumerate(results):
        spec = r.spec
        jump_at = dict(zip((int(j) for j in r.joints), (float(v) for v in r.joint_curvature_jumps)))
        for sp in r.spans:
            P0, P1 = spec.points[sp.start], spec.points[sp.end]
            row = dict(spline=i, name=spec.name, span=sp.index, start=sp.start, end=sp.end, closed=spec.closed,
                       x0=float(P0[0]), y0=float(P0[1]), theta0=float(r.tangents[sp.start]), x1=float(P1[0]),
                       y1=float(P1[1]), theta1=float(r.tangents[sp.end]), alpha=spec.alpha, weight=spec.weight,
                       N=sp.N, shape=sp.shape, n=sp.n, delta=sp.delta, z=sp.z, beta=sp.beta, q0=sp.q0,
                       kappa=sp.kappa, two_sided=sp.two_sided, kappa_r=sp.kappa_r, delta_r=sp.delta_r,
                       energy=sp.energy, excess=sp.excess, curvature_start=sp.curvature_start,
                       curvature_end=sp.curvature_end, jump_start=jump_at.get(sp.start),
                       spline_energy=r.energy, spline_problems_solved=r.problems_solved)
            for k, v in row.items():
                cols[k].append(v)
    return pa.Table.from_pydict(cols, schema=SPAN_SCHEMA)


def to_json(results) -> str:
    """Every spline in full (as `dlac spline --json`), with the format tag."""
    return json.dumps({"format": FORMAT, "angles": "radians", "splines": [json_safe(r.to_dict()) for r in results]},
                      allow_nan=False) + "\n"


def to_csv(results) -> str:
    """Polylines, long format: spline, name, span, vertex, x, y, curvature (on the segment that
    starts at the vertex; empty at a span's last vertex)."""
    out = io.StringIO()
    out.write("spline,name,span,vertex,x,y,curvature\n")
    for i, r in enumerate(results):
        name = (r.spec.name or "").replace('"', '""')
        for sp, sol in zip(r.spans, r.solutions()):
            for k, (x, y) in enumerate(sol.vertices):
                c = f"{sol.curvature[k]:.17g}" if k < len(sol.curvature) else ""
                out.write(f'{i},"{name}",{sp.index},{k},{x:.17g},{y:.17g},{c}\n')
    return out.getvalue()
