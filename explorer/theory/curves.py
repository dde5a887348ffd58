"""Scene curves: smooth qAC/LAC (11)/(10) and discrete dqAC/dLAC (54)/(53) from their parameters.

    [[curve]]
    name = "clothoid"
    kind = "qac"            # "qac" (smooth; c = 0 is the LAC) or "dqac" (discrete; c = 0: dLAC)
    alpha = -1              # a number or a fraction string
    c = 0                   # (11) / C = 2 - a c kappa^2 in (54); default 0
    u0 = 0.5                # similarity curvature u at theta = 0; default -1
    q0 = 1                  # curvature radius at theta = 0; default 1
    theta = [0, 300]        # range of the tangent angle (scene angle unit); "domain" = its end
    kappa = 3               # dqac: the turning angle (scene angle unit)
    samples = 300           # qac: points (default 300)
    origin = [0, 0]         # where the curve starts

A dqac matches its qac on midpoint cells: segment n points at theta_lo + (n + 1/2) kappa with
q_0 = kappa q(theta_lo + kappa/2) and u_0 from the qAC there (p_1 = w(kappa), explorer.theory.dqac),
so that vertex n lies O(kappa^2) from the qAC at theta_lo + n kappa; floor((hi - lo)/kappa)
segments.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.errors import DLACError, InputError
from ..model.numbers import parse_number, quote
from .dqac import DQAC

CURVE_KEYS = {"name", "kind", "alpha", "c", "u0", "q0", "theta", "kappa", "samples", "origin"}
KINDS = ("qac", "dqac")


@dataclass(frozen=True)
class CurveSpec:
    name: str
    kind: str
    alpha: float
    c: float
    u0: float
    q0: float
    theta: tuple
    kappa: float | None
    samples: int
    origin: tuple[float, float]

    def qac(self):
        from .smooth import QAC
        return QAC(self.alpha, self.c, self.u0, self.q0)

    def theta_range(self) -> tuple[float, float]:
        lo_dom, hi_dom = self.qac().domain()
        lo = lo_dom if self.theta[0] == "domain" else self.theta[0]
        hi = hi_dom if self.theta[1] == "domain" else self.theta[1]
        tol = 1e-12 * max(1.0, abs(lo), abs(hi))
        if not (lo_dom - tol <= lo < hi <= hi_dom + tol):
            raise InputError(f"curve {quote(self.name)}: theta range [{lo:.6g}, {hi:.6g}] (radians) leaves the "
                             f"qAC's domain [{lo_dom:.6g}, {hi_dom:.6g}] where its curvature radius is defined")
        if not self.qac().representable(lo, hi):
            raise DLACError(f"curve {quote(self.name)}: the qAC (11) grows beyond the float64 range on "
                            f"[{lo:.6g}, {hi:.6g}] (radians)")
        return lo, hi

    def points(self) -> np.ndarray:
        """The curve's polyline (smooth: samples points; discrete: its vertices), world frame."""
        lo, hi = self.theta_range()
        if self.kind == "qac":
            from .smooth import curve_points
            pts = curve_points(self.qac().q, np.linspace(lo, hi, self.samples))
        else:
            pts = self.dqac(lo, hi).vertices(self.segments(lo, hi))
        return pts + np.asarray(self.origin)

    def dqac(self, lo=None, hi=None):
        if lo is None:
            lo, hi = self.theta_range()
        qac, mid = self.qac(), lo + 0.5 * self.kappa           # segment n: the cell around mid + n kappa
        return DQAC.matching(self.alpha, self.c, float(qac.u(mid)), self.kappa,
                             q0=self.kappa * float(qac.q(mid)), theta0=mid)

    def segments(self, lo, hi) -> int:
        count = int(math.floor((hi - lo) / self.kappa + 1e-9))
        return max(1, min(count, self.dqac(lo, hi).max_count()))

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "alpha": self.alpha, "c": self.c, "u0": self.u0,
                "q0": self.q0, "kappa": self.kappa, "points": self.points().tolist()}


def _num(d, key, where, default=None):
    if key not in d:
        if default is None:
            raise InputError(f"{where}: missing key '{key}'")
        return default
    return parse_number(d[key], key, where)


def parse_curve(d: dict, to_rad, where: str) -> CurveSpec:
    if not isinstance(d, dict):
        raise InputError(f"{where}: 'curve' must be an array of tables ([[curve]])")
    unknown = set(d) - CURVE_KEYS
    if unknown:
        raise InputError(f"{where}: unknown key '{sorted(unknown)[0]}' (known: {', '.join(sorted(CURVE_KEYS))})")
    kind = d.get("kind", "qac")
    if kind not in KINDS:
        raise InputError(f"{where}: 'kind' must be one of {', '.join(KINDS)}, got {quote(kind)}")
    th = d.get("theta")
    if not (isinstance(th, list) and len(th) == 2):
        raise InputError(f"{where}: 'theta' must be a pair [lo, hi] (numbers or \"domain\"), got {quote(th)}")
    theta = tuple(v if v == "domain" else to_rad(_num({"theta": v}, "theta", where)) for v in th)
    kappa = None
    if kind == "dqac":
        kappa = to_rad(_num(d, "kappa", where))
        if not kappa > 0:
            raise InputError(f"{where}: 'kappa' must be positive, got {quote(d['kappa'])}")
    elif "kappa" in d:
        raise InputError(f"{where}: 'kappa' is for kind = \"dqac\" only")
    samples = d.get("samples", 300)
    if not isinstance(samples, int) or isinstance(samples, bool) or not 2 <= samples <= 100000:
        raise InputError(f"{where}: 'samples' must be an integer in [2, 100000], got {quote(samples)}")
    origin = d.get("origin", [0.0, 0.0])
    if not (isinstance(origin, list) and len(origin) == 2):
        raise InputError(f"{where}: 'origin' must be a pair [x, y], got {quote(origin)}")
    origin = tuple(_num({"origin": v}, "origin", where) for v in origin)
    name = d.get("name", "")
    if not isinstance(name, str):
        raise InputError(f"{where}: 'name' must be a string")
    spec = CurveSpec(name or f"{kind} alpha={d.get('alpha')}", kind, _num(d, "alpha", where),
                     _num(d, "c", where, 0.0), _num(d, "u0", where, -1.0), _num(d, "q0", where, 1.0),
                     theta, kappa, samples, origin)
    if not spec.q0 > 0:
        raise InputError(f"{where}: 'q0' must be positive")
    if kind == "dqac" and spec.alpha == 1.0:
        raise InputError(f"{where}: a dqac needs alpha != 1 ((54) with a = 0 leaves u free)")
    try:
        spec.theta_range()
    except DLACError as e:
        raise type(e)(f"{where}: {e}") from None
    return spec
