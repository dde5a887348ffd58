"""What a dLAC spline is asked to be: points, slope, vertex counts, fixed tangents, joint weight.

A spline through points P_0 .. P_K (open: K spans P_i -> P_(i+1); closed: K + 1 spans, the last
P_K -> P_0).  Span i is the G1 problem (P_i, phi_i) -> (P_(i+1), phi_(i+1)) with N_i (N_i + 2
vertices, N_i + 1 segments).  Points and spans are numbered from 0.  The tangent angles phi_i
(radians, counter-clockwise from +x) are the unknowns; `fixed` holds those the user gives.

N is given per span (one integer for all, or one per span), or as N_total, distributed over the
spans in proportion to their chord lengths (largest remainders, each at least N_MIN).

Only data and its checks live here (scenes parse into a SplineSpec without importing the
solver, explorer.spline).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import InputError, LimitError
from .numbers import quote
from .problem import MAX_N

N_MIN = 2
ENDS = ("free", "clamped", "natural")    # end conditions, as of cubic splines (docs/spline.md, (142)-(143))
DEFAULT_WEIGHT = 1e4          # w: the joint term dominates (curvature nearly continuous at the joints)


@dataclass(frozen=True, eq=False)
class SplineSpec:
    points: np.ndarray                  # (P, 2) float64
    alpha: float
    N: np.ndarray                       # int64, one per span (distributed from N_total if given so)
    closed: bool = False
    fixed: dict = field(default_factory=dict)     # point index -> tangent angle (radians)
    weight: float = DEFAULT_WEIGHT      # w: the joint term's weight
    name: str = ""
    N_total: int | None = None          # as given (None: N per span was given)
    inflection: bool = False            # also weigh the S members' curvature jump at the inflection edge
    ends: tuple = ("free", "free")      # (start, end) condition: free | clamped (given tangent) | natural (zero curvature)

    @property
    def point_count(self) -> int:
        return len(self.points)

    @property
    def span_count(self) -> int:
        return len(self.points) if self.closed else len(self.points) - 1

    def span_points(self) -> tuple[np.ndarray, np.ndarray]:
        """Index of each span's start and end point."""
        i0 = np.arange(self.span_count)
        return i0, (i0 + 1) % len(self.points)

    def chords(self) -> np.ndarray:
        i0, i1 = self.span_points()
        d = self.points[i1] - self.points[i0]
        return np.hypot(d[:, 0], d[:, 1])

    def label(self) -> str:
        return self.name or "spline"

    def with_ends(self, ends, where: str = "") -> "SplineSpec":
        """The same spline with other end conditions (checked as make checks them)."""
        pre = f"{where}: " if where else ""
        pair = end_conditions(ends, pre)
        _check_ends(pair, self.closed, self.fixed, self.point_count, self.alpha, pre)
        return replace(self, ends=pair)

    @classmethod
    def make(cls, points, *, alpha, N=None, N_total=None, closed: bool = False, fixed=None,
             weight: float = DEFAULT_WEIGHT, name: str = "", where: str = "",
             inflection: bool = False, ends="free") -> "SplineSpec":
        """A checked SplineSpec; DLACError naming `where` (and the span or point) otherwise."""
        pre = f"{where}: " if where else ""
        if not isinstance(name, str):
            raise InputError(f"{pre}spline 'name' must be a string, got {quote(name)}")
        if not isinstance(closed, (bool, np.bool_)):
            raise InputError(f"{pre}spline 'closed' must be true or false, got {quote(closed)}")
        closed = bool(closed)
        try:
            pts = np.array(points, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(f"{pre}spline 'points' must be a list of [x, y] pairs") from None
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InputError(f"{pre}spline 'points' must be a list of [x, y] pairs, got shape {pts.shape}")
        need = 3 if closed else 2
        if len(pts) < need:
            raise InputError(f"{pre}a{' closed' if closed else 'n open'} spline needs at least {need} points, "
                             f"got {len(pts)}")
        bad = np.flatnonzero(~np.all(np.isfinite(pts), axis=1))
        if len(bad):
            raise InputError(f"{pre}point {bad[0]} is not finite: {pts[bad[0]].tolist()}")
        K = len(pts) if closed else len(pts) - 1
        i0 = np.arange(K)
        i1 = (i0 + 1) % len(pts)
        with np.errstate(over="ignore"):
            ell = np.hypot(*(pts[i1] - pts[i0]).T)
        same = np.flatnonzero(ell == 0.0)
        if len(same):
            s = int(same[0])
            hint = (" (a closed spline lists each point once: do not repeat the first point at the end)"
                    if closed and s == K - 1 else "")
            raise InputError(f"{pre}span {s} (point {s} -> point {int(i1[s])}): the points coincide{hint}")
        if not np.all(np.isfinite(ell)):
            raise InputError(f"{pre}the points are too far apart for float64")
        alpha = _number(alpha, "spline 'alpha'", pre, finite=True)
        if alpha == 1.0:
            raise InputError(f"{pre}alpha = 1 (the discrete log spiral) is not available for splines: its spans "
                             f"are solved one by one on the host; use an alpha near 1")
        with np.errstate(over="ignore"):
            length = float(np.sum(ell))
        if not math.isfinite(length):                           # a chord, or all of them, beyond float64
            raise InputError(f"{pre}the spline's chords are longer than float64 can hold")
        Ns = _span_N(N, N_total, ell, pre)
        weight = _number(weight, "spline 'weight'", pre)
        if not (math.isfinite(weight) and weight >= 0):
            raise InputError(f"{pre}spline 'weight' must be finite and >= 0, got {quote(weight)}")
        fix = {}
        for k, v in dict(fixed or {}).items():
            idx = _index(k, len(pts), pre)
            ang = _number(v, f"fixed tangent at point {idx}", pre, finite=True)
            if idx in fix:
                raise InputError(f"{pre}the tangent at point {idx} is fixed twice")
            fix[idx] = ang
        if not fix and K == 1:
            raise InputError(f"{pre}a spline through 2 points needs a fixed tangent (start or end): without one "
                             f"the fairest curve is the straight segment, not a dLAC")
        if not isinstance(inflection, (bool, np.bool_)):
            raise InputError(f"{pre}spline 'inflection' must be true or false, got {quote(inflection)}")
        pair = end_conditions(ends, pre)
        _check_ends(pair, closed, fix, len(pts), alpha, pre)
        return cls(pts, alpha, Ns, closed, fix, weight, name, None if N_total is None else int(N_total),
                   bool(inflection), pair)


def end_conditions(value, pre: str = "") -> tuple:
    """"free" | "clamped" | "natural", or a pair [start, end] of them -> (start, end)."""
    pair = (value, value) if isinstance(value, str) else tuple(value) if isinstance(value, (list, tuple)) else None
    if pair is None or len(pair) != 2 or not all(isinstance(v, str) and v in ENDS for v in pair):
        raise InputError(f"{pre}spline 'ends' must be one of {', '.join(ENDS)} or a pair [start, end] of them, "
                         f"got {quote(value)}")
    return pair


def _check_ends(ends: tuple, closed: bool, fixed: dict, count: int, alpha: float, pre: str) -> None:
    """Closed splines have no ends; a clamped end needs its tangent, a natural one leaves it free
    and needs alpha < 0 (an LAC reaches zero curvature at a finite point only for alpha < 0)."""
    if closed:
        if ends != ("free", "free"):
            raise InputError(f"{pre}a closed spline has no ends: 'ends' must be free, got {ends[0]}, {ends[1]}")
        return
    for which, idx, cond in (("start", 0, ends[0]), ("end", count - 1, ends[1])):
        if cond == "clamped" and idx not in fixed:
            raise InputError(f"{pre}a clamped {which} needs its tangent ({which}_tangent)")
        if cond == "natural" and idx in fixed:
            raise InputError(f"{pre}a natural {which} has a free tangent: drop {which}_tangent")
        if cond == "natural" and not alpha < 0:
            raise InputError(f"{pre}a natural {which} (zero curvature) needs alpha < 0: an LAC with alpha >= 0 "
                             f"has no point of zero curvature, got alpha = {alpha:g}")


def _index(k, count: int, pre: str) -> int:
    """A point index (int, or a string of one as TOML table keys are; negative from the end)."""
    v = k
    if isinstance(v, str):
        try:
            v = int(v.strip())
        except ValueError:
            raise InputError(f"{pre}fixed tangent key {quote(k)} must be a point index") from None
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise InputError(f"{pre}fixed tangent key {quote(k)} must be a point index")
    v = int(v)
    if not -count <= v < count:
        raise InputError(f"{pre}fixed tangent at point {v}: the spline has points 0..{count - 1}")
    return v % count


def _number(v, what: str, pre: str, finite: bool = False) -> float:
    """float(v), else InputError `what must be a number` (with finite: `must be finite` too)."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{pre}{what} must be a number, got {quote(v)}") from None
    if finite and not math.isfinite(x):
        raise InputError(f"{pre}{what} must be finite, got {quote(v)}")
    return x


def _integer(v, key: str, pre: str) -> int:
    if isinstance(v, (float, np.floating)) and float(v).is_integer():
        v = int(v)
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise InputError(f"{pre}spline '{key}' must be an integer, got {quote(v)}")
    if key == "N" and not -MAX_N <= v <= MAX_N:
        raise LimitError(f"{pre}spline 'N' must be at most {MAX_N} (a 32-bit integer), got {quote(int(v))}")
    return int(v)


def _span_N(N, N_total, ell: np.ndarray, pre: str) -> np.ndarray:
    K = len(ell)
    if (N is None) == (N_total is None):
        raise InputError(f"{pre}a spline needs exactly one of 'N' (per span) and 'N_total'")
    if N is not None:
        vals = list(N) if isinstance(N, (list, tuple, np.ndarray)) else [N] * K
        if len(vals) != K:
            raise InputError(f"{pre}spline 'N' lists {len(vals)} values for {K} spans")
        Ns = np.array([_integer(v, "N", pre) for v in vals], np.int64)
        bad = np.flatnonzero(Ns < N_MIN)
        if len(bad):
            raise InputError(f"{pre}span {bad[0]}: N must be an integer >= {N_MIN} (N + 2 vertices), "
                             f"got {Ns[bad[0]]}")
        return Ns
    total = _integer(N_total, "N_total", pre)
    if total > MAX_N * K:                                   # each span's N is a 32-bit integer
        raise LimitError(f"{pre}spline 'N_total' = {quote(total)} is more than {MAX_N} per span ({K} spans)")
    if total < N_MIN * K:
        raise InputError(f"{pre}spline 'N_total' = {total} is less than {N_MIN} per span ({K} spans)")
    return distribute(total, ell)


def distribute(total: int, ell: np.ndarray) -> np.ndarray:
    """N_total over the spans in proportion to the chords (largest remainders), each >= N_MIN."""
    K = len(ell)
    Ns = np.full(K, N_MIN, np.int64)
    rest = total - N_MIN * K
    share = rest * (ell / np.sum(ell))                        # shares first: rest * ell may overflow
    base = np.floor(share).astype(np.int64)
    left = rest - int(np.sum(base))
    order = np.lexsort((np.arange(K), -(share - base)))       # largest remainder first, ties by span
    base[order[:left]] += 1
    return Ns + base
