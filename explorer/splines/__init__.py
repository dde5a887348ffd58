"""dLAC splines: fair curves through a row of points, their tangents found by a batched search.

    explorer.spline(points, alpha=-1, N=39)                   -> SplineResult  (the function `spline` here)
    explorer.splines.solve(spec, backend, options)            -> SplineResult  (a SplineSpec)
    explorer.splines.evaluate(spec, tangents, backend)        -> SplineResult  (given tangents)
    explorer.splines.bessel_tangents / circle_tangents        the standard estimates
    explorer.splines.bench_case()                             -> (spec, options) for `dlac bench`

Span i of the spline is the G1 problem (P_i, phi_i) -> (P_(i+1), phi_(i+1)) solved by the C- or
S-shaped dLAC of minimum fairing energy (the end of Sec. 7.2); the tangents phi_i minimise the
spans' excess energies plus w x the squared jumps of the discrete curvature (Remark 5.1) at the
joints (explorer.splines.search: search "grid"; "fast", explorer.splines.fast; "newton"), then
the G2 polish drives the jumps, and a natural end's condition, to zero where the spans' branches
allow it (explorer.splines.g2; end conditions spec.ends: free / clamped / natural,
docs/spline.md (140)-(144)).  search "direct" (explorer.splines.direct) solves for that G2
state from the cubic spline's or the circle's tangents (a free end: least energy, with two-sided
S spans where the data inflect, (160)-(179)) and runs the grid and the polish only where it does
not converge; the default, search "auto", runs it alone where the data do not inflect and, where
they do, the grid + polish first, returning the G2 state of lower J ((181)-(183)).
Layering: above explorer.pipeline (it imports pipeline, model, kernels); scenes parse [[spline]]
into explorer.model.splinespec.SplineSpec without it.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from kernels import get_backend

from ..model.errors import DLACError, InputError
from ..model.splinespec import DEFAULT_WEIGHT, SplineSpec
from .result import SpanResult, SplineResult, evaluate
from .search import SearchOptions, joint_spans, search
from .tangents import bessel_tangents, circle_tangents

__all__ = ["SearchOptions", "SpanResult", "SplineResult", "SplineSpec", "bench_case", "bessel_tangents",
           "circle_tangents", "evaluate", "solve", "spline"]


def solve(spec: SplineSpec, backend="auto", options: SearchOptions = SearchOptions(), initial=None) -> SplineResult:
    """The optimised spline of a SplineSpec (initial: start tangents, radians, one a point).

    search "auto" (the default): where the data inflect (the polyline turns both ways, (183)) the
    grid search + the G2 polish first, its state moved to the least X along its G2 states (182),
    then the direct G2 solve with that X as a bound on its starts; elsewhere the direct solve,
    and the grid after it where its spline inflects all the same; of the two the G2 state of
    least J (docs/spline.md (181)-(183)).  "direct": the direct solve alone (the grid and the
    polish only where it does not converge)."""
    be = get_backend(backend, batches="small") if isinstance(backend, str) else backend
    options = options.check()
    if not (options.search in ("auto", "direct") and options.g2):
        return _grid(spec, be, replace(options, search="grid") if options.search == "auto" else options, initial)
    auto, tol = options.search == "auto", options.g2_tol
    rival, failed = _rival(spec, be, options, initial) if auto and data_inflect(spec) else (None, None)
    bound = rival.energy if rival is not None and _is_g2(rival, tol) else math.inf
    res, solved = _direct(spec, be, options, initial, bound)
    if res is None:                                 # not converged: the grid search and the polish
        if failed is not None:                      # ... which found no feasible chain already
            raise failed
        if rival is None:
            res = _grid(spec, be, replace(options, search="grid"), initial, solved,
                        "direct G2 not converged, the grid search instead: ")
            res.route = "grid"
            return res
        rival.problems_solved += solved
        rival.route = "grid"
        if bound < math.inf:
            rival.stop_reason += (f"; auto: the grid search + polish taken, J = {rival.energy:.6g} (the direct G2 "
                                  f"solve: no start converged, those far above this J stopped (183))")
        else:
            rival.stop_reason = f"direct G2 not converged, the grid search instead: {rival.stop_reason}"
        return rival
    if auto and rival is None and failed is None and _inflects(res):   # data that do not inflect, a spline that does
        rival, failed = _rival(spec, be, options, initial)
    res.route = "direct"
    if rival is not None:
        res = _better(res, rival, tol)
    if failed is not None:
        res.stop_reason += f"; the grid search: {failed}"
    return res


def data_inflect(spec: SplineSpec) -> bool:
    """The polyline through the points turns both ways (the cross products of consecutive chords,
    cyclic where closed, take both signs): (183)'s test, before any solve, of where the direct
    state has rivals on other branches (181)."""
    P = spec.points
    if spec.closed:
        P = np.vstack([P[-1:], P, P[:1]])
    d = np.diff(P, axis=0)
    c = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    return bool(np.any(c > 0) and np.any(c < 0))


def _rival(spec: SplineSpec, be, options: SearchOptions, initial):
    """(181)/(182): (the grid search + polish's state moved along its G2 states, None), or (None,
    the DLACError) where the grid finds no feasible chain of paper members."""
    try:
        rival, codes = _grid(spec, be, replace(options, search="grid"), initial, want_codes=True)
    except DLACError as e:
        return None, e
    return _refined(spec, be, rival, codes, options.g2_tol), None


def _is_g2(res: SplineResult, tol: float) -> bool:
    return res.g2_residual is not None and res.g2_residual <= tol


def _direct(spec: SplineSpec, be, options: SearchOptions, initial, bound: float = math.inf):
    """The direct G2 solve (explorer.splines.direct; bound (183)): (its SplineResult or None where
    it does not converge, the problems it solved)."""
    from .direct import direct
    from .search import start_tangents
    phi0 = start_tangents(spec, options.start, initial)
    phi_free = start_tangents(spec, "cubic") if initial is None else None     # (171)
    try:
        phi, codes, residual, solved, note, ok = direct(spec, be, phi0, options.g2_tol, phi_free, bound)
    except DLACError:
        return None, 0
    if not ok:
        return None, solved
    res = evaluate(spec, phi, be, problems_solved=solved, codes=codes)
    res.stop_reason, res.g2_residual = note, residual
    return res, solved


def _grid(spec: SplineSpec, be, options: SearchOptions, initial, solved: int = 0, prefix: str = "",
          want_codes: bool = False):
    """The search of `options` (grid, fast or newton) and, with options.g2, the G2 polish: its
    SplineResult (want_codes: and the polish's branch codes, None where it has none)."""
    phi, levels, n, converged, reason = search(spec, be, options, initial)
    solved += n
    codes, residual = None, None
    if options.g2:
        from .g2 import stage          # scipy.sparse: only where G2 is asked for
        phi, codes, residual, n, note = stage(spec, be, phi, options.g2_tol, options.g2_scatter)
        solved += n
        reason += note
    res = evaluate(spec, phi, be, problems_solved=solved, levels=levels, converged=converged, codes=codes)
    res.stop_reason = prefix + reason
    res.g2_residual = residual
    return (res, codes) if want_codes else res


def _refined(spec: SplineSpec, be, res: SplineResult, codes, tol: float) -> SplineResult:
    """(182): the grid + polish's G2 state moved, on its branches, to the least X of the G2
    states about it where a free end allows (explorer.splines.direct.refine) and that lowers J;
    else as it is."""
    if codes is None or res.g2_residual is None or not res.g2_residual <= tol:
        return res
    from .direct import refine
    st, n = refine(spec, be, res.tangents, codes, tol)
    res.problems_solved += n
    if st is None:
        return res
    out = evaluate(spec, st.phi, be, problems_solved=res.problems_solved, levels=res.levels, codes=st.codes)
    if not out.energy < res.energy:
        return res
    out.stop_reason = f"{res.stop_reason}; then Lagrange (182) on its branches, {st.its} iterations: J {res.energy:.6g} -> {out.energy:.6g}"
    out.g2_residual = st.fnorm
    return out


def _inflects(res: SplineResult) -> bool:
    """A spline with an S span or a joint whose curvatures change sign (148): there the spans'
    branches give the direct solve's state rivals it does not see (docs/spline.md (181))."""
    if any(s.shape == "S" for s in res.spans):
        return True
    c0 = np.array([s.curvature_start for s in res.spans])
    c1 = np.array([s.curvature_end for s in res.spans])
    into, out = joint_spans(res.spec)
    return bool(np.any(c1[into] * c0[out] < 0))


def _better(direct: SplineResult, grid: SplineResult, tol: float) -> SplineResult:
    """(181): the grid search + polish's state where it is G2 (|F| <= tol) with a lower J than
    the direct state's, else the direct state; the problems of both, the stop reason naming both."""
    g2 = _is_g2(grid, tol)
    take = grid if (g2 and grid.energy < direct.energy) else direct
    other = direct if take is grid else grid
    take.problems_solved = direct.problems_solved + grid.problems_solved
    take.route = "grid" if take is grid else "direct"
    mine, theirs = ("the grid search + polish", "the direct G2 state")[::1 if take is grid else -1]
    take.stop_reason = (f"{take.stop_reason}; auto: {mine} taken, J = {take.energy:.6g} "
                        f"({theirs}: J = {other.energy:.6g}{'' if g2 else ', not G2'})")
    return take


def spline(points, *, alpha: float, N=None, N_total=None, closed: bool = False, fixed=None,
           start_tangent=None, end_tangent=None, weight: float = DEFAULT_WEIGHT, name: str = "",
           backend="auto", initial=None, ends="free", **search_options) -> SplineResult:
    """A dLAC spline through `points`: one C- or S-shaped dLAC a span (minimum fairing energy, the
    end of Sec. 7.2), the tangents at the points found by the batched search and the G2 polish
    (docs/spline.md).  Angles in radians.

    Args:
        points: (P, 2) the points, in order ([[x, y], ...]; P >= 2, P >= 3 closed).
        alpha: the slope of the log-aesthetic curve, one for every span.
        N: segments a span minus one, an integer or one a span; or N_total, the total distributed
            by chord length (one of the two).
        closed: a closed spline (a span from the last point back to the first).
        fixed: {point index: tangent} held fixed; start_tangent / end_tangent the same for the
            first / last point (not also in `fixed`).
        weight: w of the joint term (the squared jumps of the discrete curvature, Remark 5.1).
        name: the spline's name (tables, pictures).
        backend: a backend id (`dlac backends`; "auto", the default: the fastest here for small
            batches in sequence, the host's OpenCL CPU device first) or a backend object.
        initial: start tangents, one a point (default: the estimate of search option `start`).
        ends: "free" (least energy), "clamped" (start_tangent / end_tangent given) or "natural"
            (zero end curvature, alpha < 0), or a pair (start, end) of them.
        **search_options: fields of SearchOptions (M, samples, window, tol, start, search, g2, ...).

    Returns:
        SplineResult: the tangents, the spans (SpanResult, one a span), the energy J and its
        parts, the joints' curvature jumps; `vertices()` the whole polyline, `families()` each
        span's Family.

    Raises:
        InputError: points, alpha, N, ends, fixed tangents or weight that are not valid, a
            tangent given twice (start_tangent and fixed), an unknown search option.
        LimitError: N beyond its limit (a 32-bit integer).
        DLACError: a span with no feasible dLAC at any candidate tangent (the message names it).
        BackendError: an unknown backend id or a device that does not start.

    Example:
        Three points lie on a circle: two circular arcs, the tangent at the middle point that
        of the circle.

        >>> import math, explorer
        >>> s = explorer.spline([[0, 0], [1, 1], [3, 1]], alpha=-1, N=12)
        >>> [span.shape for span in s.spans], s.vertices().shape
        (['C', 'C'], (27, 2))
        >>> round(math.degrees(s.tangents[1]), 1)
        26.6
    """
    fix = dict(fixed or {})
    pts = np.asarray(points, dtype=float) if not isinstance(points, np.ndarray) else points
    for key, val in (("start_tangent", start_tangent), ("end_tangent", end_tangent)):
        if val is not None:
            idx = 0 if key == "start_tangent" else len(pts) - 1
            if idx in fix or (idx - len(pts)) in fix:
                raise InputError(f"{key} and fixed[{idx}] both give the tangent at point {idx}")
            fix[idx] = val
    spec = SplineSpec.make(pts, alpha=alpha, N=N, N_total=N_total, closed=closed, fixed=fix, weight=weight,
                           name=name, ends=ends)
    try:
        options = SearchOptions(**search_options)
    except TypeError as e:
        raise InputError(f"spline: {e}") from None
    return solve(spec, backend, options, initial)


BENCH_N = 39
BENCH_M = 64


def bench_case(N: int = BENCH_N, M: int = BENCH_M):
    """The `dlac bench` row "a 10-span spline at M = 64": (spec, options); time
    explorer.splines.solve(spec, backend, options) per spline on every backend.  A gentle wave
    through 11 points (C and S spans), alpha = -1, N per span, the default weight."""
    t = np.linspace(0.0, 1.0, 11)
    pts = np.stack([10.0 * t, 1.5 * np.sin(2.0 * np.pi * t + 0.4)], axis=1)
    spec = SplineSpec.make(pts, alpha=-1.0, N=N, name="bench wave")
    return spec, SearchOptions(M=M)
