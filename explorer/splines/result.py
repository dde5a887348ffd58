"""A solved dLAC spline: its tangents, its spans (the chosen dLAC of each), energies and joints.

    evaluate(spec, tangents, backend)  -> SplineResult      the spline at given tangents (K problems)
    SplineResult.families()                                  one Family per span (explorer.model.family)
    SplineResult.to_dict()                                   the JSON object of `dlac spline --json`
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kernels import get_backend
from kernels.status import STATUS_NAMES

from ..model.errors import DLACError, InputError
from ..model.problems import Problems
from ..model.splinespec import SplineSpec
from ..pipeline.solve import SHAPE_S, solve_batch
from .search import joint_points, scale_of, true_cost
from .spans import coded_choice, end_curvatures


@dataclass
class SpanResult:
    index: int
    start: int                      # point indices
    end: int
    shape: str                      # "C" or "S"
    N: int
    n: int | None                   # S: inflection edge
    delta: float | None             # S (78)
    z: float | None                 # S, world lengths
    beta: float | None              # C: q_N / q_0
    q0: float                       # first segment, world
    kappa: float                    # turning angle (> 0)
    energy: float                   # the fairing energy (89) (S) or its C analogue
    excess: float                   # energy - 2N (0 for a circular arc)
    curvature_start: float          # c0: curvature on q_0, counter-clockwise positive, 1/length
    curvature_end: float            # c1: curvature on q_N
    status: str
    inflection_jump: float | None = None    # S: the curvature jump across the inflection edge (2 ci, signed)
    two_sided: bool = False         # S: the two-sided member (docs/two_sided_s.md (97)-(112)) the G2 polish took
    kappa_r: float | None = None    # two-sided: the turning angle after the edge (kappa is before it)
    delta_r: float | None = None    # two-sided: the offset after the edge (delta is before it)

    def to_dict(self) -> dict:
        return {"index": self.index, "start": self.start, "end": self.end, "shape": self.shape, "N": self.N,
                "n": self.n, "delta": self.delta, "z": self.z, "beta": self.beta, "q0": self.q0,
                "kappa": self.kappa, "energy": self.energy, "excess": self.excess,
                "curvature_start": self.curvature_start, "curvature_end": self.curvature_end,
                "inflection_jump": self.inflection_jump, "status": self.status, "two_sided": self.two_sided,
                "kappa_r": self.kappa_r, "delta_r": self.delta_r}


@dataclass
class SplineResult:
    spec: SplineSpec
    tangents: np.ndarray            # radians, one a point
    spans: list                     # SpanResult, one a span
    energy: float                   # J: fairing + joint term + inflection term (explorer.splines.search)
    fairing: float                  # sum of the spans' excess energies
    joint_term: float               # w sum (L jump)^2 over the joints
    joints: np.ndarray              # the joint points
    joint_curvature_jumps: np.ndarray   # c0 (span out) - c1 (span in) at each joint, 1/length
    scale: float                    # L, the mean chord
    problems_solved: int
    converged: bool = True
    levels: list = field(default_factory=list)
    backend: str = "numpy"
    stop_reason: str = ""
    inflection_term: float = 0.0    # w sum (L 2 ci)^2 over the S spans (spec.inflection)
    g2_residual: float | None = None    # |F| of the G2 polish (explorer.splines.g2), None: not run
    route: str = ""                 # search auto / direct: whose state this is, "direct" or "grid" (+ polish)
    _batch: object = None
    _families: list | None = None
    _two_sided: dict = field(default_factory=dict)      # span -> its two-sided Solution (the G2 polish's)

    def families(self) -> list:
        """One Family per span (its chosen member: the span's dLAC in full, vertices included;
        where the G2 polish kept a span on another branch than the minimum-energy member's, that
        member is the chosen one)."""
        if self._families is None:
            from ..pipeline.families import families
            fams = families(self._batch)
            for j, fam in enumerate(fams):
                if j in self._two_sided:
                    fam.solutions.append(self._two_sided[j])
                    fam.choice, fam.no_choice = len(fam.solutions) - 1, None
            for fam, sp in zip(fams, self.spans):
                if sp.two_sided:
                    continue
                c = fam.chosen
                if c is not None and c.n == sp.n and abs(c.q[0] - sp.q0) <= 1e-9 * abs(sp.q0):
                    continue
                best = [i for i, m in enumerate(fam.solutions) if m.n == sp.n and abs(m.q[0] - sp.q0) <= 1e-9 * abs(sp.q0)]
                if best:
                    fam.choice = best[0]
            self._families = fams
        return self._families

    def solutions(self) -> list:
        """The chosen Solution of every span."""
        return [f.chosen for f in self.families()]

    def vertices(self) -> np.ndarray:
        """The whole spline as one polyline (each joint once)."""
        parts = [s.vertices for s in self.solutions()]
        return np.vstack([parts[0]] + [p[1:] for p in parts[1:]])

    def _repr_svg_(self) -> str:
        """What a notebook shows: each span's dLAC (explorer.model.drawing), vertices dotted."""
        from ..model.drawing import COLOURS, Shape, notebook_svg
        shapes = [Shape("chosen", f"span {sp.index}", sol.vertices, COLOURS[i % len(COLOURS)], dots=True)
                  for i, (sp, sol) in enumerate(zip(self.spans, self.solutions())) if sol is not None]
        return notebook_svg(shapes, f"{self.spec.label()}: dLAC spline, {len(self.spans)} spans")

    def mean_abs_curvature(self) -> float:
        """Length-weighted mean |curvature| over every segment of every span."""
        num = den = 0.0
        for s in self.solutions():
            num += float(np.sum(np.abs(s.curvature) * s.q))
            den += float(np.sum(s.q))
        return num / den

    def max_relative_jump(self) -> float:
        """The largest |joint curvature jump| over the mean |curvature|."""
        if not len(self.joint_curvature_jumps):
            return 0.0
        return float(np.max(np.abs(self.joint_curvature_jumps))) / self.mean_abs_curvature()

    def to_dict(self) -> dict:
        sols = self.solutions()
        spans = []
        for sp, sol in zip(self.spans, sols):
            d = sp.to_dict()
            d["vertices"] = sol.vertices.tolist()
            spans.append(d)
        return {
            "name": self.spec.name or None,
            "points": self.spec.points.tolist(),
            "closed": self.spec.closed,
            "alpha": self.spec.alpha,
            "weight": self.spec.weight,
            "fixed": {str(k): v for k, v in sorted(self.spec.fixed.items())},
            "tangents": [float(t) for t in self.tangents],
            "spans": spans,
            "energy": self.energy,
            "fairing_energy": self.fairing,
            "joint_energy": self.joint_term,
            "inflection_energy": self.inflection_term,
            "inflection": self.spec.inflection,
            "ends": list(self.spec.ends),
            "g2_residual": self.g2_residual,
            "joints": [int(j) for j in self.joints],
            "joint_curvature_jumps": [float(v) for v in self.joint_curvature_jumps],
            "curvature_scale": self.scale,
            "problems_solved": self.problems_solved,
            "levels": len(self.levels),
            "converged": self.converged,
        }


def evaluate(spec: SplineSpec, tangents, backend="auto", *, problems_solved: int = 0, levels=(),
             converged: bool = True, codes=None) -> SplineResult:
    """The spline at the given tangents: each span's chosen (minimum-energy) dLAC, one batch;
    codes: per span the branch (explorer.splines.spans.solve_coded's code) of its member instead,
    where it has an ok one, or a two-sided S member (explorer.splines.g2.two_code, docs/spline.md
    (145)): the G2 polish's."""
    be = get_backend(backend, batches="small") if isinstance(backend, str) else backend
    phi = np.asarray(tangents, np.float64)
    if phi.shape != (spec.point_count,):
        raise InputError(f"{spec.label()}: {len(phi)} tangents for {spec.point_count} points")
    s0, s1 = spec.span_points()
    P = spec.points
    pb = Problems.of(x0=P[s0, 0], y0=P[s0, 1], theta0=phi[s0], x1=P[s1, 0], y1=P[s1, 1], theta1=phi[s1],
                     alpha=spec.alpha, N=spec.N)
    try:
        batch = solve_batch(pb, be)
    except DLACError as e:
        raise type(e)(f"{spec.label()}: {_span_name(str(e), s0, s1)}") from None
    choice = batch.choice() if codes is None else coded_choice(batch, codes)
    two_sided = np.zeros(len(pb), bool) if codes is None else _is_two(codes)
    missing = np.flatnonzero((choice < 0) & ~two_sided)     # a two-sided span may have no paper member (the hole)
    if len(missing):
        j = int(missing[0])
        from ..pipeline.families import families
        why = families(batch)[j].reason() or "no feasible member"
        raise DLACError(f"{spec.label()}: span {j} (point {s0[j]} -> point {s1[j]}): {why}")
    idx = np.arange(len(pb))
    excess, c0, c1, ci = np.zeros(len(pb)), np.zeros(len(pb)), np.zeros(len(pb)), np.zeros(len(pb))
    paper = np.flatnonzero(~two_sided)
    if len(paper):
        excess[paper], c0[paper], c1[paper], _, _, ci[paper] = end_curvatures(batch, choice[paper], idx[paper])
    sg = batch.frames.sign
    r = batch.rows
    spans = []
    for j in range(len(pb)):
        if two_sided[j]:
            spans.append(None)                  # _two_sided_spans fills it
            continue
        k = int(choice[j])
        is_s = int(r["shape"][k]) == SHAPE_S
        spans.append(SpanResult(
            index=j, start=int(s0[j]), end=int(s1[j]), shape="S" if is_s else "C", N=int(spec.N[j]),
            n=int(r["n"][k]) if is_s else None, delta=float(r["delta"][k]) if is_s else None,
            z=float(r["z"][k]) if is_s else None, beta=None if is_s else float(r["beta"][k]),
            q0=float(r["q0"][k]), kappa=float(r["kappa"][k]), energy=float(r["energy"][k]),
            excess=float(max(excess[j], 0.0)), curvature_start=float(c0[j]), curvature_end=float(c1[j]),
            status=STATUS_NAMES[int(r["status"][k])],
            inflection_jump=float(2.0 * sg[j] * ci[j]) if is_s else None))
    two = _two_sided_spans(spec, phi, codes, spans, c0, c1, ci) if codes is not None else {}
    ex = np.array([s.excess for s in spans])
    J, jumps = true_cost(spec, ex, c0, c1, ci)
    L = scale_of(spec)
    joint = float(spec.weight * np.sum((L * jumps) ** 2))
    inflection = float(spec.weight * np.sum((L * 2.0 * ci) ** 2)) if spec.inflection else 0.0
    if not math.isfinite(J):
        raise DLACError(f"{spec.label()}: the spline's energy is not finite (an overflow in a span)")
    return SplineResult(spec, phi.copy(), spans, J, float(np.sum(ex)), joint, joint_points(spec), jumps, L,
                        problems_solved + len(pb) + len(two), converged, list(levels), be.name,
                        inflection_term=inflection, _batch=batch, _two_sided=two)


def _is_two(codes) -> np.ndarray:
    from .g2 import TWO
    return np.asarray(codes, np.int64) >= TWO


def _two_sided_spans(spec, phi, codes, spans, c0, c1, ci) -> dict:
    """The spans on two-sided codes: their SpanResults, c0, c1, ci replaced in place by the
    two-sided member's (explorer.pipeline.twosided.span_solution); {span: Solution}."""
    from ..pipeline.twosided import span_solution
    from .g2 import TWO, two_parts
    s0, s1 = spec.span_points()
    P = spec.points
    out = {}
    for j in np.flatnonzero(np.asarray(codes, np.int64) >= TWO):
        (n,), (rev,) = two_parts([codes[j]])
        j = int(j)
        sol = span_solution(P[s0[j], 0], P[s0[j], 1], phi[s0[j]], P[s1[j], 0], P[s1[j], 1], phi[s1[j]],
                            int(spec.N[j]), spec.alpha, int(n), bool(rev))
        if not hasattr(sol, "q"):
            raise DLACError(f"{spec.label()}: span {j}: no two-sided S member at edge {int(n)}")
        k = sol.n
        c0[j], c1[j] = sol.curvature[0], sol.curvature[-1]
        ci[j] = 0.5 * abs(sol.curvature[k + 1] - sol.curvature[k - 1])
        spans[j] = SpanResult(
            index=j, start=int(s0[j]), end=int(s1[j]), shape="S", N=int(spec.N[j]), n=int(k), delta=float(sol.delta),
            z=float(sol.z), beta=None, q0=float(sol.q[0]), kappa=float(sol.kappa), energy=float(sol.energy),
            excess=float(max(sol.energy - 2.0 * spec.N[j], 0.0)), curvature_start=float(c0[j]),
            curvature_end=float(c1[j]), status=sol.status, inflection_jump=float(sol.curvature[k + 1] - sol.curvature[k - 1]),
            two_sided=True, kappa_r=float(sol.kappa_r), delta_r=float(sol.delta_r))
        out[j] = sol
    return out


def _span_name(msg: str, s0, s1) -> str:
    """'problem 3: ...' of a batch of spans -> 'span 2 (point 2 -> point 3): ...'."""
    if msg.startswith("problem "):
        head, _, rest = msg.partition(":")
        try:
            j = int(head.split()[1]) - 1
            return f"span {j} (point {s0[j]} -> point {s1[j]}):{rest}"
        except (ValueError, IndexError):
            pass
    return msg
