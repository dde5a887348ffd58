"""The two-sided S-dLAC in the batch (docs/two_sided_s.md (97)-(118)): rows and members.

    two_sided_rows(problems, frames, rows) -> row columns      the (112) member of each problem
    inflecting(problems, frames, c_rows) -> bool per c_row      C data whose smooth LAC inflects (116)
    solution(fr, pb, n, theta_i, dbar, status) -> Solution      one member in full (the API's families)

With two_sided="auto" or "always" (the API, the sweep; the default "never" is the paper's rows
only, what explorer.spline uses) solve_batch gives every S problem of alpha < 0 or alpha > 1
(where the smooth S-LAC (76) and the offset rule (109)/(109') exist; has_smooth_s, all of it:
near 0 and 1 by docs/two_sided_s.md (119)-(128)) one two-sided row beside the paper's rows, and every C problem whose data
inflect (116) one too (its C rows get status `inflecting`).  The rows are computed on the host in
numpy for every backend (explorer.theory.two_sided_batch), so every backend agrees on them by
construction.  The paper's rows are unchanged; the minimum-energy choice runs over the paper's
ok members and the two-sided one (docs/two_sided_s.md (117): (110) is (89) per branch).  The
window of n: (113).
"""
from __future__ import annotations

import math

import numpy as np

from kernels.status import STATUS

from ..model import forms
from ..model.family import Rejected, Solution, z_value
from ..model.problem import Frame, Frames, G1Problem, frames_of, representable
from ..model.problems import Problems
from ..theory import two_sided_batch
from ..theory.inflecting import has_smooth_s, inflects
from ..theory.two_sided import _sides, mean_offset
from .batch import SHAPE_S

ORDER = 1 << 40            # the two-sided row's order: after every paper row of its problem (n x SLOTS + slot)


def smooth_s_rows(problems: Problems, s_rows: np.ndarray) -> np.ndarray:
    """The S problems s_rows that get a two-sided row: has_smooth_s(alpha)."""
    return s_rows[has_smooth_s(problems.alpha[s_rows])]


def inflecting(problems: Problems, frames: Frames, c_rows: np.ndarray) -> np.ndarray:
    """(116) for the C problems c_rows (chord frame)."""
    if not len(c_rows):
        return np.zeros(0, bool)
    return inflects(frames.theta0[c_rows], frames.theta1[c_rows], problems.alpha[c_rows])


def direct_energy(N: int, n, delta_l, delta_r) -> np.ndarray:
    """(87) summed with each branch's own lambda (92) (Remark 7.3): the direct sum of (110),
    members of one N (arrays n, delta_L, delta_R).  By (97) and (103)/(104), q_k^a / z_L^a is
    n - k + delta_L left of the edge and (delta_L / delta_R)(k - n + delta_R) right of it (linear
    in k, no power); on an edge of branch s q^a changes by its constant step d_s, so the lambda
    term lambda_s q_first^a q_last^a / (q_k^a q_{k+1}^a) is d_s^2 / (q_k^a q_{k+1}^a)."""
    k = np.arange(N + 1, dtype=float)[None, :]
    nn, dl, dr = (np.asarray(v, float)[:, None] for v in (n, delta_l, delta_r))
    with np.errstate(all="ignore"):
        Q = np.where(k <= nn, nn - k + dl, dl / dr * (k - nn + dr))
        d = np.diff(Q, axis=1)
        return np.sum(Q[:, 1:] / Q[:, :-1] + Q[:, :-1] / Q[:, 1:] + d * d / (Q[:, :-1] * Q[:, 1:]), axis=1)


def two_sided_rows(problems: Problems, frames: Frames, rows: np.ndarray) -> dict:
    """One row per problem of `rows` that has a (112) member: shape S, two_sided 1, n, delta =
    delta_L, kappa = kappa_L, z = z_L and q0 on the unit chord (solve_batch scales them),
    kappa_r, delta_r, energy (110), its direct sum, excess (110) - 2N, status ok, or non_finite
    where a segment is below MIN_SEGMENT of the chord."""
    rows = np.asarray(rows, np.int64)
    m = two_sided_batch.chosen_members(frames.theta0[rows], frames.theta1[rows], problems.N[rows],
                                       problems.alpha[rows])
    f = np.flatnonzero(m["found"])
    pr = rows[f]
    N = problems.N[pr]
    e_dir = np.full(len(f), np.nan)
    for Nv in np.unique(N):
        g = np.flatnonzero(N == Nv)
        e_dir[g] = direct_energy(int(Nv), m["n"][f][g], m["delta_l"][f][g], m["delta_r"][f][g])
    with np.errstate(invalid="ignore"):
        fine = (m["qmin"][f] >= forms.MIN_SEGMENT) & np.isfinite(e_dir) & np.isfinite(m["energy"][f]) & np.isfinite(m["log_zl"][f])
        status = np.where(fine, STATUS["ok"], STATUS["non_finite"])
    col = lambda k: np.asarray(m[k][f], np.float64)  # noqa: E731
    return dict(problem=pr, order=np.full(len(f), ORDER, np.int64), shape=np.full(len(f), SHAPE_S, np.int64),
                n=m["n"][f].astype(np.int64), delta=col("delta_l"), z=col("z_l"), q0=col("q0"), kappa=col("kappa_l"),
                kappa_r=col("kappa_r"), delta_r=col("delta_r"), energy=col("energy"), energy_direct=e_dir,
                excess=col("excess"), status=status.astype(np.int64), two_sided=np.ones(len(f), np.int64),
                chosen=np.zeros(len(f), bool))


def may_win(problems: Problems, rows: np.ndarray, S: dict) -> np.ndarray:
    """The S problems `rows` whose two-sided row (117) could take (keep_least_energy): those
    without an ok paper row S whose choice key lies below the floor (180) of every two-sided
    member's (110) - 2N.  The others' rows would be dropped by keep_least_energy, so they are not
    solved (the result is the same; at delta* of alpha = -2/3 the floor is 19.7, the paper's
    members of a drag in `dlac view` lie near 1e-2)."""
    rows = np.asarray(rows, np.int64)
    if not len(rows):
        return rows
    best = np.full(len(problems), np.inf)
    ok = S["status"] == STATUS["ok"]
    np.minimum.at(best, S["problem"][ok], forms.choice_key(S["excess"][ok], S["energy"][ok]))
    floor = two_sided_batch.excess_floor(problems.N[rows], problems.alpha[rows])
    return rows[~(best[rows] < floor)]


def keep_least_energy(T: dict, S: dict, num_problems: int) -> dict:
    """The two-sided rows T that have less energy than every ok paper row S of their problem
    (compared as energy - 2N, reference.choice_key), or whose problem has none: where the
    minimum-energy choice takes them (solve_batch's two_sided="auto")."""
    best = np.full(num_problems, np.inf)
    ok = S["status"] == STATUS["ok"]
    np.minimum.at(best, S["problem"][ok], forms.choice_key(S["excess"][ok], S["energy"][ok]))
    keep = forms.choice_key(T["excess"], T["energy"]) < best[T["problem"]]
    return {k: v[keep] for k, v in T.items()}


def solution(fr: Frame, pb: G1Problem, n: int, theta_i: float, dbar: float, status: str) -> Solution | Rejected:
    """The two-sided member (n, theta_I, delta_bar) in full, vertices in the world frame: q_k (97),
    phi_k (98), z_L (107); curvature of Remark 5.1 per side, 0 on the inflection edge."""
    N, a = pb.N, pb.a
    p = forms.p_of(a)
    w, phi, kl, kr, dl, dr, zr, M = (v[0] for v in _sides(fr.theta0, fr.theta1, p, N, n, np.array([theta_i]), dbar))
    with np.errstate(all="ignore"):
        G = float(np.dot(w, np.cos(phi)))                                  # (107): e^M / z_L, (124)
        q1 = w / G
    if not (G > 0 and np.all(np.isfinite(q1)) and np.min(q1) >= forms.MIN_SEGMENT):
        return Rejected("non_finite", int(n), float(dl))
    pts = forms.polyline(q1, phi)
    q, vertices = q1 * fr.ell, fr.to_world(pts)
    if not representable(q, vertices):
        return Rejected("non_finite", int(n), float(dl))
    k = np.arange(N + 1)
    side = np.sign(k - n).astype(float)
    kap = np.where(k < n, kl, kr)
    e_dir = float(direct_energy(N, [n], [dl], [dr])[0])
    log_z = math.log(fr.ell) - float(M) - math.log(G)                      # z_L = ell e^(-M) / G (124)
    with np.errstate(all="ignore"):
        zv, z_note = z_value(float(np.exp(log_z)), log_z)
        z_r = float(zr * fr.ell / G) if M == 0 else float(np.exp(log_z + (1 + p) * math.log(kr / kl)))
        Q = q1 ** a
        return Solution(
            shape="S", status=status, n=int(n), delta=float(dl), z=zv, z_note=z_note, beta=None,
            log_z=log_z, kappa=float(kl), energy=float(two_sided_batch.energy(n, N, dl, dr)),
            energy_direct=e_dir, lam=float((Q[1] - Q[0]) ** 2 / (Q[0] * Q[n])),
            q=q, u=q[1:] / q[:-1], curvature=side * fr.sign * (2.0 / q) * np.tan(kap / 2),
            turning=np.where(k[1:] <= n, -kl, kr) * fr.sign, riccati_residual=forms.riccati_residual_from_q(q1, a, n),
            endpoint_error=float(np.hypot(pts[-1, 0] - 1.0, pts[-1, 1])) * fr.ell, vertices=vertices,
            two_sided=True, kappa_r=float(kr), delta_r=float(dr), z_r=z_r, theta_i=float(theta_i),
        )


def solved_frames(x0, y0, t0, x1, y1, t1, N, n, reverse):
    """The problems span_members solves (world-frame arrays, N, n and reverse broadcast to them):
    (N, n, reverse, the chord frames of the solved problems, their edge).  reverse: from the end
    point with the tangents turned by pi, at edge N - n."""
    x0, y0, t0, x1, y1, t1 = (np.atleast_1d(np.asarray(v, np.float64)) for v in (x0, y0, t0, x1, y1, t1))
    P = len(x0)
    N = np.broadcast_to(np.asarray(N, np.int64), (P,))
    n = np.broadcast_to(np.asarray(n, np.int64), (P,))
    rev = np.broadcast_to(np.asarray(reverse, bool), (P,))
    fr = frames_of(np.where(rev, x1, x0), np.where(rev, y1, y0), np.where(rev, t1 + math.pi, t0),
                   np.where(rev, x0, x1), np.where(rev, y0, y1), np.where(rev, t0 + math.pi, t1))
    return N, n, rev, fr, np.where(rev, N - n, n)


def forward_ends(m, mirror, ell, N, ns, rev):
    """The forward curve's end quantities of solved two-sided members m (two_sided_batch's
    columns q0, qN, kappa_l, kappa_r, delta_l, delta_r; chord frames' mirror and ell; edge ns of
    N): (both end curvatures finite, dict c0, c1 (Remark 5.1, world, counter-clockwise positive),
    u0, u1 (docs/spline.md (141)), q0 (world)).  Reversed, the forward curve's first segment is
    the solved one's last, each turn of opposite sign."""
    sg = np.where(mirror, -1.0, 1.0)
    with np.errstate(all="ignore"):
        qs = m["q0"] * ell
        qe = m["qN"] * ell
        cs = -sg * 2.0 * np.tan(0.5 * m["kappa_l"]) / qs               # the solved curve's first segment
        ce = sg * 2.0 * np.tan(0.5 * m["kappa_r"]) / qe                # and its last, (97)/(98)
        us = (np.abs(ns - 1) + m["delta_l"]) / (ns + m["delta_l"])     # (q_1/q_0)^a on the left branch (97)
        ue = (np.abs(N - ns - 1) + m["delta_r"]) / (N - ns + m["delta_r"])
    return np.isfinite(cs) & np.isfinite(ce), dict(c0=np.where(rev, -ce, cs), c1=np.where(rev, -cs, ce),
                                                   u0=np.where(rev, ue, us), u1=np.where(rev, us, ue),
                                                   q0=np.where(rev, qe, qs))


def span_members(x0, y0, t0, x1, y1, t1, N, alpha, n, reverse) -> dict:
    """The two-sided member of G1 problems (world frame, arrays) at a given inflection edge n
    (segment n of the curve from (x0, y0) to (x1, y1), 1 <= n <= N - 1), for the spline's G2
    polish (docs/spline.md (145)-(149)).  reverse (bool per problem): solve the reversed problem
    (from the end point, tangents turned by pi) at edge N - n, whose chord frame has the
    inflection near the other end: in the chord frame (after the mirror) a two-sided member
    turns clockwise first, (98), so C data inflect near their end only; reversed, near their
    start (146).  Columns: found; excess ((110) - 2N), energy; c0, c1 (Remark 5.1, on the first
    and last segment of the forward curve, world, counter-clockwise positive); u0, u1 (docs/
    spline.md (141): (q_1/q_0)^a, (q_(N-1)/q_N)^a of the forward curve); q0 (world); and the
    solved member's theta_i, kappa_l, kappa_r, delta_l, delta_r, z_l, z_r (unit chord), n_solved."""
    N, n, rev, fr, ns = solved_frames(x0, y0, t0, x1, y1, t1, N, n, reverse)
    m = two_sided_batch.members_at(fr.theta0, fr.theta1, N, alpha, ns)
    finite, ends = forward_ends(m, fr.mirror, fr.ell, N, ns, rev)
    found = m["found"] & finite & (m["qmin"] >= forms.MIN_SEGMENT)
    out = dict(found=found, excess=m["excess"], energy=m["energy"], **ends, n_solved=ns, reverse=rev.copy())
    for k in ("theta_i", "kappa_l", "kappa_r", "delta_l", "delta_r", "z_l", "z_r"):
        out[k] = m[k]
    return out


def span_solution(x0, y0, t0, x1, y1, t1, N: int, alpha: float, n: int, reverse: bool) -> Solution | Rejected:
    """span_members' member in full (world frame, forward order): the Solution of solution() for
    the solved problem, reversed back where `reverse` (segments, vertices and curvature in the
    forward order; n the forward edge; kappa / delta / z the forward curve's first branch)."""
    import dataclasses
    m = span_members([x0], [y0], [t0], [x1], [y1], [t1], N, alpha, n, [reverse])
    if not m["found"][0]:
        return Rejected("no_root", int(n), float("nan"))
    args = (x1, y1, t1 + math.pi, x0, y0, t0 + math.pi) if reverse else (x0, y0, t0, x1, y1, t1)
    pb = G1Problem(*(float(v) for v in args), alpha=float(alpha), N=int(N))
    sol = solution(pb.frame(), pb, int(m["n_solved"][0]), float(m["theta_i"][0]), mean_offset(float(alpha), int(N)), "ok")
    if not reverse or isinstance(sol, Rejected):
        return sol
    q = sol.q[::-1].copy()
    return dataclasses.replace(
        sol, n=int(N) - sol.n, q=q, u=q[1:] / q[:-1], curvature=-sol.curvature[::-1], turning=-sol.turning[::-1],
        vertices=sol.vertices[::-1].copy(), kappa=sol.kappa_r, kappa_r=sol.kappa, delta=sol.delta_r,
        delta_r=sol.delta, z=sol.z_r, z_r=sol.z)
