"""Curves where designers work: SVG and DXF in the curves' own (world) coordinates.

A drawing is a list of Shapes (a polyline, its layer, its name).  Layers, in drawing order:

    family        other feasible members of a family            thin grey
    rejected      members violating (83)/(84) (Fig. 10)         dashed red
    smooth        the smooth LAC of the same G1 problem         dashed dark
    scene_curves  a scene's [[curve]] entries (qAC / dqAC)      coloured
    tangents      the end tangents of each G1 problem           orange lines
    chosen        the chosen dLAC of each problem               bold, coloured, vertices dotted
    curve         a single curve (Curve.to_svg / to_dxf)        bold

Units: the world coordinates are lengths in `units` (a scene's `units` key, default "mm";
UNIT_SCALE): SVG width and height are those of the viewBox in that unit (width="90mm": one
viewBox unit is one unit, so the drawing is to scale; m and ft are written as mm and in), DXF
$INSUNITS names it (ezdxf.units).  units=None: the old unitless drawing (SVG width in pixels,
$INSUNITS 0).

SVG: the viewBox is in world units; one group flips y (transform="scale(1 -1)") so that y points
up as in the world frame, and the coordinates inside are the world coordinates written with
full float precision (repr); strokes do not scale (vector-effect="non-scaling-stroke", widths in
px); every layer is a group (an Inkscape layer), the legend a separate group outside the
flipped one, the metadata (JSON) in <desc>.

DXF (ezdxf, R2010, $INSUNITS of the units): one LWPOLYLINE per curve on its layer, a LINE per tangent, the
name and kind of each in XDATA (application "DLAC"), the metadata as custom header properties.
Coordinates are stored as binary64 values written by ezdxf: they read back equal to ~1e-16.
"""
from __future__ import annotations

import html
import io
import json
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import DLACError, InputError

FORMAT_SVG = "dlac-svg/1"
FORMAT_DXF = "dlac-dxf/1"
COLOURS = ("#1f4e9c", "#c0392b", "#2e8540", "#8e44ad", "#d35400", "#16a085", "#7f6000", "#34495e")
LAYER_ORDER = ("family", "rejected", "smooth", "scene_curves", "tangents", "chosen", "curve")
LAYER_LABELS = {"family": "family (other feasible members)", "rejected": "rejected: violates (83)/(84)",
                "smooth": "smooth LAC (same G1 data)", "scene_curves": "scene curves",
                "tangents": "end tangents", "chosen": "chosen dLAC", "curve": "curve"}
# layer: SVG stroke (colour, width px, dasharray px or None); DXF (ACI colour, linetype)
SVG_STYLE = {"family": ("#b0b0b0", 0.8, None), "rejected": ("#d62728", 1.0, "4 3"),
             "smooth": ("#222222", 1.0, "6 4"), "scene_curves": (None, 1.4, None),
             "tangents": ("#e67e22", 1.2, None), "chosen": (None, 1.8, None), "curve": (None, 1.8, None)}
DXF_STYLE = {"family": (8, "CONTINUOUS"), "rejected": (1, "DASHED"), "smooth": (250, "DASHED2"),
             "scene_curves": (3, "CONTINUOUS"), "tangents": (30, "CONTINUOUS"), "chosen": (5, "CONTINUOUS"),
             "curve": (5, "CONTINUOUS")}
MAX_DOTS = 400            # vertices drawn as dots up to this many per curve
DEFAULT_UNITS = "mm"
# a unit -> (factor, SVG length unit): width = viewBox width x factor, in that CSS unit
UNIT_SCALE = {"mm": (1.0, "mm"), "cm": (1.0, "cm"), "m": (1000.0, "mm"), "in": (1.0, "in"), "ft": (12.0, "in")}
# a unit -> DXF $INSUNITS (ezdxf.units: IN 1, FT 2, MM 4, CM 5, M 6)
DXF_INSUNITS = {"mm": 4, "cm": 5, "m": 6, "in": 1, "ft": 2}


def _check_units(units) -> None:
    if units is not None and units not in UNIT_SCALE:
        raise InputError(f"units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")


def svg_length(value: float, units: str) -> str:
    """A length of `value` units as an SVG width / height attribute ('90mm')."""
    factor, unit = UNIT_SCALE[units]
    return f"{float(value) * factor:.10g}{unit}"


@dataclass
class Shape:
    """One polyline of a drawing: `points` (k, 2) in world coordinates on `layer`; `colour` (SVG,
    None: the layer's), `dots`: mark the vertices, `meta`: written as data-* attributes (SVG)
    and XDATA (DXF)."""
    layer: str
    name: str
    points: np.ndarray
    colour: str | None = None
    dots: bool = False
    meta: dict = field(default_factory=dict)


def family_shapes(family, name: str = "") -> list[Shape]:
    """A Family (explorer.model.family) as shapes: its other members (family / rejected), its
    end tangents (0.11 l long) and its chosen member (chosen, vertices dotted)."""
    pb = family.problem
    name = name or pb.name or f"{family.shape}-shaped, N = {pb.N}"
    out = [Shape("family" if s.status == "ok" else "rejected", f"member {j} ({s.status})", s.vertices)
           for j, s in enumerate(family.solutions) if j != family.choice]
    L = 0.11 * float(np.hypot(pb.x1 - pb.x0, pb.y1 - pb.y0))
    for end, (x, y, t, sign) in (("start", (pb.x0, pb.y0, pb.theta0, -1)), ("end", (pb.x1, pb.y1, pb.theta1, 1))):
        seg = np.array([[x, y], [x + sign * L * np.cos(t), y + sign * L * np.sin(t)]])
        out.append(Shape("tangents", f"{end} tangent", seg if sign > 0 else seg[::-1]))
    if family.chosen is not None:
        out.append(Shape("chosen", name, family.chosen.vertices, COLOURS[0], dots=True))
    return out


def notebook_svg(shapes: list[Shape], title: str, width: int = 560) -> str:
    """The SVG a notebook shows (`_repr_svg_`): the drawing of to_svg, `width` pixels wide."""
    return to_svg(shapes, title, width=width, units=None)


def _num(x: float) -> str:
    """A coordinate with full precision: repr() reads back to the same binary64."""
    return repr(float(x))


def _bounds(shapes) -> tuple[np.ndarray, np.ndarray]:
    pts = [np.asarray(s.points, float) for s in shapes if len(s.points)]
    if not pts:
        return np.zeros(2), np.ones(2)
    allp = np.concatenate(pts)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    if not len(allp):
        return np.zeros(2), np.ones(2)
    return allp.min(0), allp.max(0)


def _legend_entries(shapes) -> list[tuple[str, str, float, str | None]]:
    """(label, colour, width, dash) once per chosen curve / scene curve, once per other layer."""
    out, seen = [], set()
    for layer in reversed(LAYER_ORDER):
        for s in shapes:
            if s.layer != layer:
                continue
            colour, width, dash = SVG_STYLE[layer]
            if layer in ("chosen", "scene_curves", "curve"):
                label = s.name if layer != "chosen" else f"chosen: {s.name}"
                if label in seen:
                    continue
                seen.add(label)
                out.append((label, s.colour or colour or COLOURS[0], width, dash))
            elif layer not in seen:
                seen.add(layer)
                out.append((LAYER_LABELS[layer], colour, width, dash))
    return out


def to_svg(shapes: list[Shape], title: str, meta: dict | None = None, width: int = 900,
           legend: bool = True, units: str | None = DEFAULT_UNITS) -> str:
    """An SVG document of the shapes in world coordinates (module docstring): to scale in
    `units` (width and height those of the viewBox), units=None: `width` pixels wide."""
    _check_units(units)
    lo, hi = _bounds(shapes)
    with np.errstate(over="ignore", invalid="ignore"):                 # extents beyond float64: below
        span = np.maximum(hi - lo, 1e-12 * max(1.0, float(np.max(np.abs(np.concatenate([lo, hi]))))))
    pad = 0.05 * float(span.max())
    x0, y0 = float(lo[0]) - pad, float(lo[1]) - pad
    w, h = float(span[0]) + 2 * pad, float(span[1]) + 2 * pad
    entries = _legend_entries(shapes) if legend else []
    fs = 0.028 * max(w, h)                                 # legend font size, world units
    legend_w = (max(len(e[0]) for e in entries) * 0.58 * fs + 3.2 * fs) if entries else 0.0
    legend_h = (len(entries) + 0.6) * 1.5 * fs
    h_all = max(h, legend_h)
    vb_w = w + legend_w
    if not (math.isfinite(vb_w) and math.isfinite(h_all) and vb_w > 0):
        raise DLACError(f"the drawing spans [{float(lo[0]):.3g}, {float(hi[0]):.3g}] x [{float(lo[1]):.3g}, "
                        f"{float(hi[1]):.3g}]: its extent is beyond the float64 range")
    if units is None:           # a drawing 1e300 times as tall: 20 widths
        size = f'width="{width}" height="{max(50, int(round(width * min(h_all / vb_w, 20.0))))}"'
    else:
        size = f'width="{svg_length(vb_w, units)}" height="{svg_length(h_all, units)}"'
    doc = {"format": FORMAT_SVG, "units": units or "world (the lengths of the G1 data)", "y": "up: the group "
           "'curves' is transform=scale(1 -1); its coordinates are the world coordinates", **(meta or {})}
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
           f'{size} viewBox="{_num(x0)} {_num(-(y0 + h_all))} {_num(vb_w)} {_num(h_all)}">',
           f"<title>{html.escape(title)}</title>",
           f"<desc>{html.escape(json.dumps(doc, default=str))}</desc>",
           '<g id="curves" transform="scale(1 -1)" fill="none" stroke-linejoin="round" stroke-linecap="round">']
    dot_r = 0.0035 * max(w, h)
    for layer in LAYER_ORDER:
        mine = [s for s in shapes if s.layer == layer]
        if not mine:
            continue
        out.append(f'<g id="{layer}" inkscape:groupmode="layer" inkscape:label="{layer}">')
        colour, sw, dash = SVG_STYLE[layer]
        for s in mine:
            col = s.colour or colour or COLOURS[0]
            attrs = f'stroke="{col}" stroke-width="{sw}" vector-effect="non-scaling-stroke"'
            if dash:
                attrs += f' stroke-dasharray="{dash}"'
            data = "".join(f' data-{k}="{html.escape(str(v))}"' for k, v in s.meta.items() if v is not None)
            pts = " ".join(f"{_num(x)},{_num(y)}" for x, y in np.asarray(s.points, float))
            out.append(f'<polyline {attrs}{data} points="{pts}"><title>{html.escape(s.name)}</title></polyline>')
            if s.dots and len(s.points) <= MAX_DOTS:
                out.append(f'<g class="vertices" fill="{col}" stroke="none">' +
                           "".join(f'<circle cx="{_num(x)}" cy="{_num(y)}" r="{_num(dot_r)}"/>'
                                   for x, y in np.asarray(s.points, float)) + "</g>")
        out.append("</g>")
    out.append("</g>")
    if entries:
        lx, ly = x0 + w + 0.6 * fs, -(y0 + h_all) + 1.2 * fs
        out.append(f'<g id="legend" font-family="DejaVu Sans, Arial, sans-serif" font-size="{_num(fs)}" fill="#222222">')
        for i, (label, col, sw, dash) in enumerate(entries):
            y = ly + i * 1.5 * fs
            d = f' stroke-dasharray="{dash}"' if dash else ""
            out.append(f'<line x1="{_num(lx)}" y1="{_num(y - 0.35 * fs)}" x2="{_num(lx + 2 * fs)}" '
                       f'y2="{_num(y - 0.35 * fs)}" stroke="{col}" stroke-width="{sw * 1.5}" '
                       f'vector-effect="non-scaling-stroke"{d}/>')
            out.append(f'<text x="{_num(lx + 2.5 * fs)}" y="{_num(y)}">{html.escape(label)}</text>')
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def to_dxf(shapes: list[Shape], title: str, meta: dict | None = None, units: str | None = DEFAULT_UNITS) -> bytes:
    """A DXF document (R2010) of the shapes in world coordinates (module docstring), its
    $INSUNITS those of `units` (None: 0, unitless)."""
    _check_units(units)
    import ezdxf                                  # ~0.5 s to import: only where a DXF is written
    doc = ezdxf.new("R2010", setup=True)
    doc.header["$INSUNITS"] = DXF_INSUNITS[units] if units else 0
    if units:
        doc.header["$MEASUREMENT"] = 0 if units in ("in", "ft") else 1      # imperial / metric
    doc.appids.add("DLAC")
    props = {"dlac.format": FORMAT_DXF, "dlac.title": title, "dlac.units": units or "unitless",
             **{f"dlac.{k}": v for k, v in (meta or {}).items()}}
    for k, v in props.items():
        doc.header.custom_vars.append(k, str(v)[:250])
    for layer in LAYER_ORDER:                     # every layer, used or not: the same set in every file
        colour, ltype = DXF_STYLE[layer]
        doc.layers.add(layer, color=colour, linetype=ltype)
    msp = doc.modelspace()
    for layer in LAYER_ORDER:
        for s in (s for s in shapes if s.layer == layer):
            pts = [(float(x), float(y)) for x, y in np.asarray(s.points, float)]
            if layer == "tangents" and len(pts) == 2:
                e = msp.add_line(pts[0], pts[1], dxfattribs={"layer": layer})
            else:
                e = msp.add_lwpolyline(pts, format="xy", dxfattribs={"layer": layer})
            xdata = [(1000, s.name[:250])] + [(1000, f"{k}={v}"[:250]) for k, v in s.meta.items() if v is not None]
            e.set_xdata("DLAC", xdata)
    buf = io.StringIO()
    doc.write(buf)
    return buf.getvalue().encode("utf-8")
