"""G1 Hermite problems and the similarity transform to the paper's frame (Sec. 7).

World frame: start (x0, y0), end (x1, y1), tangent directions theta0 at the start and theta1
at the end (radians, counter-clockwise from +x).  Paper frame: gamma_0 = (0, 0),
gamma_{N+1} = (l, 0) with l = |end - start| (rotation and translation only, no scaling),
mirrored across the chord when needed so that
  C-shaped: theta0 > 0 and the curve turns clockwise by kappa at every vertex (71)(72);
  S-shaped: theta0 > 0 and theta1 > 0, turning -kappa then +kappa (Sec. 7.2).

One problem is a G1Problem with its Frame; many are columns (explorer.model.problems.Problems)
with their Frames, computed by the same vectorised code (frames_of).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError, LimitError
from .forms import COLLAPSE_ULPS, p_of
from .numbers import quote

TWO_PI = 2 * math.pi
MAX_N = 2**31 - 1           # N is a 32-bit integer in the sweep tables (explorer.pipeline.sweep)
VALUE_KEYS = ("x0", "y0", "theta0", "x1", "y1", "theta1", "alpha")
STRAIGHT = ("both tangents lie along the chord: the curve is the straight segment, "
            "no dLAC of nonzero turning angle exists")


def alpha_digits(alpha: float, sig: int = 6) -> int:
    """Significant digits that show alpha with `sig` of them, more near 1, where alpha - 1 keeps
    about sig - 1 of its own (1.000000001 is not shown as 1)."""
    a = abs(float(alpha) - 1.0)
    extra = 0 if a == 0.0 or a >= 0.1 or not math.isfinite(a) else math.ceil(-math.log10(a)) - 1
    return min(17, sig + extra)


def alpha_text(alpha: float, sig: int = 6) -> str:
    """alpha for messages and tables: %g with alpha_digits(alpha, sig) digits."""
    return f"{alpha:.{alpha_digits(alpha, sig)}g}"


def wrap_angles(x) -> np.ndarray:
    """Angles in (-pi, pi]: x minus a multiple of 2 pi, exactly (fmod is exact, and so is the
    one subtraction of 2 pi from a remainder in [pi, 2 pi]); the IEEE remainder, -pi made pi."""
    r = np.fmod(np.asarray(x, np.float64), TWO_PI)
    r = np.where(r > np.pi, r - TWO_PI, r)
    return np.where(r <= -np.pi, r + TWO_PI, r)


def integral_N(N):
    """N as an int when it is an integer value (39 or 39.0), else None."""
    if isinstance(N, bool):
        return None
    if isinstance(N, (int, np.integer)):
        return int(N)
    if isinstance(N, (float, np.floating)) and math.isfinite(N) and float(N).is_integer():
        return int(N)
    return None


def first_invalid(x0, y0, theta0, x1, y1, theta1, alpha, N) -> tuple[int, str] | None:
    """(index, reason) of the first invalid problem of these columns, None if all are valid:
    every value finite, N >= 2, start != end.  The one check of G1Problem and Problems."""
    cols = dict(zip(VALUE_KEYS, (x0, y0, theta0, x1, y1, theta1, alpha)))
    bad = {}
    for key, v in cols.items():
        idx = np.flatnonzero(~np.isfinite(v))
        if len(idx):
            bad[int(idx[0])] = f"{key} must be a finite number, got {float(v[idx[0]])!r}"
    idx = np.flatnonzero((np.asarray(N) < 2) | (np.asarray(N) > MAX_N))
    if len(idx):
        bad.setdefault(int(idx[0]), f"N must be an integer >= 2 (N + 2 vertices), got {int(N[idx[0]])}"
                       if N[idx[0]] < 2 else f"N must be at most {MAX_N} (a 32-bit integer), got {int(N[idx[0]])}")
    with np.errstate(invalid="ignore", over="ignore"):
        chord = np.hypot(x1 - x0, y1 - y0)
    idx = np.flatnonzero(chord == 0.0)
    if len(idx):
        bad.setdefault(int(idx[0]), "start and end coincide: a G1 problem needs two distinct points")
    idx = np.flatnonzero(chord == np.inf)
    if len(idx):
        bad.setdefault(int(idx[0]), "the chord from start to end is longer than float64 can hold")
    if not bad:
        return None
    i = min(bad)
    return i, bad[i]


@dataclass(frozen=True)
class G1Problem:
    """One G1 Hermite problem in the world frame.

    x0, y0: start point; x1, y1: end point; theta0, theta1: tangent directions at the start and
    the end (radians, counter-clockwise from +x; argument order as pyclothoids'
    Clothoid.G1Hermite); alpha: the slope of the log-aesthetic curve (a = alpha - 1);
    N: the curve has N + 2 vertices and N + 1 segments q_0 .. q_N; name: a label."""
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
        for key in VALUE_KEYS:
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise InputError(f"{key} must be a finite number, got {quote(v)}")
            if isinstance(v, int) and not -2**1023 < v < 2**1024:
                raise InputError(f"{key} = {quote(v)} is beyond the float64 range (about +-1.8e308)")
        N = integral_N(self.N)
        if N is None:
            raise InputError(f"N must be an integer >= 2 (N + 2 vertices), got {quote(self.N)}")
        if N > MAX_N:
            raise LimitError(f"N must be at most {MAX_N} (a 32-bit integer), got {quote(N)}")
        object.__setattr__(self, "N", N)
        if not isinstance(self.name, str):
            raise InputError(f"name must be a string, got {quote(self.name)}")
        cols = [np.array([float(getattr(self, k))]) for k in VALUE_KEYS]
        bad = first_invalid(*cols, np.array([N]))
        if bad:
            raise InputError(bad[1])

    @property
    def a(self) -> float:
        """a = alpha - 1, the exponent of (74) (the C kernels take it)."""
        return float(self.alpha) - 1.0

    @property
    def p(self) -> float:
        """p = 1/a, the exponent of (78) (the S kernels take it; explorer.model.forms.p_of)."""
        return p_of(self.a)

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
        col = lambda v: np.array([float(v)])  # noqa: E731
        frs = frames_of(col(pb.x0), col(pb.y0), col(pb.theta0), col(pb.x1), col(pb.y1), col(pb.theta1))
        if frs.straight[0]:
            raise InputError(STRAIGHT)
        return frs.frame(0)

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


@dataclass(frozen=True, eq=False)
class Frames:
    """The Frame of every problem of a batch, as columns; `straight`: both tangents along the
    chord (no frame: the straight segment)."""
    ox: np.ndarray
    oy: np.ndarray
    chord_angle: np.ndarray
    ell: np.ndarray
    mirror: np.ndarray          # bool
    is_s: np.ndarray            # bool: S-shaped data (normalised tangents of one sign)
    theta0: np.ndarray          # normalised, after mirroring
    theta1: np.ndarray
    straight: np.ndarray        # bool

    def __len__(self) -> int:
        return len(self.ell)

    @property
    def sign(self) -> np.ndarray:
        return np.where(self.mirror, -1.0, 1.0)

    def to_world(self, idx: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Frame.to_world of problem idx[r] on pts[r] (R, K, 2), every row at once."""
        pts = np.asarray(pts, float) * self.ell[idx][:, None, None]
        pts[..., 1] *= np.where(self.mirror[idx], -1.0, 1.0)[:, None]
        c, s = np.cos(self.chord_angle[idx])[:, None], np.sin(self.chord_angle[idx])[:, None]
        x = c * pts[..., 0] - s * pts[..., 1] + self.ox[idx][:, None]
        y = s * pts[..., 0] + c * pts[..., 1] + self.oy[idx][:, None]
        return np.stack([x, y], axis=-1)

    def frame(self, i: int) -> Frame:
        return Frame((float(self.ox[i]), float(self.oy[i])), float(self.chord_angle[i]), float(self.ell[i]),
                     bool(self.mirror[i]), "S" if self.is_s[i] else "C", float(self.theta0[i]),
                     float(self.theta1[i]))

    def take(self, idx) -> "Frames":
        return Frames(**{k: getattr(self, k)[idx] for k in self.__dataclass_fields__})


def frames_of(x0, y0, theta0, x1, y1, theta1) -> Frames:
    """The paper frame of every problem (vectorised): chord angle and length, the tangents
    normalised into (-pi, pi] relative to the chord, the shape class, the mirror."""
    x0, y0, theta0, x1, y1, theta1 = (np.asarray(v, np.float64) for v in (x0, y0, theta0, x1, y1, theta1))
    dx, dy = x1 - x0, y1 - y0
    c = np.arctan2(dy, dx)
    with np.errstate(over="ignore"):
        ell = np.hypot(dx, dy)
    t0, t1 = wrap_angles(theta0 - c), wrap_angles(theta1 - c)
    straight = (t0 == 0.0) & (t1 == 0.0)
    is_s = t0 * t1 > 0
    mirror = np.where(is_s, t0 < 0, (t0 < 0) | ((t0 == 0.0) & (t1 > 0)))
    t0 = np.where(mirror, wrap_angles(-t0), t0)
    t1 = np.where(mirror, wrap_angles(-t1), t1)
    return Frames(x0, y0, c, ell, mirror, is_s, t0, t1, straight)



def representable(q: np.ndarray, vertices: np.ndarray) -> bool:
    """Whether a member survives float64 in the world frame: every segment length finite and
    > 0 and no two consecutive vertices equal.  (The rows of solve_batch flag members whose
    segments come within COLLAPSE_ULPS of their vertices' rounding first, explorer.pipeline.
    solve.collapsed_rows: this check only guards what a rounding differs in.)"""
    if not (np.all(np.isfinite(q)) and np.all(q > 0) and np.all(np.isfinite(vertices))):
        return False
    d = np.diff(vertices, axis=0)
    return bool(np.all((d[:, 0] != 0) | (d[:, 1] != 0)))


def collapsing(vertices: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per row of vertices (R, K, 2; valid (R, K - 1) marks real segments): a segment within
    COLLAPSE_ULPS of the rounding of its end vertices' coordinates (or a non-finite vertex)."""
    with np.errstate(invalid="ignore", over="ignore"):
        d = np.abs(np.diff(vertices, axis=1)).max(axis=2)
        scale = np.maximum(np.abs(vertices[:, 1:]).max(axis=2), np.abs(vertices[:, :-1]).max(axis=2))
        bad = ~(d > COLLAPSE_ULPS * np.finfo(float).eps * scale)
    return np.any(valid & bad, axis=1)

