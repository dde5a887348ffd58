"""Export a solved scene: JSON (every family in full), CSV (polylines, long format), SVG.

Items are polylines in the world frame: the chosen dLAC of each problem ("dlac"), optionally
every other member ("member"), the smooth LAC of the same G1 problem ("lac", lacg1) and the
scene's [[curve]] entries ("qac" / "dqac").
"""
from __future__ import annotations

import html
import io
import json
import math
from dataclasses import dataclass

import numpy as np

FORMAT = "dlac-export/1"
SMOOTH_POINTS = 401
COLOURS = ("#1f4e9c", "#c0392b", "#2e8540", "#8e44ad", "#d35400", "#16a085", "#7f6000", "#34495e")


@dataclass
class Item:
    kind: str            # dlac | member | lac | qac | dqac
    name: str
    problem: int | None
    member: int | None
    status: str
    points: np.ndarray


def smooth_curve(fam):
    """The smooth LAC of the family's shape class nearest the family (None if none exists)."""
    from ..theory.limits import smooth_reference
    from ..model.errors import DLACError
    try:
        return smooth_reference(fam.problem)
    except DLACError:
        return None


def collect(scene, families, *, all_members: bool = False, smooth: bool = False) -> list[Item]:
    items = []
    for i, fam in enumerate(families):
        name = fam.problem.name or f"problem {i + 1}"
        for j, s in enumerate(fam.solutions):
            if j == fam.choice:
                items.append(Item("dlac", name, i, j, s.status, s.vertices))
            elif all_members:
                items.append(Item("member", name, i, j, s.status, s.vertices))
        if smooth:
            ref = smooth_curve(fam)
            if ref is not None:
                items.append(Item("lac", name, i, None, "ok", ref.points(SMOOTH_POINTS)))
    for c in scene.curves:
        items.append(Item(c.kind, c.name, None, None, "ok", c.points()))
    return items


def _finite(x):
    """JSON-safe: non-finite floats become null."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, np.generic):
        return _finite(x.item())
    return x


def to_json(scene, families, items: list[Item]) -> str:
    fams = []
    for fam in families:
        d = fam.to_dict()
        pb = fam.problem
        d["problem"] = {"x0": pb.x0, "y0": pb.y0, "theta0": pb.theta0, "x1": pb.x1, "y1": pb.y1,
                        "theta1": pb.theta1, "alpha": pb.alpha, "N": pb.N, "angles": "radians"}
        for sd, s in zip(d["solutions"], fam.solutions):
            sd["q"] = s.q.tolist()
            sd["curvature"] = s.curvature.tolist()
        fams.append(d)
    extra = [{"kind": it.kind, "name": it.name, "problem": it.problem, "points": it.points.tolist()}
             for it in items if it.kind in ("lac", "qac", "dqac")]
    doc = {"format": FORMAT, "scene": {"path": scene.path, "title": scene.title, "sha256": scene.sha256},
           "families": fams, "curves": extra}
    return json.dumps(_finite(doc), allow_nan=False) + "\n"


def to_csv(items: list[Item]) -> str:
    out = io.StringIO()
    out.write("item,kind,name,problem,member,status,k,x,y\n")
    for n, it in enumerate(items):
        name = '"' + it.name.replace('"', '""') + '"'
        pre = f"{n},{it.kind},{name},{'' if it.problem is None else it.problem},"
        pre += f"{'' if it.member is None else it.member},{it.status},"
        for k, (x, y) in enumerate(it.points):
            out.write(f"{pre}{k},{x:.12g},{y:.12g}\n")
    return out.getvalue()


def to_svg(items: list[Item], title: str, width: int = 900) -> str:
    pts = np.vstack([it.points for it in items]) if items else np.zeros((1, 2))
    lo, hi = pts.min(0), pts.max(0)
    span = np.maximum(hi - lo, 1e-12)
    pad = 0.05 * span.max()
    lo, span = lo - pad, span + 2 * pad
    scale = width / span[0]
    height = max(50, int(round(span[1] * scale)))
    tx = lambda P: " ".join(f"{(x - lo[0]) * scale:.3f},{(hi[1] + pad - y) * scale:.3f}" for x, y in P)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'viewBox="0 0 {width} {height}">', f"<title>{html.escape(title)}</title>",
           '<rect width="100%" height="100%" fill="white"/>']
    order = {"member": 0, "lac": 1, "qac": 2, "dqac": 2, "dlac": 3}
    for n, it in sorted(enumerate(items), key=lambda e: order[e[1].kind]):
        colour = COLOURS[(it.problem if it.problem is not None else n) % len(COLOURS)]
        style = {"dlac": f'stroke="{colour}" stroke-width="1.6"',
                 "member": 'stroke="#b0b0b0" stroke-width="0.8"',
                 "lac": 'stroke="#222222" stroke-width="1" stroke-dasharray="5,3"',
                 "qac": f'stroke="{colour}" stroke-width="1.4"',
                 "dqac": f'stroke="{colour}" stroke-width="1.2"'}[it.kind]
        if it.status != "ok":
            style = 'stroke="#d62728" stroke-width="1" stroke-dasharray="2,2"'
        label = f"{it.kind}: {it.name}" + (f" (member {it.member}, {it.status})" if it.member is not None else "")
        out.append(f'<polyline fill="none" {style} points="{tx(it.points)}">'
                   f"<title>{html.escape(label)}</title></polyline>")
        if it.kind in ("dlac", "dqac") and len(it.points) <= 400:
            out += [f'<circle cx="{c.split(",")[0]}" cy="{c.split(",")[1]}" r="1.6" fill="{colour}"/>'
                    for c in tx(it.points).split()]
    out.append("</svg>")
    return "\n".join(out) + "\n"
