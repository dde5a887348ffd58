"""The host side's one safeguarded root finder (the smooth G1 solver, the discrete log spiral)."""
from __future__ import annotations


def newton_bisect(fun, a: float, b: float, fa: float, tol: float, maxiter: int = 200, x: float | None = None) -> float:
    """A root of fun in the bracket [a, b], where fun(a) = fa and fun(b) have opposite signs:
    Newton steps kept inside the bracket, which shrinks around the sign change, and the
    midpoint wherever a step would leave it; fun(x) -> (f, df/dx).  Ends at f = 0, or once a
    step is below tol relative to max(1, |x|) (returning the step's end), or after maxiter
    steps; x: the start (default the midpoint)."""
    x = 0.5 * (a + b) if x is None else x
    for _ in range(maxiter):
        f, df = fun(x)
        if f == 0.0:
            return x
        if (f > 0) == (fa > 0):
            a, fa = x, f
        else:
            b = x
        xn = x - f / df if df != 0 else 0.5 * (a + b)
        if not (min(a, b) < xn < max(a, b)):
            xn = 0.5 * (a + b)
        if abs(xn - x) <= tol * max(1.0, abs(x)):
            return xn
        x = xn
    return x
