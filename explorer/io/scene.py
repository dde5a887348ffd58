"""Scenes: TOML files (stdlib tomllib) holding one or many G1 problems and sweep ranges.

    title = "Fig. 11"
    angles = "degrees"            # or "radians"; applies to theta0 and theta1
    units = "mm"                  # the length unit of the coordinates (SVG / DXF drawn to scale)
    [defaults]                    # merged into every problem
    alpha = "-2/3"                # a number or a fraction string
    N = 39
    start = [0.0, 0.0]
    end = [1.0, 0.0]
    theta0 = 60
    [[problem]]
    name = "theta1 = 15"
    theta1 = 15
    [[curve]]                     # optional: a qAC/dqAC from its parameters (explorer.theory.curves)
    kind = "qac"
    alpha = -1
    theta = [0, 300]
    [sweep]                       # optional: cartesian product, applied to every problem
    theta1 = { start = 5, stop = 55, num = 11 }    # or a list of values
    alpha = [-1.0, -0.5]
    [[spline]]                    # optional: a dLAC spline through points (explorer.spline, `dlac spline`)
    points = [[0, 0], [2, 1], [4, 0]]
    alpha = -1
    N = 39                        # per span (or a list, one a span), or N_total = 120 (by chord length)
    closed = false
    weight = 1e4                  # w of the joint term (default 1e4)
    start_tangent = 30            # optional fixed tangents, in the scene's angle unit; also
    fixed = { 1 = 0 }             #   end_tangent, and fixed = {point index = angle, ...}
    [candidates]                  # optional: the raw grid of `dlac sweep --candidates`
    delta = { start = 1e-3, stop = 1e3, num = 61 }   # spaced geometrically; or a list (> 0)
    n = "all"                     # every n in 1..N-1, or "lemma": those inside (85) only
    include_rejected = false      # true: solve/sweep also n outside (85), flagged (--all-n)
    [render]                      # optional: size, map, comb, ... of `dlac render`, `export`, `view`
    size = "800x500"              # and named variants for `dlac regress` (explorer.io.render_spec)

A [sweep] spans the cartesian product of its axes for every [[problem]] (or, without any,
for [defaults] alone): problems are numbered entry by entry, the last axis varying fastest.
Without [candidates] the raw grid is DEFAULT_CANDIDATES: 61 delta values spaced
geometrically from 1e-3 to 1e3, every n.  Every key is checked; an error
names the key and the file.
"""
from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.errors import DLACError, InputError, LimitError
from .builtin import resolve_scene
from ..model.numbers import MAX_TEXT, check_text, parse_integer, parse_number as _number, quote
from ..model.problem import MAX_N, VALUE_KEYS, first_invalid
from ..model.problems import COLUMNS, Problems
from ..model.splinespec import DEFAULT_WEIGHT, SplineSpec
from ..pipeline.limits import MEMORY_FRACTION, default_max_memory, format_bytes
from ..theory.curves import parse_curve
from .render_spec import DEFAULT_UNITS, RenderVariant, parse_render, parse_units

TOP_KEYS = {"title", "description", "angles", "units", "defaults", "problem", "sweep", "candidates", "render",
            "curve", "spline"}
SPLINE_KEYS = {"name", "points", "alpha", "N", "N_total", "closed", "weight", "start_tangent", "end_tangent",
               "fixed", "inflection", "ends"}
PROBLEM_KEYS = {"name", "alpha", "N", "start", "end", "theta0", "theta1"}
SWEEP_KEYS = {"alpha", "N", "theta0", "theta1"}
CANDIDATE_KEYS = {"delta", "n", "include_rejected"}
MAX_PROBLEMS = 10**7          # problems a scene may expand to (--max-problems raises it)
PROBLEM_BYTES = 72            # the columns of one problem
EXPAND_BYTES = 3 * PROBLEM_BYTES + 16   # a problem while the scene expands: its columns, copies, indices
AXIS_VALUE_BYTES = 40         # a sweep value (a Python float in a list, and its float64)
MAX_DEPTH = 16                # tables and arrays nested deeper: not a scene
MAX_STRING = 10_000           # the longest string a scene holds (description; titles, names: MAX_TEXT)
DEFAULT_CANDIDATES = {"delta": list(np.geomspace(1e-3, 1e3, 61)), "n": "all", "include_rejected": False}


@dataclass
class Scene:
    path: str
    title: str
    problems: Problems              # columns; problems[i] is a G1Problem
    sha256: str
    sweep_axes: dict[str, list] = field(default_factory=dict)
    raw: dict = field(default_factory=dict)
    curves: list = field(default_factory=list)          # [[curve]]: explorer.theory.curves.CurveSpec
    splines: list = field(default_factory=list)         # [[spline]]: explorer.model.splinespec.SplineSpec
    candidates: dict = field(default_factory=lambda: dict(DEFAULT_CANDIDATES))
    render: tuple[RenderVariant, ...] = (RenderVariant(),)   # [render]: the plain render first
    units: str = DEFAULT_UNITS                                # `units`: of the coordinates


def _point(v, key, where):
    if not (isinstance(v, list) and len(v) == 2):
        raise InputError(f"{where}: '{key}' must be a pair [x, y], got {quote(v)}")
    return tuple(_number(c, key, where) for c in v)


def _axis_size(v, key, where) -> int:
    """The number of values of a sweep axis, checked before any is made."""
    if isinstance(v, list):
        if not v:
            raise InputError(f"{where}: sweep '{key}' is an empty list")
        return len(v)
    if isinstance(v, dict):
        extra = set(v) - {"start", "stop", "num"}
        if extra or not {"start", "stop", "num"} <= set(v):
            raise InputError(f"{where}: sweep '{key}' needs {{start, stop, num}}, got keys {sorted(v)}")
        try:
            num = parse_integer(v["num"], f"{key}.num", where, lo=1)
        except DLACError:
            raise InputError(f"{where}: sweep '{key}.num' must be a positive integer, got {quote(v['num'])}") from None
        return num
    raise InputError(f"{where}: sweep '{key}' must be a list or {{start, stop, num}}, got {quote(v)}")


def _values(v, key, where) -> list:
    """The values of a sweep axis (numbers as written: fractions and integers kept)."""
    _axis_size(v, key, where)
    if isinstance(v, list):
        return list(v)
    num = int(v["num"])
    lo, hi = _number(v["start"], f"{key}.start", where), _number(v["stop"], f"{key}.stop", where)
    with np.errstate(all="ignore"):
        vals = np.linspace(lo, hi, num)
    if not np.all(np.isfinite(vals)):
        raise InputError(f"{where}: sweep '{key}' from {lo:g} to {hi:g}: its step is beyond the float64 range")
    return list(vals)


def _candidates(v, where, max_values: int = MAX_PROBLEMS) -> dict:
    if not isinstance(v, dict):
        raise InputError(f"{where}: 'candidates' must be a table")
    bad = set(v) - CANDIDATE_KEYS
    if bad:
        raise InputError(f"{where}: unknown candidates key '{sorted(bad)[0]}' (known: {', '.join(sorted(CANDIDATE_KEYS))})")
    out = dict(DEFAULT_CANDIDATES)
    if "delta" in v:
        d = v["delta"]
        if isinstance(d, dict):
            _axis_size(d, "delta", where)                    # checks the keys and num
            if _axis_size(d, "delta", where) > max_values:
                raise LimitError(f"{where}: candidates 'delta.num' = {int(d['num']):,} values, more than {max_values:,}; "
                                 f"raise the limit with --max-problems")
            lo, hi = _number(d["start"], "delta", where), _number(d["stop"], "delta", where)
            if not (lo > 0 and hi > 0):
                raise InputError(f"{where}: candidates 'delta' start and stop must be > 0")
            with np.errstate(all="ignore"):
                vals = list(np.geomspace(lo, hi, int(d["num"])))
        elif isinstance(d, list) and d:
            vals = [_number(x, "delta", where) for x in d]
        else:
            raise InputError(f"{where}: candidates 'delta' must be a non-empty list or {{start, stop, num}}")
        if not all(math.isfinite(x) and x > 0 for x in vals):
            raise InputError(f"{where}: candidates 'delta' values must be finite and > 0")
        out["delta"] = vals
    if "n" in v:
        if v["n"] not in ("all", "lemma"):
            raise InputError(f"{where}: candidates 'n' must be \"all\" or \"lemma\", got {quote(v['n'])}")
        out["n"] = v["n"]
    if "include_rejected" in v:
        if not isinstance(v["include_rejected"], bool):
            raise InputError(f"{where}: [candidates] include_rejected must be true or false")
        out["include_rejected"] = v["include_rejected"]
    return out


def _integer_N(v, where, lo: int | None = 2) -> int:
    """N: an integer (39.0 is 39) in [2, MAX_N], checked before any array holds it."""
    return parse_integer(v, "N", where, lo=lo, hi=MAX_N, lo_note=" (N + 2 vertices)", hi_note=" (a 32-bit integer)")


def check_document(doc: dict, where: str) -> None:
    """Every value of a parsed scene within bounds before any is used: nesting at most
    MAX_DEPTH, strings (and keys) at most MAX_STRING characters (iterative: no recursion)."""
    stack = [(doc, (), 0)]
    while stack:
        v, path, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise LimitError(f"{where}: tables and arrays nested more than {MAX_DEPTH} deep (at '{_dotted(path)}')")
        if isinstance(v, dict):
            for k, x in v.items():
                if len(k) > MAX_TEXT:
                    raise LimitError(f"{where}: a key of {len(k):,} characters (at most {MAX_TEXT:,}): {quote(k, 40)}")
                stack.append((x, path + (k,), depth + 1))
        elif isinstance(v, list):
            stack.extend((x, path + (str(i),), depth + 1) for i, x in enumerate(v))
        elif isinstance(v, str) and len(v) > MAX_STRING:
            raise LimitError(f"{where}: '{_dotted(path)}' is a string of {len(v):,} characters (at most "
                             f"{MAX_STRING:,}): {quote(v, 40)}")


def _dotted(path) -> str:
    return quote(".".join(path), 60).strip("'\"") if path else "<top>"


def _entry(d: dict, axes: dict, to_rad, where: str) -> dict:
    """The columns of one [[problem]] entry across the cartesian product of the sweep axes
    (the last axis varying fastest)."""
    unknown = set(d) - PROBLEM_KEYS
    if unknown:
        raise InputError(f"{where}: unknown key '{sorted(unknown)[0]}' (known: {', '.join(sorted(PROBLEM_KEYS))})")
    for key in ("alpha", "N", "theta0", "theta1"):
        if key not in d and key not in axes:
            raise InputError(f"{where}: missing key '{key}'")
    x0, y0 = _point(d.get("start", [0.0, 0.0]), "start", where)
    x1, y1 = _point(d.get("end", [1.0, 0.0]), "end", where)
    check_text(d.get("name", ""), "name", where)          # validated; the sweep names its problems itself
    sizes = [len(v) for v in axes.values()]
    count = int(np.prod(sizes)) if sizes else 1
    index = dict(zip(axes, np.unravel_index(np.arange(count), sizes))) if sizes else {}

    def column(key, parse):
        if key in axes:
            return np.asarray([parse(v) for v in axes[key]])[index[key]]
        return np.full(count, parse(d[key]))

    angle = lambda key: lambda v: to_rad(_number(v, key, where))  # noqa: E731
    cols = dict(x0=np.full(count, x0), y0=np.full(count, y0), x1=np.full(count, x1), y1=np.full(count, y1),
                theta0=column("theta0", angle("theta0")), theta1=column("theta1", angle("theta1")),
                alpha=column("alpha", lambda v: _number(v, "alpha", where)),
                N=column("N", lambda v: _integer_N(v, where)).astype(np.int64))
    bad = first_invalid(*(cols[k] for k in VALUE_KEYS), cols["N"])
    if bad:
        raise InputError(f"{where}: {bad[1]}")
    return cols


def load_scene(path, max_problems: int = MAX_PROBLEMS, max_memory: float | None = None) -> Scene:
    """A scene from a TOML file, or a built-in scene by name (explorer.io.builtin)."""
    p = resolve_scene(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read scene {path}: {e.strerror or e}") from None
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: not valid TOML: {quote(str(e), 200).strip(chr(39))}") from None
    except RecursionError:
        raise LimitError(f"{path}: not a scene: tables or arrays nested too deep to read") from None
    except (ValueError, OverflowError) as e:                  # int() of a literal beyond 4300 digits
        raise InputError(f"{path}: not valid TOML here: {quote(str(e).split(';')[0], 120).strip(chr(39))}") from None
    except MemoryError:
        raise LimitError(f"{path}: not a scene: too large to read into memory") from None
    return parse_scene(doc, str(path), hashlib.sha256(data).hexdigest(), max_problems, max_memory)


def count_text(n: int) -> str:
    """An integer count for a message: 1,234,567, or 'about 10^4000' beyond 30 digits."""
    return f"{n:,}" if n < 10**30 else f"about 10^{int(n.bit_length() * 0.30103)}"


def approx(n: int) -> float:
    """n as a float, inf beyond float64's range."""
    return float(n) if n.bit_length() < 1000 else math.inf


def check_expansion(total: int, sizes: list, where: str, max_memory: float | None = None) -> None:
    """The memory of expanding a scene to `total` problems (its columns, the index arrays of
    the sweep, the copies of the concatenation; AXIS_VALUE_BYTES per sweep value) against
    --max-memory, before any array is made: a one-line DLACError naming the estimate."""
    need = float(total) * (EXPAND_BYTES + 8 * len(sizes)) + AXIS_VALUE_BYTES * float(sum(sizes))
    limit = max_memory if max_memory is not None else default_max_memory()
    if not need <= limit:
        default = "" if max_memory is not None else f" ({MEMORY_FRACTION:.0%} of this machine's)"
        raise LimitError(f"{where}: the scene expands to {total:,} problems, about {format_bytes(need)} of memory "
                         f"before solving, more than --max-memory {format_bytes(limit)}{default}")


def parse_scene(doc: dict, where: str = "<scene>", sha256: str = "", max_problems: int = MAX_PROBLEMS,
                max_memory: float | None = None) -> Scene:
    if not isinstance(doc, dict):
        raise InputError(f"{where}: a scene must be a table, got {quote(doc)}")
    check_document(doc, where)
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise InputError(f"{where}: unknown key '{sorted(unknown)[0]}' (known: {', '.join(sorted(TOP_KEYS))})")
    angles = doc.get("angles", "degrees")
    if angles not in ("degrees", "radians"):
        raise InputError(f"{where}: 'angles' must be \"degrees\" or \"radians\", got {quote(angles)}")
    to_rad = math.radians if angles == "degrees" else (lambda x: x)
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise InputError(f"{where}: 'defaults' must be a table")
    entries = doc.get("problem", [{}] if "sweep" in doc or defaults else [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise InputError(f"{where}: 'problem' must be an array of tables ([[problem]])")
    sweep = doc.get("sweep", {})
    if not isinstance(sweep, dict):
        raise InputError(f"{where}: 'sweep' must be a table")
    bad = set(sweep) - SWEEP_KEYS
    if bad:
        raise InputError(f"{where}: unknown sweep key '{sorted(bad)[0]}' (known: {', '.join(sorted(SWEEP_KEYS))})")
    per_entry = math.prod(_axis_size(v, k, where) for k, v in sweep.items())   # Python ints: no overflow
    total = per_entry * len(entries)
    if total > max_problems:
        raise LimitError(f"{where}: the scene expands to {count_text(total)} problems ({len(entries)} entries x "
                         f"{count_text(per_entry)} sweep points), more than {max_problems:,} (about "
                         f"{approx(total) * PROBLEM_BYTES / 2**30:.3g} GiB before solving); raise the limit with "
                         f"--max-problems")
    sizes = [_axis_size(v, k, where) for k, v in sweep.items()]
    check_expansion(total, sizes, where, max_memory)
    axes = {k: _values(v, k, where) for k, v in sweep.items()}
    blocks, names = [], {}
    for i, entry in enumerate(entries):
        base = {**defaults, **entry}
        cols = _entry(base, axes, to_rad, f"{where}: problem {i + 1}")
        code = names.setdefault(base.get("name", ""), len(names))
        cols["name_code"] = np.full(len(cols["N"]), code, np.int32)
        blocks.append(cols)
    names = list(names) or [""]
    problems = (Problems.of(**{k: np.concatenate([b[k] for b in blocks]) for k in COLUMNS},
                            name_code=np.concatenate([b["name_code"] for b in blocks]), names=names,
                            validate=False) if blocks else Problems.empty())
    raw_curves = doc.get("curve", [])
    if not isinstance(raw_curves, list):
        raise InputError(f"{where}: 'curve' must be an array of tables ([[curve]])")
    curves = [parse_curve(c, to_rad, f"{where}: curve {i + 1}") for i, c in enumerate(raw_curves)]
    raw_splines = doc.get("spline", [])
    if not isinstance(raw_splines, list) or not all(isinstance(e, dict) for e in raw_splines):
        raise InputError(f"{where}: 'spline' must be an array of tables ([[spline]])")
    splines = [parse_spline(d, to_rad, f"{where}: spline {i + 1}") for i, d in enumerate(raw_splines)]
    if not len(problems) and not curves and not splines:
        raise InputError(f"{where}: the scene holds no problem (add [[problem]] tables)")
    title = check_text(doc["title"], "title", where) if "title" in doc else Path(where).stem
    cands = _candidates(doc["candidates"], where, max_problems) if "candidates" in doc else dict(DEFAULT_CANDIDATES)
    render = parse_render(doc.get("render"), where)
    return Scene(where, str(title), problems, sha256, axes, doc, curves, candidates=cands, splines=splines,
                 render=render, units=parse_units(doc.get("units"), where))


def parse_spline(d: dict, to_rad, where: str) -> SplineSpec:
    """One [[spline]] table -> SplineSpec (angles in the scene's unit; TOML has no null, so the
    fixed tangents are start_tangent / end_tangent and a table {point index = angle})."""
    unknown = set(d) - SPLINE_KEYS
    if unknown:
        raise InputError(f"{where}: unknown key '{sorted(unknown)[0]}' (known: {', '.join(sorted(SPLINE_KEYS))})")
    for key in ("points", "alpha"):
        if key not in d:
            raise InputError(f"{where}: missing key '{key}'")
    pts = d["points"]
    if not isinstance(pts, list) or not all(isinstance(p, list) and len(p) == 2 for p in pts):
        raise InputError(f"{where}: 'points' must be a list of [x, y] pairs")
    pts = [[_number(c, "points", where) for c in p] for p in pts]
    fixed = d.get("fixed", {})
    if not isinstance(fixed, dict):
        raise InputError(f"{where}: 'fixed' must be a table {{point index = angle}}, like fixed = {{ 0 = 90 }}")
    fixed = {k: to_rad(_number(v, "fixed", where)) for k, v in fixed.items()}
    for key, idx in (("start_tangent", 0), ("end_tangent", len(pts) - 1)):
        if key in d:
            if any(str(k).strip() in (str(idx), str(idx - len(pts))) for k in fixed):
                raise InputError(f"{where}: '{key}' and 'fixed' both give the tangent at point {idx}")
            fixed[idx] = to_rad(_number(d[key], key, where))
    N = d.get("N")
    if isinstance(N, list):
        N = [_integer_N(v, where, lo=None) for v in N]
    elif N is not None:
        N = _integer_N(N, where, lo=None)
    return SplineSpec.make(pts, alpha=_number(d["alpha"], "alpha", where), N=N, N_total=d.get("N_total"),
                           closed=d.get("closed", False), fixed=fixed,
                           weight=_number(d.get("weight", DEFAULT_WEIGHT), "weight", where),
                           name=check_text(d.get("name", ""), "name", where), where=where, inflection=d.get("inflection", False),
                           ends=d.get("ends", "free"))
