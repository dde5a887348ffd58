"""Typed results: one Solution per dLAC, a Family per G1 problem."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .curve import DLACCurve
from .problem import STRAIGHT, Frame, G1Problem, alpha_text

# why an S member has no z (None in the API and JSON, null in a sweep's table) but a log_z
Z_NOTE = "z = e^log_z is outside float64 near alpha = 1 ((79) over- or underflows); log_z holds it"


def z_value(z: float, log_z: float | None) -> tuple[float | None, str | None]:
    """(z, z_note) of an S member: z where float64 holds it (0 < z < inf), else None with
    Z_NOTE where its log is known (a z of inf or 0 from (79) is not the member's z)."""
    if 0.0 < z < math.inf or log_z is None:
        return z, None
    return None, Z_NOTE


@dataclass(frozen=True)
class Solution:
    """One dLAC solving a G1 problem: a member of its Family (equation numbers: Inoguchi et al.).

    The curve has N + 2 vertices gamma_0 .. gamma_{N+1} and N + 1 segments q_0 .. q_N; world
    frame unless said otherwise; `z`, `delta` and `lam` refer to the paper frame with
    l = |end - start| (explorer.model.problem.Frame).  `curve()` gives the same curve as an
    object with length, point(s), tangent(s), curvature(s), sample(k), to_svg and to_dxf.

    Attributes
    ----------
    shape : "C" (no inflection, Sec. 7.1) or "S" (one inflection edge, Sec. 7.2).
    status : "ok", or for members kept with --include-rejected the constraint they violate
        ("violates_83": theta_I < -pi/2 (83); "violates_84": theta_I > 0 (84)).
    n : S: the inflection edge, segment n (78); None for C.
    delta : S: the root delta > 0 of (80), q_k = z(|k - n| + delta)^(1/a) (78); None for C and
        at alpha = 1 (see `ratio`).
    z : S: the scale of (78), from (79), paper frame with l = |end - start|; at alpha = 1 the
        length of the inflection edge q_n.  None for C.
    beta : C: q_N / q_0, the root of (72) ((q_k)^a linear in k (74)); None for S.
    kappa : the turning angle, > 0: (theta0 - theta1)/N for C (71)(72), (82) for S.
    energy : the discrete fairing energy in closed form: (89) for S, 2N + 2(beta^a - 1)^2/(N beta^a)
        for C (derived like Prop. 7.2); at alpha = 1 the limit 2N + 2 sum (log u_k)^2.
    energy_direct : the direct sum (87) with lambda from (92) (at alpha = 1: the same limit as
        `energy`, summed).
    lam : lambda of (88)/(92) (1.0 at alpha = 1).
    q : (N + 1,) segment lengths q_0 .. q_N (world lengths).
    u : (N,) u_k = q_{k+1}/q_k (Sec. 5).
    curvature : (N + 1,) signed discrete curvature (2/q_k) tan(kappa/2) of Remark 5.1 per segment,
        > 0 turning counter-clockwise (world), 0 on the inflection edge.
    turning : (N,) signed turning angle at the vertices 1..N, world orientation (-kappa / +kappa).
    riccati_residual : (N - 1,) the residual of (91) ((53) in u^a) at k = 1..N-1 (at k = n the
        target is 2(1 + delta)/delta); at alpha = 1 of its limit log u_k - log u_{k-1} = 0.
    endpoint_error : |gamma_{N+1} - end|, world lengths.
    vertices : (N + 2, 2) gamma_0 .. gamma_{N+1}, world frame ((73): gamma_{k+1} = gamma_k + q_k e^{i phi_k}).
    ratio : alpha = 1, S: q_{k+1}/q_k right of the inflection edge (the discrete log spiral); else None.
    log_z : S: the natural log of z, log q_0 - p log(n + delta) by (78) (alpha = 1: log q_n);
        near alpha = 1 z lies outside the float range while log_z, q, the vertices and the
        energies are exact: then z is None and z_note says so (Z_NOTE).  None for C.
    z_note : why z is None for an S member (Z_NOTE); None where z is given, and for C.
    two_sided : True for a two-sided S-dLAC (docs/two_sided_s.md (97)-(112), beyond the paper):
        its branches turn by kappa (= kappa_L) before the inflection edge n and by kappa_r after
        it, with offsets delta (= delta_L) and delta_r, scales z (= z_L) and z_r; energy is (110).
        False otherwise (then the four fields below are None).
    kappa_r : two-sided: the turning angle kappa_R after the inflection edge (105).
    delta_r : two-sided: the offset delta_R of the right branch (104).
    z_r : two-sided: the scale z_R of the right branch (103), paper frame with l = |end - start|.
    theta_i : two-sided: the inflection direction theta_I (98), chord frame.
    """
    shape: str
    status: str
    n: int | None
    delta: float | None
    z: float | None
    beta: float | None
    kappa: float
    energy: float
    energy_direct: float
    lam: float
    q: np.ndarray
    u: np.ndarray
    curvature: np.ndarray
    turning: np.ndarray
    riccati_residual: np.ndarray
    endpoint_error: float
    vertices: np.ndarray
    ratio: float | None = None
    log_z: float | None = None
    z_note: str | None = None
    two_sided: bool = False
    kappa_r: float | None = None
    delta_r: float | None = None
    z_r: float | None = None
    theta_i: float | None = None

    def curve(self) -> DLACCurve:
        """This dLAC as a curve object (explorer.DLACCurve): piecewise linear in arc length,
        curvature of Remark 5.1 per segment."""
        return DLACCurve.of(self)

    def _repr_svg_(self) -> str:
        """What a notebook shows: the curve (explorer.model.drawing), vertices dotted."""
        return self.curve()._repr_svg_()

    def is_finite(self) -> bool:
        """Every number and array of the member is finite (float64 overflow rejects it)."""
        scalars = [self.kappa, self.energy, self.energy_direct, self.lam, self.endpoint_error]
        arrays = [self.q, self.u, self.curvature, self.turning, self.riccati_residual, self.vertices]
        return all(np.isfinite(v) for v in scalars) and all(np.all(np.isfinite(a)) for a in arrays)

    def to_dict(self) -> dict:
        """The JSON form of `dlac solve --json` (scalars and vertices)."""
        return {
            "n": self.n, "delta": self.delta, "z": self.z if self.z is None or 0 < self.z < math.inf else None,
            "log_z": self.log_z, "z_note": self.z_note, "beta": self.beta,
            "ratio": self.ratio, "kappa": self.kappa, "energy": self.energy, "energy_direct": self.energy_direct,
            "status": self.status, "two_sided": self.two_sided, "kappa_r": self.kappa_r, "delta_r": self.delta_r,
            "z_r": self.z_r, "vertices": self.vertices.tolist(),
        }


@dataclass(frozen=True)
class Rejected:
    """A candidate that gave no curve.

    Attributes
    ----------
    status : the named reason: "no_root" (no root of (80)/(72)), "z_nonpositive" (z <= 0 from
        (79)), "violates_83" / "violates_84" (outside Lemma 7.1 (85), when not solved),
        "kappa_nonpositive" ((82) gives kappa <= 0), "n_equals_N_over_2" ((82) undefined),
        "q0_nonpositive" (q_0 <= 0 from (71)), "non_finite" (an overflow).
    n : S: the candidate inflection edge; None for C.
    delta : the root of (80) that was rejected, if there was one.
    """
    status: str
    n: int | None = None
    delta: float | None = None


@dataclass
class Family:
    """Every dLAC solving one G1 problem, the rejected candidates and the chosen member.

    Attributes
    ----------
    problem : the explorer.G1Problem (world frame).
    frame : its paper frame (explorer.model.problem.Frame): l = |end - start|, the normalised
        tangents, the mirror; `shape` is frame.shape.
    solutions : the members (explorer.Solution): S by n, then by root; C every root of (72).
    rejected : the candidates that gave no curve (explorer.Rejected), each with its reason.
    choice : index into `solutions` of the chosen member (None: none chosen); `chosen` is it.
    criterion : the choice criterion: "energy" (minimum (87)/(89), end of Sec. 7.2, over the paper's
        members and the two-sided one, (110)), "limit" (nearest the smooth LAC of the same data) or
        "two_sided" (the two-sided S-dLAC (112) where there is one, docs/two_sided_s.md).
    n_range : S: Lemma 7.1's range (85) of n, (lo, hi); None for C.
    bound_86 : S: the bound (86) on N; None for C.
    notes : remarks, e.g. why a criterion chose nothing or a root count other than one.
    no_choice : why the criterion chose no feasible member (e.g. "limit" without a smooth LAC);
        reason() returns it.
    """
    problem: G1Problem
    frame: Frame
    solutions: list[Solution]
    rejected: list[Rejected]
    choice: int | None = None
    criterion: str = "energy"
    n_range: tuple[float, float] | None = None
    bound_86: float | None = None
    notes: list[str] = field(default_factory=list)
    no_choice: str | None = None

    @property
    def shape(self) -> str:
        """The shape class of the G1 data, "C" or "S" (explorer.model.problem.Frame)."""
        return self.frame.shape

    @property
    def chosen(self) -> Solution | None:
        """The chosen member (None when the criterion chose none)."""
        return None if self.choice is None else self.solutions[self.choice]

    def status_counts(self) -> dict[str, int]:
        """How many members and rejected candidates have each status."""
        counts: dict[str, int] = {}
        for s in self.solutions:
            counts[s.status] = counts.get(s.status, 0) + 1
        for r in self.rejected:
            counts[r.status] = counts.get(r.status, 0) + 1
        return counts

    def reason(self) -> str | None:
        """Why the family has no chosen member (None when it has one): it has no feasible member
        (the statuses say why), or the criterion chose none of them (`no_choice`, what
        `dlac solve` names too)."""
        if self.choice is not None:
            return None
        if any(s.status == "ok" for s in self.solutions):
            return self.no_choice or f"criterion {self.criterion!r} chose no member"
        if any(r.status == "straight_segment" for r in self.rejected):
            return STRAIGHT
        counts = ", ".join(f"{v} {k}" for k, v in sorted(self.status_counts().items()))
        pb = self.problem
        if self.shape == "S":
            lo, hi = self.n_range
            msg = (f"no feasible S-shaped dLAC for N = {pb.N}, alpha = {alpha_text(pb.alpha)}: "
                   f"Lemma 7.1 (85) allows {lo:.3f} <= n <= {hi:.3f}")
            if self.frame.theta0 == self.frame.theta1:
                msg += "; theta0 = theta1 makes kappa (82) vanish for every n != N/2"
            elif self.bound_86 is not None and pb.N < self.bound_86:
                msg += f"; (86) needs N >= {self.bound_86:.2f}"
            if 0 <= pb.alpha <= 1:
                msg += "; the two-sided S-dLAC (docs/two_sided_s.md) needs alpha < 0 or alpha > 1"
            return msg + (f" (candidates: {counts})" if counts else "")
        msg = f"no C-shaped dLAC for N = {pb.N}, alpha = {alpha_text(pb.alpha)} ({counts or 'no root of (72)'})"
        if self.frame.theta0 == 0.0 or self.frame.theta1 == 0.0:
            msg += ("; a tangent lies along the chord: a curve without inflection cannot start or end "
                    "that way, and an S-shaped one needs both tangents on one side of the chord")
        return msg

    def _repr_svg_(self) -> str:
        """What a notebook shows: every member, the end tangents and the chosen dLAC bold
        (explorer.model.drawing.family_shapes)."""
        from .drawing import family_shapes, notebook_svg
        pb = self.problem
        title = f"{pb.name + ': ' if pb.name else ''}{self.shape}-shaped dLAC family, N = {pb.N}, alpha = {alpha_text(pb.alpha)}"
        return notebook_svg(family_shapes(self), title)

    def to_dict(self) -> dict:
        """The JSON form of `dlac solve --json`: the members, the choice, the rejected, the reason."""
        return {
            "shape": self.shape, "alpha": self.problem.alpha, "N": self.problem.N,
            "name": self.problem.name or None,
            "solutions": [s.to_dict() for s in self.solutions],
            "choice": self.choice,
            "criterion": self.criterion,
            "rejected": [{"n": r.n, "delta": r.delta, "status": r.status} for r in self.rejected],
            "reason": self.reason(),
            "lemma71_range": list(self.n_range) if self.n_range else None,
            "bound_86": self.bound_86 if self.bound_86 is None or self.bound_86 < float("inf") else None,
            "notes": self.notes,
        }
