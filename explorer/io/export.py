"""Export a solved scene: JSON (every family in full), CSV (polylines, long format), SVG and
DXF (world coordinates, layered, to scale in the scene's units: explorer.model.drawing).

Items are polylines in the world frame: the chosen dLAC of each problem ("dlac"), optionally
every other member ("member"), the smooth LAC of the same G1 problem ("lac", lacg1) and the
scene's [[curve]] entries ("qac" / "dqac").
"""
from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass

import numpy as np

from kernels.extras import require

from ..model.drawing import COLOURS as PALETTE, Shape, to_dxf as dxf, to_svg as svg
from ..model.errors import DLACError
from ..model.numbers import json_safe

FORMAT = "dlac-export/1"
SMOOTH_POINTS = 401


@dataclass
class Item:
    kind: str            # dlac | member | lac | qac | dqac
    name: str
    problem: int | None
    member: int | None
    status: str
    points: np.ndarray
    colour: int | None = None      # palette index (default: the problem's, else the item's)


def smooth_curve(fam):
    """The smooth LAC of the family's shape class nearest the family (None if none exists)."""
    from ..theory.limits import smooth_reference       # scipy: only where a smooth curve is drawn
    try:
        return smooth_reference(fam.problem)
    except DLACError:
        return None


CRITERION_NAMES = {"energy": "minimum energy", "limit": "limit-consistent", "two_sided": "two-sided S-dLAC"}


def collect(scene, families, *, all_members: bool = False, smooth: bool = False,
            also: dict | None = None) -> list[Item]:
    """The polylines to export: the chosen dLAC of each family (kind "dlac"), with all_members
    every other member ("member", status kept: rejected ones are flagged), with smooth the
    smooth LAC ("lac"), and the scene's [[curve]] entries.  also = {criterion: [choice per
    family]}: the members further criteria choose are "dlac" items too, named by criterion and
    coloured by it (`dlac export --choose energy,limit`)."""
    items = []
    also = also or {}
    for i, fam in enumerate(families):
        name = fam.problem.name or f"problem {i + 1}"
        picks: dict[int, list[str]] = {}
        for crit, choice in [(fam.criterion, fam.choice)] + [(c, v[i]) for c, v in also.items()]:
            if choice is not None and crit not in picks.setdefault(choice, []):
                picks[choice].append(crit)
        order = [fam.criterion] + list(also)
        for j, s in enumerate(fam.solutions):
            if j in picks:
                crits = picks[j]
                label = name
                if also:
                    n = f"n = {s.n}" if s.n is not None else f"beta = {s.beta:.4g}"
                    label = f"{' = '.join(CRITERION_NAMES.get(c, c) for c in crits)} ({n})"
                    label = label if len(families) == 1 else f"{name}: {label}"
                colour = order.index(crits[0]) if also else None
                items.append(Item("dlac", label, i, j, s.status, s.vertices, colour))
            elif all_members:
                items.append(Item("member", name, i, j, s.status, s.vertices))
        if smooth:
            ref = smooth_curve(fam)
            if ref is not None:
                items.append(Item("lac", name, i, None, "ok", ref.points(SMOOTH_POINTS)))
    for c in scene.curves:
        items.append(Item(c.kind, c.name, None, None, "ok", c.points()))
    return items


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
    return json.dumps(json_safe(doc), allow_nan=False) + "\n"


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


def tangent_segments(fam, length_share: float = 0.11) -> list[np.ndarray]:
    """The end tangents of a family's G1 problem as two segments (world): the start tangent
    arriving at the start point, the end tangent leaving the end point, 0.11 l long (as drawn
    by the viewer)."""
    pb = fam.problem
    ell = math.hypot(pb.x1 - pb.x0, pb.y1 - pb.y0)
    s, e = np.array([pb.x0, pb.y0]), np.array([pb.x1, pb.y1])
    u0 = np.array([math.cos(pb.theta0), math.sin(pb.theta0)])
    u1 = np.array([math.cos(pb.theta1), math.sin(pb.theta1)])
    L = length_share * ell
    return [np.stack([s - L * u0, s]), np.stack([e, e + L * u1])]


def shapes(items: list[Item], families=()) -> list:
    """The items (and the end tangents of every family) as layered shapes for SVG / DXF
    (explorer.model.drawing): chosen, family, rejected, smooth, scene_curves, tangents."""
    out = []
    for n, it in enumerate(items):
        idx = it.colour if it.colour is not None else (it.problem if it.problem is not None else n)
        colour = PALETTE[idx % len(PALETTE)]
        meta = {"kind": it.kind, "problem": it.problem, "member": it.member, "status": it.status}
        if it.kind == "dlac":
            out.append(Shape("chosen", it.name, it.points, colour, dots=True, meta=meta))
        elif it.kind == "member":
            out.append(Shape("family" if it.status == "ok" else "rejected",
                             f"{it.name}, member {it.member} ({it.status})", it.points, meta=meta))
        elif it.kind == "lac":
            out.append(Shape("smooth", f"smooth LAC: {it.name}", it.points, meta=meta))
        else:
            out.append(Shape("scene_curves", it.name, it.points, colour, dots=it.kind == "dqac", meta=meta))
    for i, fam in enumerate(families):
        name = fam.problem.name or f"problem {i + 1}"
        for end, seg in zip(("start", "end"), tangent_segments(fam)):
            out.append(Shape("tangents", f"{name}: {end} tangent", seg, meta={"kind": "tangent", "problem": i}))
    return out


def drawing_meta(scene) -> dict:
    from .. import __version__
    return {"scene": scene.path, "scene_sha256": scene.sha256, "dlac_version": __version__}


def to_svg(items: list[Item], title: str, families=(), meta: dict | None = None, width: int = 900,
           units: str | None = "mm") -> str:
    """SVG in the curves' own coordinates (explorer.model.drawing): viewBox in world units, y up,
    width and height in `units` (to scale; None: `width` pixels), one group per layer, a legend
    group, metadata in <desc>."""
    return svg(shapes(items, families), title, meta, width, units=units)


def to_dxf(items: list[Item], title: str, families=(), meta: dict | None = None, units: str | None = "mm") -> bytes:
    """DXF through ezdxf: one LWPOLYLINE per curve on the layers chosen / family / rejected /
    smooth / scene_curves, a LINE per end tangent on tangents (explorer.model.drawing), $INSUNITS
    of `units`."""
    require("ezdxf", "DXF export")
    return dxf(shapes(items, families), title, meta, units=units)
