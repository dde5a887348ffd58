"""Scenes: TOML files (stdlib tomllib) holding one or many G1 problems and sweep ranges.

    title = "Fig. 11"
    angles = "degrees"            # or "radians"; applies to theta0 and theta1
    [defaults]                    # merged into every problem
    alpha = "-2/3"                # a number or a fraction string
    N = 39
    start = [0.0, 0.0]
    end = [1.0, 0.0]
    theta0 = 60
    [[problem]]
    name = "theta1 = 15"
    theta1 = 15
    [[curve]]                     # optional: a qAC/dqAC from its parameters (explorer.curves)
    kind = "qac"
    alpha = -1
    theta = [0, 300]
    [sweep]                       # optional: cartesian product, applied to every problem
    theta1 = { start = 5, stop = 55, num = 11 }    # or a list of values
    alpha = [-1.0, -0.5]
    [candidates]                  # optional: the raw grid of `dlac sweep --candidates`
    delta = { start = 1e-3, stop = 1e3, num = 61 }   # spaced geometrically; or a list (> 0)
    n = "all"                     # every n in 1..N-1, or "lemma": those inside (85) only
    include_rejected = false      # true: solve/sweep also n outside (85), flagged (--all-n)

A [sweep] spans the cartesian product of its axes for every [[problem]] (or, without any,
for [defaults] alone): problems are numbered entry by entry, the last axis varying fastest.
Without [candidates] the raw grid is DEFAULT_CANDIDATES: 61 delta values spaced
geometrically from 1e-3 to 1e3, every n.  Every key is checked; an error
names the key and the file.
"""
from __future__ import annotations

import hashlib
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from .errors import DLACError
from .problem import G1Problem

TOP_KEYS = {"title", "description", "angles", "defaults", "problem", "sweep", "candidates", "render",
            "curve"}
PROBLEM_KEYS = {"name", "alpha", "N", "start", "end", "theta0", "theta1"}
SWEEP_KEYS = {"alpha", "N", "theta0", "theta1"}
CANDIDATE_KEYS = {"delta", "n", "include_rejected"}
DEFAULT_CANDIDATES = {"delta": list(np.geomspace(1e-3, 1e3, 61)), "n": "all", "include_rejected": False}


@dataclass
class Scene:
    path: str
    title: str
    problems: list[G1Problem]
    sha256: str
    sweep_axes: dict[str, list] = field(default_factory=dict)
    raw: dict = field(default_factory=dict)
    curves: list = field(default_factory=list)          # [[curve]]: explorer.curves.CurveSpec
    candidates: dict = field(default_factory=lambda: dict(DEFAULT_CANDIDATES))


def _number(v, key, where):
    if isinstance(v, bool):
        raise DLACError(f"{where}: '{key}' must be a number, got {v!r}")
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        try:
            return float(Fraction(v.strip()))
        except (ValueError, ZeroDivisionError):
            pass
    raise DLACError(f"{where}: '{key}' must be a number or a fraction like \"-2/3\", got {v!r}")


def _point(v, key, where):
    if not (isinstance(v, list) and len(v) == 2):
        raise DLACError(f"{where}: '{key}' must be a pair [x, y], got {v!r}")
    return tuple(_number(c, key, where) for c in v)


def _values(v, key, where):
    if isinstance(v, list):
        if not v:
            raise DLACError(f"{where}: sweep '{key}' is an empty list")
        return [v_ for v_ in v]
    if isinstance(v, dict):
        extra = set(v) - {"start", "stop", "num"}
        if extra or not {"start", "stop", "num"} <= set(v):
            raise DLACError(f"{where}: sweep '{key}' needs {{start, stop, num}}, got keys {sorted(v)}")
        num = v["num"]
        if not isinstance(num, int) or isinstance(num, bool) or num < 1:
            raise DLACError(f"{where}: sweep '{key}.num' must be a positive integer, got {num!r}")
        return list(np.linspace(_number(v["start"], key, where), _number(v["stop"], key, where), num))
    raise DLACError(f"{where}: sweep '{key}' must be a list or {{start, stop, num}}, got {v!r}")


def _candidates(v, where) -> dict:
    if not isinstance(v, dict):
        raise DLACError(f"{where}: 'candidates' must be a table")
    bad = set(v) - CANDIDATE_KEYS
    if bad:
        raise DLACError(f"{where}: unknown candidates key '{sorted(bad)[0]}' (known: {', '.join(sorted(CANDIDATE_KEYS))})")
    out = dict(DEFAULT_CANDIDATES)
    if "delta" in v:
        d = v["delta"]
        if isinstance(d, dict):
            _values(d, "delta", where)                       # checks the keys and num
            lo, hi = _number(d["start"], "delta", where), _number(d["stop"], "delta", where)
            if not (lo > 0 and hi > 0):
                raise DLACError(f"{where}: candidates 'delta' start and stop must be > 0")
            vals = list(np.geomspace(lo, hi, d["num"]))
        elif isinstance(d, list) and d:
            vals = [_number(x, "delta", where) for x in d]
        else:
            raise DLACError(f"{where}: candidates 'delta' must be a non-empty list or {{start, stop, num}}")
        if not all(math.isfinite(x) and x > 0 for x in vals):
            raise DLACError(f"{where}: candidates 'delta' values must be finite and > 0")
        out["delta"] = vals
    if "n" in v:
        if v["n"] not in ("all", "lemma"):
            raise DLACError(f"{where}: candidates 'n' must be \"all\" or \"lemma\", got {v['n']!r}")
        out["n"] = v["n"]
    if "include_rejected" in v:
        if not isinstance(v["include_rejected"], bool):
            raise DLACError(f"{where}: [candidates] include_rejected must be true or false")
        out["include_rejected"] = v["include_rejected"]
    return out


def _problem(d: dict, to_rad, where: str) -> G1Problem:
    unknown = set(d) - PROBLEM_KEYS
    if unknown:
        raise DLACError(f"{where}: unknown key '{sorted(unknown)[0]}' (known: {', '.join(sorted(PROBLEM_KEYS))})")
    for key in ("alpha", "N", "theta0", "theta1"):
        if key not in d:
            raise DLACError(f"{where}: missing key '{key}'")
    N = d["N"]
    if isinstance(N, float) and N.is_integer():
        N = int(N)
    if not isinstance(N, int) or isinstance(N, bool):
        raise DLACError(f"{where}: 'N' must be an integer, got {N!r}")
    x0, y0 = _point(d.get("start", [0.0, 0.0]), "start", where)
    x1, y1 = _point(d.get("end", [1.0, 0.0]), "end", where)
    name = d.get("name", "")
    if not isinstance(name, str):
        raise DLACError(f"{where}: 'name' must be a string")
    try:
        return G1Problem(x0, y0, to_rad(_number(d["theta0"], "theta0", where)), x1, y1,
                         to_rad(_number(d["theta1"], "theta1", where)),
                         _number(d["alpha"], "alpha", where), N, name)
    except DLACError as e:
        raise DLACError(f"{where}: {e}") from None


def load_scene(path) -> Scene:
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise DLACError(f"cannot read scene {path}: {e.strerror or e}") from None
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise DLACError(f"{path}: not valid TOML: {e}") from None
    return parse_scene(doc, str(path), hashlib.sha256(data).hexdigest())


def parse_scene(doc: dict, where: str = "<scene>", sha256: str = "") -> Scene:
    unknown = set(doc) - TOP_KEYS
    if unknown:
        raise DLACError(f"{where}: unknown key '{sorted(unknown)[0]}' (known: {', '.join(sorted(TOP_KEYS))})")
    angles = doc.get("angles", "degrees")
    if angles not in ("degrees", "radians"):
        raise DLACError(f"{where}: 'angles' must be \"degrees\" or \"radians\", got {angles!r}")
    to_rad = math.radians if angles == "degrees" else (lambda x: x)
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise DLACError(f"{where}: 'defaults' must be a table")
    entries = doc.get("problem", [{}] if "sweep" in doc or defaults else [])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise DLACError(f"{where}: 'problem' must be an array of tables ([[problem]])")
    sweep = doc.get("sweep", {})
    if not isinstance(sweep, dict):
        raise DLACError(f"{where}: 'sweep' must be a table")
    bad = set(sweep) - SWEEP_KEYS
    if bad:
        raise DLACError(f"{where}: unknown sweep key '{sorted(bad)[0]}' (known: {', '.join(sorted(SWEEP_KEYS))})")
    axes = {k: _values(v, k, where) for k, v in sweep.items()}
    problems = []
    for i, entry in enumerate(entries):
        base = {**defaults, **entry}
        for combo in itertools.product(*axes.values()) if axes else [()]:
            d = dict(base)
            d.update(zip(axes.keys(), combo))
            problems.append(_problem(d, to_rad, f"{where}: problem {i + 1}"))
    from .curves import parse_curve
    raw_curves = doc.get("curve", [])
    if not isinstance(raw_curves, list):
        raise DLACError(f"{where}: 'curve' must be an array of tables ([[curve]])")
    curves = [parse_curve(c, to_rad, f"{where}: curve {i + 1}") for i, c in enumerate(raw_curves)]
    if not problems and not curves:
        raise DLACError(f"{where}: the scene holds no problem (add [[problem]] tables)")
    title = doc.get("title", Path(where).stem)
    cands = _candidates(doc["candidates"], where) if "candidates" in doc else dict(DEFAULT_CANDIDATES)
    return Scene(where, str(title), problems, sha256, axes, doc, curves, cands)
