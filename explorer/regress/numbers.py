"""The numbers behind a scene's picture, stored beside its golden image (<scene>.json) and
compared with a relative tolerance: per problem its shape and chosen member, per feasible or
flagged member its n (S), delta (78) or beta (C), energy (89) and status.  A change there is
named even when the picture moves by less than the pixel tolerance."""
from __future__ import annotations

import math

from .defaults import RTOL

FORMAT = 1
MAX_NAMED = 4           # differences named in a message (the count says how many more)
FLOATS = ("delta", "beta", "ratio", "energy")


def _f(v):
    return None if v is None else float(v)


def _drop_none(d: dict) -> dict:
    return {k: v for k, v in d.items() if v is not None}


def scene_numbers(scene_name: str, families, backend: str) -> dict:
    """A JSON-able record of the solved families of a scene."""
    out = []
    for i, fam in enumerate(families):
        pb = fam.problem
        out.append({
            "problem": i + 1, "name": pb.name or "", "shape": fam.shape, "alpha": float(pb.alpha), "N": int(pb.N),
            "theta0": float(pb.theta0), "theta1": float(pb.theta1), "choice": fam.choice,
            "members": [_drop_none({"n": s.n, "delta": _f(s.delta), "beta": _f(s.beta), "ratio": _f(s.ratio),
                                    "energy": _f(s.energy), "status": s.status}) for s in fam.solutions],
        })
    return {"format": FORMAT, "scene": scene_name, "backend": backend, "families": out}


def _close(a, b, rtol: float) -> bool:
    if a is None or b is None:
        return a is b
    if not (math.isfinite(a) and math.isfinite(b)):
        return a == b or (math.isnan(a) and math.isnan(b))
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


def _g(v) -> str:
    return "none" if v is None else f"{v:.10g}"


def _who(fam: dict) -> str:
    return f"problem {fam['problem']}" + (f" '{fam['name']}'" if fam.get("name") else "")


def _member(m: dict) -> str:
    return f"n = {m['n']}" if m.get("n") is not None else f"member {m['_i'] + 1}"


def compare_numbers(golden: dict, new: dict, rtol: float = RTOL) -> list[str]:
    """Every difference between two records, as short phrases (empty: the numbers agree)."""
    diffs: list[str] = []
    g, n = golden.get("families", []), new.get("families", [])
    if len(g) != len(n):
        diffs.append(f"{len(g)} problems -> {len(n)}")
    for fg, fn in zip(g, n):
        who = _who(fn)
        for key in ("name", "shape", "N"):
            if fg.get(key) != fn.get(key):
                diffs.append(f"{who}: {key} {fg.get(key)!r} -> {fn.get(key)!r}")
        for key in ("alpha", "theta0", "theta1"):
            if not _close(fg.get(key), fn.get(key), rtol):
                diffs.append(f"{who}: {key} {_g(fg.get(key))} -> {_g(fn.get(key))}")
        mg, mn = fg.get("members", []), fn.get("members", [])
        ok = lambda ms: sum(m.get("status") == "ok" for m in ms)  # noqa: E731
        if len(mg) != len(mn) or ok(mg) != ok(mn):
            diffs.append(f"{who}: {ok(mg)} feasible of {len(mg)} members -> {ok(mn)} of {len(mn)}")
        if fg.get("choice") != fn.get("choice"):
            pick = lambda f, ms: (_member({**ms[f["choice"]], "_i": f["choice"]})  # noqa: E731
                                  if f.get("choice") is not None and f["choice"] < len(ms) else "none")
            diffs.append(f"{who}: chosen member {pick(fg, mg)} -> {pick(fn, mn)}")
        for i, (a, b) in enumerate(zip(mg, mn)):
            a, b = {**a, "_i": i}, {**b, "_i": i}
            if a.get("n") != b.get("n"):
                diffs.append(f"{who}: member {i + 1}: n {a.get('n')} -> {b.get('n')}")
                continue
            if a.get("status") != b.get("status"):
                diffs.append(f"{who}, {_member(b)}: status {a.get('status')} -> {b.get('status')}")
            for key in FLOATS:
                x, y = a.get(key), b.get(key)
                if not _close(x, y, rtol):
                    rel = (f" (relative {abs(x - y) / max(abs(x), abs(y)):.1e})"
                           if x is not None and y is not None and math.isfinite(x) and math.isfinite(y) else "")
                    diffs.append(f"{who}, {_member(b)}: {key} {_g(x)} -> {_g(y)}{rel}")
    return diffs


def summarise(diffs: list[str], limit: int = MAX_NAMED) -> str:
    """The first `limit` differences and how many more."""
    text = "; ".join(diffs[:limit])
    return text + (f"; and {len(diffs) - limit} more" if len(diffs) > limit else "")
