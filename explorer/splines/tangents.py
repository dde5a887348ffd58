"""Standard tangent estimates at the points of a spline (the search's start, and the baseline).

    bessel_tangents(points, closed)   the parabola through three points, chord-length parametrised
    circle_tangents(points, closed)   the circle through three points (exact on a circle)
    cubic_tangents(points, closed)    the natural (closed: periodic) cubic spline, chord-length
                                      parametrised: the direct G2 solve's start (docs/spline.md (171))

Angles in radians, counter-clockwise from +x, one a point.  An open spline's end points take
the estimate's end condition: the tangent mirrored about the first (last) chord, as the
parabola (circle) through the first (last) three points gives.
"""
from __future__ import annotations

import numpy as np

from ..model.problem import wrap_angles


def _chords(points: np.ndarray, closed: bool):
    P = np.asarray(points, np.float64)
    nxt = np.roll(P, -1, axis=0) if closed else P[1:]
    d = nxt - (P if closed else P[:-1])
    h = np.hypot(d[:, 0], d[:, 1])
    return P, d, h


def _ends(theta: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Open ends: the tangent at P_0 mirrored from P_1's about chord 0 (and at the last point)."""
    if len(theta) >= 3:
        theta[0] = 2 * A[0] - theta[1]
        theta[-1] = 2 * A[-1] - theta[-2]
    else:
        theta[:] = A[0]
    return theta


def bessel_tangents(points, closed: bool = False) -> np.ndarray:
    """Bessel's tangents: at P_i the derivative of the parabola through P_(i-1), P_i, P_(i+1)
    parametrised by chord length, (h_i d_(i-1) + h_(i-1) d_i) / (h_(i-1) + h_i) with d the unit
    chords and h their lengths."""
    P, d, h = _chords(points, closed)
    u = d / h[:, None]
    A = np.arctan2(d[:, 1], d[:, 0])
    if closed:
        up, hp = np.roll(u, 1, axis=0), np.roll(h, 1)              # chord into P_i
        m = (h[:, None] * up + hp[:, None] * u) / (hp + h)[:, None]
        return wrap_angles(np.arctan2(m[:, 1], m[:, 0]))
    theta = np.empty(len(P))
    if len(P) >= 3:
        m = (h[1:, None] * u[:-1] + h[:-1, None] * u[1:]) / (h[:-1] + h[1:])[:, None]
        theta[1:-1] = np.arctan2(m[:, 1], m[:, 0])
    return wrap_angles(_ends(theta, A))


def circle_tangents(points, closed: bool = False) -> np.ndarray:
    """At P_i the tangent of the circle through P_(i-1), P_i, P_(i+1): by the tangent-chord
    angle, A + B - C with A, B the directions of the chords into and out of P_i and C that of
    P_(i+1) - P_(i-1) (A on a straight row)."""
    P, d, h = _chords(points, closed)
    A = np.arctan2(d[:, 1], d[:, 0])
    if closed:
        Ain = np.roll(A, 1)
        far = np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0)
        C = np.arctan2(far[:, 1], far[:, 0])
        return wrap_angles(Ain + wrap_angles(A - Ain) - wrap_angles(C - Ain))
    theta = np.empty(len(P))
    if len(P) >= 3:
        far = P[2:] - P[:-2]
        C = np.arctan2(far[:, 1], far[:, 0])
        Ain, Aout = A[:-1], A[1:]
        theta[1:-1] = Ain + wrap_angles(Aout - Ain) - wrap_angles(C - Ain)
    return wrap_angles(_ends(theta, A))


def cubic_tangents(points, closed: bool = False) -> np.ndarray:
    """The tangents of the C2 interpolating cubic spline x(s), y(s) in the chord length s:
    natural ends (x'' = y'' = 0) where open, periodic where closed (docs/spline.md (171)).  Its
    curvature is continuous, so where the data inflect it changes sign inside a span, as the G2
    dLAC spline's does; a cheap global start for the direct G2 solve (three-point estimates see
    only their neighbours).  Two points: the chord."""
    P, d, h = _chords(points, closed)
    if len(P) < 3 or np.any(h <= 0):
        return wrap_angles(np.full(len(P), np.arctan2(d[0, 1], d[0, 0]))) if len(P) < 3 else circle_tangents(P, closed)
    from scipy.interpolate import CubicSpline           # scipy: only where this start is asked for
    s = np.concatenate([[0.0], np.cumsum(h)])
    if closed:
        cs = CubicSpline(s, np.vstack([P, P[:1]]), bc_type="periodic")
        v = cs(s[:-1], 1)
    else:
        v = CubicSpline(s, P, bc_type="natural")(s, 1)
    return wrap_angles(np.arctan2(v[:, 1], v[:, 0]))


ESTIMATES = {"bessel": bessel_tangents, "circle": circle_tangents, "cubic": cubic_tangents}
