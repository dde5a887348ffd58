"""Curves as objects, in the spirit of pyclothoids' Clothoid: a length, and at any arc length s
the point, the tangent (unit vector and angle) and the signed curvature; samples; the drawing as
SVG or DXF.  World frame, radians, curvature > 0 where the curve turns counter-clockwise.

    fam = explorer.solve(0, 0, math.radians(60), 1, 0, math.radians(30), alpha=-2/3, N=39)
    c = fam.chosen.curve()                  # a DLACCurve (any member: fam.solutions[i].curve())
    c.length, c.point(0.5 * c.length), c.tangent([0.0, c.length]), c.curvature(0.3)
    c.sample(101).points                    # 101 points equally spaced in arc length
    c.vertices                              # the N + 2 vertices gamma_0 .. gamma_{N+1}
    c.to_svg("curve.svg"); c.to_dxf("curve.dxf")

`Curve` is the interface; `DLACCurve` is a discrete curve (a dLAC, or any polyline), and the
smooth LAC of the same G1 problem (explorer.theory.lacg1.SmoothLAC, from explorer.solve_lac)
implements the same interface, evaluated exactly (quadrature to ~1e-15).

Every method taking s accepts a number (and returns a number, or a (2,) array) or an array of
arc lengths (and returns an array of that shape, with a last axis of 2 for points/tangents).
s must lie in [0, length] (a relative 1e-12 beyond the ends is clamped); otherwise DLACError.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from kernels.extras import require

from .atomic import write_bytes_atomic
from .errors import InputError

SVG_SAMPLES = 1001          # points of a smooth curve in to_svg / to_dxf


class Samples(NamedTuple):
    """k samples of a curve equally spaced in arc length, both ends included."""
    s: np.ndarray             # (k,) arc lengths 0 .. length
    points: np.ndarray        # (k, 2) world frame
    curvature: np.ndarray     # (k,) signed curvature


class Curve:
    """A plane curve parametrised by arc length s in [0, length] (world frame).

    Subclasses give `length`, `point(s)`, `angle(s)` and `curvature(s)`; `tangent(s)`,
    `sample(k)`, `start`, `end`, `to_svg` and `to_dxf` follow from them."""

    label: str = "curve"

    @property
    def length(self) -> float:
        """The arc length of the whole curve."""
        raise NotImplementedError

    def point(self, s):
        """The point at arc length s: (2,) for a number, (..., 2) for an array."""
        raise NotImplementedError

    def angle(self, s):
        """The tangent direction at s in radians (counter-clockwise from +x, continuous along
        the curve: it may leave (-pi, pi])."""
        raise NotImplementedError

    def curvature(self, s):
        """The signed curvature at s (> 0: turning counter-clockwise)."""
        raise NotImplementedError

    def tangent(self, s):
        """The unit tangent (cos angle, sin angle) at s: (2,) or (..., 2)."""
        a = np.asarray(self.angle(s), float)
        return np.stack([np.cos(a), np.sin(a)], axis=-1)

    @property
    def start(self) -> np.ndarray:
        return np.asarray(self.point(0.0))

    @property
    def end(self) -> np.ndarray:
        return np.asarray(self.point(self.length))

    def sample(self, k: int = 201) -> Samples:
        """k >= 2 samples equally spaced in arc length (both ends included)."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 2:
            raise InputError(f"sample needs an integer k >= 2 points, got {k!r}")
        k = int(k)
        s = np.linspace(0.0, self.length, k)
        return Samples(s, np.asarray(self.point(s)), np.asarray(self.curvature(s), float))

    def drawing_points(self) -> np.ndarray:
        """The polyline drawn by to_svg / to_dxf (a smooth curve: SVG_SAMPLES samples)."""
        return self.sample(SVG_SAMPLES).points

    def _shape(self, dots: bool = False):
        from .drawing import Shape
        return Shape("curve", self.label, self.drawing_points(), dots=dots,
                     meta={"length": repr(float(self.length))})

    def to_svg(self, path=None, *, title: str | None = None, units: str | None = "mm") -> str:
        """The curve as SVG in world coordinates (explorer.model.drawing), to scale in `units`
        (None: 900 pixels wide); written atomically to `path` when given.  Returns the text."""
        from .drawing import to_svg
        text = to_svg([self._shape(dots=isinstance(self, DLACCurve))], title or self.label,
                      {"curve": type(self).__name__, "length": float(self.length)}, units=units)
        if path is not None:
            write_bytes_atomic(path, text.encode())
        return text

    def to_dxf(self, path=None, *, units: str | None = "mm") -> bytes:
        """The curve as DXF (one LWPOLYLINE on layer 'curve', $INSUNITS of `units`); written
        atomically to `path` when given.  Returns the bytes."""
        from .drawing import to_dxf
        require("ezdxf", "DXF export")
        data = to_dxf([self._shape()], self.label, {"curve": type(self).__name__, "length": float(self.length)},
                      units=units)
        if path is not None:
            write_bytes_atomic(path, data)
        return data

    def _repr_svg_(self) -> str:
        """What a notebook shows: the drawing of to_svg, 560 pixels wide."""
        from .drawing import notebook_svg
        return notebook_svg([self._shape(dots=isinstance(self, DLACCurve))], self.label)

    def _arclength(self, s) -> tuple[np.ndarray, bool]:
        """s as a float array clamped to [0, length] (within 1e-12 relative), and whether it was
        a number."""
        try:
            arr = np.asarray(s, float)
        except (TypeError, ValueError):
            raise InputError(f"arc length s must be a number or an array of numbers, got {s!r}") from None
        L = float(self.length)
        tol = 1e-12 * max(L, 1e-300)
        bad = ~((arr >= -tol) & (arr <= L + tol))
        if np.any(bad):
            v = float(np.ravel(arr)[np.flatnonzero(np.ravel(bad))[0]])
            raise InputError(f"arc length s = {v!r} lies outside [0, {L!r}] (the curve's length)")
        return np.clip(arr, 0.0, L), arr.ndim == 0


def _scalar(x, scalar: bool):
    return float(x) if scalar else x


class DLACCurve(Curve):
    """A discrete curve: the polyline through N + 2 vertices gamma_0 .. gamma_{N+1}, parametrised
    by arc length (piecewise linear: the curve *is* its segments).

    Attributes
    ----------
    vertices : (N + 2, 2) array, world frame.
    segment_lengths : (N + 1,) q_k = |gamma_{k+1} - gamma_k|.
    knots : (N + 2,) arc length at each vertex (knots[0] = 0, knots[-1] = length).
    turning : (N,) signed turning angle at the vertices 1..N (> 0 counter-clockwise).
    segment_curvature : (N + 1,) the discrete curvature of Remark 5.1 on each segment.

    Conventions
    -----------
    point(s) interpolates linearly along the segment holding s; tangent(s) and angle(s) are that
    segment's direction; curvature(s) is that segment's discrete curvature (Remark 5.1)
    (2/q_k) tan(kappa_k/2), the reciprocal radius of the circle touching segment k at its
    midpoint and its two neighbours, signed by the turning.  kappa_k is the mean of the turning
    angles at the segment's end vertices (the one interior vertex for k = 0 and N): for a dLAC
    this is the constant turning angle kappa of (71)/(82) and 0 on the inflection edge, as in
    explorer.Solution.curvature.  Segment k holds knots[k] <= s < knots[k + 1] (a vertex belongs to
    the segment it starts; s = length to the last), so tangent and curvature are piecewise
    constant and continuous from the right.

    Args:
        vertices: (k >= 2, 2) finite points, no two consecutive ones equal.
        curvature: None (the discrete curvature above), or one value per segment.
        label: the name in repr, SVG and DXF.

    Raises:
        InputError: vertices of another shape, not finite or coinciding; a curvature of another
            length; an arc length s outside [0, length] (point, tangent, angle, curvature).
        OutputError: to_svg / to_dxf to a path that cannot be written.
        MissingDependency: to_dxf without ezdxf (the 'cad' extra).

    Example:
        >>> from explorer import DLACCurve
        >>> c = DLACCurve([[0, 0], [1, 0], [1, 1]])
        >>> c.N, float(c.length), c.point(1.5).tolist(), c.tangent(1.5).tolist()
        (1, 2.0, [1.0, 0.5], [0.0, 1.0])
        >>> round(float(c.curvature(0.5)), 12)
        2.0
    """

    def __init__(self, vertices, curvature=None, *, label: str = "dLAC"):
        try:
            V = np.array(vertices, float)
        except (TypeError, ValueError):
            raise InputError(f"a discrete curve needs vertices of shape (k >= 2, 2), got {vertices!r}"[:200]) from None
        if V.ndim != 2 or V.shape[1] != 2 or len(V) < 2:
            raise InputError(f"a discrete curve needs vertices of shape (k >= 2, 2), got {V.shape}")
        if not np.all(np.isfinite(V)):
            raise InputError("a discrete curve needs finite vertices")
        d = np.diff(V, axis=0)
        q = np.hypot(d[:, 0], d[:, 1])
        if not np.all(q > 0):
            raise InputError(f"vertices {int(np.flatnonzero(~(q > 0))[0])} and the next coincide: "
                             "every segment needs a positive length")
        self.vertices = V
        self.segment_lengths = q
        self.knots = np.concatenate([[0.0], np.cumsum(q)])
        self.directions = d / q[:, None]
        phi = np.arctan2(d[:, 1], d[:, 0])
        turn = np.angle(np.exp(1j * np.diff(phi)))                       # in (-pi, pi]
        self.turning = turn
        self.segment_angles = phi[0] + np.concatenate([[0.0], np.cumsum(turn)])
        if curvature is None:
            curvature = self.remark51_curvature(q, turn)
        curvature = np.asarray(curvature, float)
        if curvature.shape != q.shape:
            raise InputError(f"curvature needs one value per segment ({len(q)}), got shape {curvature.shape}")
        self.segment_curvature = curvature
        self.label = label

    @classmethod
    def of(cls, solution, label: str | None = None) -> "DLACCurve":
        """The curve of an explorer.Solution (its vertices and its curvature of Remark 5.1)."""
        if label is None:
            label = f"{solution.shape}-shaped dLAC" + (f", n = {solution.n}" if solution.n is not None else "")
        return cls(solution.vertices, solution.curvature, label=label)

    @staticmethod
    def remark51_curvature(q: np.ndarray, turning: np.ndarray) -> np.ndarray:
        """(2/q_k) tan(kappa_k/2) per segment, kappa_k the mean turning at its end vertices."""
        N = len(q) - 1
        if N == 0:
            return np.zeros(1)
        pad = np.concatenate([[np.nan], turning, [np.nan]])             # vertices 0..N+1
        kap = np.nanmean(np.stack([pad[:-1], pad[1:]]), axis=0)
        return (2.0 / q) * np.tan(kap / 2.0)

    @property
    def N(self) -> int:
        """N: the curve has N + 2 vertices and N + 1 segments."""
        return len(self.segment_lengths) - 1

    @property
    def length(self) -> float:
        return float(self.knots[-1])

    def segment(self, s):
        """The index k of the segment holding arc length s (the convention above)."""
        s, scalar = self._arclength(s)
        k = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.N)
        return int(k) if scalar else k

    def point(self, s):
        s, scalar = self._arclength(s)
        k = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.N)
        t = (s - self.knots[k]) / self.segment_lengths[k]
        P = self.vertices[k] + t[..., None] * (self.vertices[k + 1] - self.vertices[k])
        P = np.where((s >= self.length)[..., None], self.vertices[-1], P)
        return P

    def angle(self, s):
        s, scalar = self._arclength(s)
        return _scalar(self.segment_angles[np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.N)], scalar)

    def tangent(self, s):
        s, _ = self._arclength(s)
        return self.directions[np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.N)]

    def curvature(self, s):
        s, scalar = self._arclength(s)
        return _scalar(self.segment_curvature[np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, self.N)],
                       scalar)

    def drawing_points(self) -> np.ndarray:
        return self.vertices

    def __repr__(self) -> str:
        return f"DLACCurve({self.label!r}, N = {self.N}, length = {self.length:.6g})"


__all__ = ["Curve", "DLACCurve", "Samples"]
