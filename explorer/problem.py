"""G1 Hermite problems and the similarity transform to the paper's frame (Sec. 7).

World frame: start (x0, y0), end (x1, y1), tangent directions theta0 at the start and theta1
at the end (radians, counter-clockwise from +x).  Paper frame: gamma_0 = (0, 0),
gamma_{N+1} = (l, 0) with l = |end - start| (rotation and translation only, no scaling),
mirrored across the chord when needed so that
  C-shaped: theta0 > 0 and the curve turns clockwise by kappa at every vertex (71)(72);
  S-shaped: theta0 > 0 and theta1 > 0, turning -kappa then +kappa (Sec. 7.2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import DLACError


def alpha_digits(alpha: float, sig: int = 6) -> int:
    """Significant digits that show alpha with `sig` of them, more near 1, where alpha - 1 keeps
    about sig - 1 of its own (1.000000001 is not shown as 1)."""
    a = abs(float(alpha) - 1.0)
    extra = 0 if a == 0.0 or a >= 0.1 or not math.isfinite(a) else math.ceil(-math.log10(a)) - 1
    return min(17, sig + extra)


def alpha_text(alpha: float, sig: int = 6) -> str:
    """alpha for messages and tables: %g with alpha_digits(alpha, sig) digits."""
    return f"{alpha:.{alpha_digits(alpha, sig)}g}"


def wrap_angle(x: float) -> float:
    """The angle in (-pi, pi]."""
    y = math.remainder(x, 2 * math.pi)
    return math.pi if y == -math.pi else y


@dataclass(frozen=True)
class G1Problem:
    x0: float
    y0: float
    theta0: float
    x1: float
    y1: float
    theta1: float
    alpha: float
    N: int
    name: str = ""

    def __post_init__(self):
        for key in ("x0", "y0", "theta0", "x1", "y1", "theta1", "alpha"):
            v = getattr(self, key)
            if not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(float(v)):
                raise DLACError(f"{key} must be a finite number, got {v!r}")
        if isinstance(self.N, bool) or not isinstance(self.N, (int, np.integer)) or self.N < 2:
            raise DLACError(f"N must be an integer >= 2 (N + 2 vertices), got {self.N!r}")
        if math.hypot(self.x1 - self.x0, self.y1 - self.y0) == 0.0:
            raise DLACError("start and end coincide: a G1 problem needs two distinct points")

    @property
    def a(self) -> float:
        return float(self.alpha) - 1.0

    def frame(self) -> "Frame":
        return Frame.of(self)


@dataclass(frozen=True)
class Frame:
    """The similarity (here: rigid, plus an optional mirror) map between paper and world frame."""
    origin: tuple[float, float]
    chord_angle: float
    ell: float
    mirror: bool
    shape: str          # "C" or "S"
    theta0: float       # normalised tangent angles, after mirroring
    theta1: float

    @classmethod
    def of(cls, pb: G1Problem) -> "Frame":
        dx, dy = pb.x1 - pb.x0, pb.y1 - pb.y0
        c = math.atan2(dy, dx)
        ell = math.hypot(dx, dy)
        t0, t1 = wrap_angle(pb.theta0 - c), wrap_angle(pb.theta1 - c)
        if t0 == 0.0 and t1 == 0.0:
            raise DLACError("both tangents lie along the chord: the curve is the straight segment, "
                            "no dLAC of nonzero turning angle exists")
        if t0 * t1 > 0:
            shape, mirror = "S", t0 < 0
        else:
            shape, mirror = "C", (t0 < 0) or (t0 == 0.0 and t1 > 0)
        if mirror:
            t0, t1 = wrap_angle(-t0), wrap_angle(-t1)
        return cls((pb.x0, pb.y0), c, ell, mirror, shape, t0, t1)

    @property
    def sign(self) -> float:
        """+1, or -1 where the frame mirrors (signed turning and curvature flip)."""
        return -1.0 if self.mirror else 1.0

    def to_world(self, pts: np.ndarray) -> np.ndarray:
        """Points of the unit-chord paper frame (gamma_{N+1} = (1, 0)) to the world frame."""
        pts = np.asarray(pts, float) * self.ell
        if self.mirror:
            pts[..., 1] *= -1.0
        c, s = math.cos(self.chord_angle), math.sin(self.chord_angle)
        x = c * pts[..., 0] - s * pts[..., 1] + self.origin[0]
        y = s * pts[..., 0] + c * pts[..., 1] + self.origin[1]
        return np.stack([x, y], axis=-1)


def polyline(q: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Vertices gamma_0 = 0, gamma_{k+1} = gamma_k + q_k (cos phi_k, sin phi_k) (73)."""
    steps = np.stack([q * np.cos(phi), q * np.sin(phi)], axis=-1)
    return np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)], axis=0)
