"""The G2 polish: the joints' curvature jumps, and the natural ends' conditions, driven to zero.

After the search (which weighs the jumps by w, explorer.splines.search) the tangents are moved
by Newton's method on the equations (docs/spline.md (140)-(144))

    F_j(phi) = L (c0_(j) - c1_(j-1)) = 0             every joint j            (140)
    F_s(phi) = (3 - u0) / 2 = 0                      a natural start          (142)
    F_e(phi) = (3 - u1) / 2 = 0                      a natural end            (143)

with u0 = (q_1 / q_0)^a of the first span and u1 = (q_(N-1) / q_N)^a of the last
(explorer.splines.spans.end_ratios).  Clamped ends are fixed tangents; with natural or clamped
ends the system is square (one equation a free tangent), with a free end it has fewer equations
than unknowns and each step is the least-norm one (144), so the tangents move as little as G2
needs and the energy stays at the search's minimum to second order.  Every span's residual
inputs at its pair and its four neighbours (step eps: central differences, one-sided beside a
branch's edge) are one batch with the line
search's trials (t = 1, 1/4, ..., 1/1024): one solve_batch call an iteration.

Where the paper's members reach no G2 state (S spans on their branch's edge, data that inflect
next to a point), `inflecting` runs the polish again with some spans two-sided S-dLACs
(docs/two_sided_s.md (97)-(112)) at a held inflection edge n, solved on the host
(explorer.pipeline.twosided.span_members): the S spans and one span beside every joint whose
curvatures change sign (148), forward or reversed (146); their end curvatures (145) are smooth
in the tangents at fixed n (147), so the same Newton step applies; n follows (112) at the
polished tangents (149).  docs/spline.md (145)-(151).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..model.problem import wrap_angles
from .spans import solve_coded, solve_flat

STEPS = 0.25 ** np.arange(6)
STALL = 4                   # a start stops after this many iterations in a row that cut |F| by < 10 %
STENCIL = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def _diff(T, ok, p: int, m: int, eps: float) -> np.ndarray:
    """d/dx at column 0 from columns p (+eps) and m (-eps): central where both are feasible,
    one-sided where one is (a span at the edge of its branch), nan where neither."""
    with np.errstate(invalid="ignore"):
        central = (T[:, p] - T[:, m]) / (2 * eps)
        fwd = (T[:, p] - T[:, 0]) / eps
        bwd = (T[:, 0] - T[:, m]) / eps
    return np.where(ok[:, p] & ok[:, m], central, np.where(ok[:, p], fwd, np.where(ok[:, m], bwd, np.nan)))


class State:
    """F and its Jacobian (sparse, equations x points) at one set of tangents."""

    def __init__(self, spec, phi, vals, eps: float, ends: tuple):
        ex, c0, c1, u0, u1 = vals                       # each (K, 5): the stencil's columns
        K = spec.span_count
        s0, s1 = spec.span_points()
        L = float(np.mean(spec.chords()))
        self.phi = phi
        j = np.arange(spec.point_count) if spec.closed else np.arange(1, spec.point_count - 1)
        into, out = (j - 1) % K, j % K
        ok = np.isfinite(ex)
        d = lambda T: (_diff(T, ok, 1, 2, eps), _diff(T, ok, 3, 4, eps))  # noqa: E731
        self.finite = bool(np.all(ok[:, 0]))
        (c0a, c0b), (c1a, c1b) = d(c0), d(c1)
        F = [L * (c0[out, 0] - c1[into, 0])]
        rows = np.arange(len(j))
        R = [rows, rows, rows]
        C = [s0[into], j, s1[out]]
        V = [-L * c1a[into], L * (c0a[out] - c1b[into]), L * c0b[out]]
        m = len(j)
        if not spec.closed:
            if ends[0] == "natural":
                (ua, ub) = d(u0)
                F.append([(3.0 - u0[0, 0]) / 2.0])
                R += [[m], [m]]
                C += [[s0[0]], [s1[0]]]
                V += [[-ua[0] / 2.0], [-ub[0] / 2.0]]
                m += 1
            if ends[1] == "natural":
                (ua, ub) = d(u1)
                F.append([(3.0 - u1[-1, 0]) / 2.0])
                R += [[m], [m]]
                C += [[s0[-1]], [s1[-1]]]
                V += [[-ua[-1] / 2.0], [-ub[-1] / 2.0]]
                m += 1
        self.F = np.concatenate([np.asarray(f, float) for f in F])
        self._coo = (np.concatenate([np.asarray(v, float) for v in V]),
                     (np.concatenate([np.asarray(r) for r in R]), np.concatenate([np.asarray(c) for c in C])))
        self._shape = (m, spec.point_count)
        self._jac = None
        good = self.finite and np.all(np.isfinite(self.F)) and np.all(np.isfinite(self._coo[0]))
        self.norm = float(np.linalg.norm(self.F)) if good else math.inf
        self.energy = float(np.sum(ex[:, 0]))

    @property
    def jac(self):
        """dF/dphi, sparse; built where a step is taken (most trial states only give |F|)."""
        if self._jac is None:
            self._jac = sp.csr_matrix(self._coo, shape=self._shape)
        return self._jac


TWO = 1 << 61               # a branch code at or above it: a two-sided S member, TWO + (reverse << 20) + n (145)


def two_code(n: int, reverse: bool) -> int:
    """The branch code of the two-sided S member at inflection edge n (reverse: solved from the
    end point, (146))."""
    return TWO + (int(bool(reverse)) << 20) + int(n)


def two_parts(code):
    """(n, reverse) of two-sided codes."""
    code = np.asarray(code, np.int64)
    return code & ((1 << 20) - 1), ((code >> 20) & 1).astype(bool)


def _two_sided(spec, span, a, b, want, near=None):
    """The two-sided members of the flat problems (span, a, b) on codes want (>= TWO), host side:
    (excess, c0, c1, u0, u1, theta_I), excess inf where there is none.  near: the roots theta_I of
    members at nearby tangents, followed by the secant method (explorer.splines.twolocal, (175))
    where finite; the problems it does not converge on are solved in full."""
    from ..pipeline.twosided import span_members
    s0, s1 = spec.span_points()
    P = spec.points
    n, rev = two_parts(want)
    args = lambda i: (P[s0[span[i]], 0], P[s0[span[i]], 1], a[i], P[s1[span[i]], 0], P[s1[span[i]], 1], b[i],  # noqa: E731
                      spec.N[span[i]], spec.alpha, n[i], rev[i])
    L = len(span)
    f, ex, c0, c1, u0, u1 = np.zeros(L, bool), np.full(L, np.nan), np.zeros(L), np.zeros(L), np.full(L, np.nan), \
        np.full(L, np.nan)
    ti = np.full(L, np.nan)
    full = np.arange(L)
    if near is not None:
        from .twolocal import near_members
        idx = np.flatnonzero(np.isfinite(near))
        m = near_members(*args(idx), near[idx])
        got = idx[m["found"]]
        k = m["found"]
        f[got], ex[got], c0[got], c1[got], u0[got], u1[got] = True, m["excess"][k], m["c0"][k], m["c1"][k], \
            m["u0"][k], m["u1"][k]
        full = np.flatnonzero(~f)
    if len(full):
        m = span_members(*args(full))
        f[full], ex[full], c0[full], c1[full], u0[full], u1[full] = m["found"], m["excess"], m["c0"], m["c1"], \
            m["u0"], m["u1"]
        ti[full] = m["theta_i"]
    return (np.where(f, np.maximum(ex, 0.0), np.inf), np.where(f, c0, 0.0), np.where(f, c1, 0.0),
            np.where(f, u0, np.nan), np.where(f, u1, np.nan), np.where(f, ti, np.nan))


def _two_followed(spec, span, a, b, want, near, S: int):
    """(179): groups of S flat problems (a two-sided centre and its stencil) on codes want, every
    root followed by the secant from near (a root of the last iteration's state, one a problem):
    (found, excess, c0, c1, u0, u1, theta_I) as _two_sided's columns, found False where the
    caller must solve it as before (explorer.splines.twolocal.near_members with group = S)."""
    from .twolocal import near_members
    s0, s1 = spec.span_points()
    P = spec.points
    n, rev = two_parts(want)
    m = near_members(P[s0[span], 0], P[s0[span], 1], a, P[s1[span], 0], P[s1[span], 1], b, spec.N[span], spec.alpha,
                     n, rev, near, group=S)
    f = m["found"]
    return (f, np.where(f, np.maximum(m["excess"], 0.0), np.inf), np.where(f, m["c0"], 0.0), np.where(f, m["c1"], 0.0),
            np.where(f, m["u0"], np.nan), np.where(f, m["u1"], np.nan), np.where(f, m["theta_i"], np.nan))


def span_values(spec, be, phis: np.ndarray, eps: float, codes=None, stencil: np.ndarray = STENCIL,
                host_only: bool = False, near=None, roots: dict | None = None):
    """Every span of T sets of tangents (phis (T, P)) at its pair and the offsets eps x stencil
    (S, 2) of (start, end) tangent, one batch: ([excess, c0, c1, u0, u1] each (T, K, S), branch
    codes (T, K, S), problems).  codes: as `probe`.  host_only (with codes): the two-sided spans
    alone, no batch (the others' columns inf / 0 / nan, codes -1).  near: (T, K) roots theta_I of
    the two-sided spans at nearby tangents (nan: none), followed by the secant where they are
    members_at's (179); roots: a dict, given, gets "theta_i" (T, K), the centres' roots."""
    T, K = len(phis), spec.span_count
    s0, s1 = spec.span_points()
    t0 = phis[:, s0][:, :, None] + eps * stencil[None, None, :, 0]
    t1 = phis[:, s1][:, :, None] + eps * stencil[None, None, :, 1]
    span = np.broadcast_to(np.arange(K)[None, :, None], t0.shape).ravel()
    a, b = wrap_angles(t0.ravel()), wrap_angles(t1.ravel())
    if codes is None:
        ex, c0, c1, _, code, u0, u1 = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, span, a, b, be, ratios=True)
    else:
        want = np.broadcast_to(np.asarray(codes, np.int64)[:, :, None], t0.shape).ravel()
        two = want >= TWO
        ex, c0, c1 = np.full(len(span), np.inf), np.zeros(len(span)), np.zeros(len(span))
        u0, u1 = np.full(len(span), np.nan), np.full(len(span), np.nan)
        code = np.where(two, want, -1)
        pp = np.flatnonzero(~two)
        if len(pp) and not host_only:
            got = solve_coded(spec.points, s0, s1, spec.N, spec.alpha, span[pp], a[pp], b[pp], be, want[pp])
            ex[pp], c0[pp], c1[pp], code[pp], u0[pp], u1[pp] = got[0], got[1], got[2], got[4], got[5], got[6]
        S = len(stencil)
        root = np.full(len(span) // S, np.nan)
        rest = two.copy()                                               # the two-sided problems still to solve
        if near is not None:                                            # (179): centre and stencil from near
            guess = np.asarray(near, float).ravel()
            gi = np.flatnonzero(two[::S])
            gi = gi[np.isfinite(guess[gi])]
            if len(gi):
                idx = (gi[:, None] * S + np.arange(S)[None]).ravel()
                f, e_, k0, k1, v0, v1, th = _two_followed(spec, span[idx], a[idx], b[idx], want[idx],
                                                          np.repeat(guess[gi], S), S)
                got = idx[f]
                ex[got], c0[got], c1[got], u0[got], u1[got] = e_[f], k0[f], k1[f], v0[f], v1[f]
                code[got] = want[got]
                fc = f[::S]
                root[gi[fc]] = th[::S][fc]
                rest[got] = False
                rest[idx[~np.repeat(fc, S)]] = True                    # a centre not followed: its group as before
        tt = np.flatnonzero(rest & (np.arange(len(span)) % S == 0))     # the centres: in full
        if len(tt):
            ex[tt], c0[tt], c1[tt], u0[tt], u1[tt], ti = _two_sided(spec, span[tt], a[tt], b[tt], want[tt])
            code[tt] = np.where(np.isfinite(ex[tt]), want[tt], -1)
            root[tt // S] = ti
        tt = np.flatnonzero(rest & (np.arange(len(span)) % S != 0))     # the stencil: from its centre's root (175)
        if len(tt):
            ex[tt], c0[tt], c1[tt], u0[tt], u1[tt], _ = _two_sided(spec, span[tt], a[tt], b[tt], want[tt],
                                                                   near=root[tt // S])
            code[tt] = np.where(np.isfinite(ex[tt]), want[tt], -1)
        if roots is not None:
            roots["theta_i"] = root.reshape(T, K)
    S = len(stencil)
    vals = [v.reshape(T, K, S) for v in (ex, c0, c1, u0, u1)]
    return vals, code.reshape(T, K, S), int(np.count_nonzero(two)) if host_only else len(span)


def probe(spec, be, phis: np.ndarray, eps: float, ends: tuple, codes=None):
    """The States of T sets of tangents (phis (T, P)), one batch; (states, problems).  codes:
    (T, K) each span's branch (explorer.splines.spans.solve_coded; -1: the chosen member; >= TWO:
    the two-sided S member at that edge, solved on the host, (145)), None: the chosen members."""
    vals, code, solved = span_values(spec, be, phis, eps, codes)
    states = [State(spec, phis[t], [v[t] for v in vals], eps, ends) for t in range(len(phis))]
    for t, st in enumerate(states):
        st.codes = code[t, :, 0]
        st.c0, st.c1 = vals[1][t, :, 0], vals[2][t, :, 0]
    return states, solved


def _step(st, fi: np.ndarray, max_step: float):
    """Newton's step for the free tangents fi: J dx = -F, least norm (144) where J is wide."""
    A = st.jac[:, fi]
    try:
        if A.shape[0] == A.shape[1]:
            dx = -spsolve(A.tocsc(), st.F)
        else:
            AAt = (A @ A.T).tocsc()
            dx = -(A.T @ spsolve(AAt + 1e-14 * sp.identity(AAt.shape[0], format="csc"), st.F))
    except (RuntimeError, ValueError):
        return None
    dx = np.asarray(dx, float).ravel()
    if not np.all(np.isfinite(dx)):
        return None
    size = float(np.max(np.abs(dx), initial=0.0))
    if size > max_step:
        dx *= max_step / size
    step = np.zeros_like(st.phi)
    step[fi] = dx
    return step


def polish(spec, be, phis: np.ndarray, ends: tuple = ("free", "free"), *, codes=None, tol: float = 1e-12,
           eps: float = 1e-7, max_iter: int = 30, max_step: float = 0.2):
    """Newton on F = 0 from T starts at once (phis (T, P), codes (T, K) or None); returns the
    final States (one a start: .phi, .norm = |F|_2, .energy, .codes) and the problems solved.

    Each iteration is one batch: every live start's trials phi + t dx (t in STEPS) with their
    stencils; a start takes its trial of least |F| and stops when |F| <= tol, when none lowers
    it, or after STALL iterations in a row that each cut |F| by less than a tenth."""
    phis = np.atleast_2d(np.asarray(phis, float))
    T, K = phis.shape[0], spec.span_count
    cd = None if codes is None else np.broadcast_to(np.asarray(codes, np.int64), (T, K))
    free = np.ones(spec.point_count, bool)
    free[list(spec.fixed)] = False
    fi = np.flatnonzero(free)
    states, solved = probe(spec, be, phis, eps, ends, cd)
    live = [t for t in range(T) if math.isfinite(states[t].norm) and len(fi)]
    slow = np.zeros(T, np.int64)             # iterations in a row that cut |F| by less than 1/10
    for _ in range(max_iter):
        steps = {}
        for t in live:
            if states[t].norm > tol:
                step = _step(states[t], fi, max_step)
                if step is not None:
                    steps[t] = step
        if not steps:
            break
        who = list(steps)
        trial_phi = np.concatenate([states[t].phi[None] + STEPS[:, None] * steps[t][None] for t in who])
        trial_codes = None if cd is None else np.repeat(cd[who], len(STEPS), axis=0)
        trials, n = probe(spec, be, trial_phi, eps, ends, trial_codes)
        solved += n
        live = []
        for i, t in enumerate(who):
            mine = trials[i * len(STEPS):(i + 1) * len(STEPS)]
            k = int(np.argmin([m.norm for m in mine]))
            if mine[k].norm < states[t].norm:
                slow[t] = slow[t] + 1 if mine[k].norm > 0.9 * states[t].norm else 0
                states[t] = mine[k]
                if slow[t] < STALL:           # Newton on a smooth branch cuts |F| far faster
                    live.append(t)
    return states, solved


def alternatives(spec, st, shifts=(-2, -1, 1, 2)) -> np.ndarray:
    """Branch codes to start the polish from: the state's own, and for each S span the same with
    its inflection edge n moved by each of `shifts` (another member of the span's family, where
    the minimum-energy one leaves no G2 solution nearby).  (T, K)."""
    from ..pipeline.solve import SHAPE_S
    base = np.asarray(st.codes, np.int64)
    out = [base]
    for j in range(spec.span_count):
        c = int(base[j])
        if c < 0 or (c >> 40) != SHAPE_S:
            continue
        n = (c >> 20) & ((1 << 20) - 1)
        for d in shifts:
            if 0 <= n + d <= int(spec.N[j]):
                alt = base.copy()
                alt[j] = (((c >> 40) << 20) + n + d) << 20         # root rank 0 of that n
                out.append(alt)
    return np.array(out)


def starts(spec, phi: np.ndarray) -> np.ndarray:
    """The polish's starts: the search's tangents and, for each natural end, the same with that
    end's tangent mirrored from its neighbour's about the end chord (a circular end span: a C
    member, the only kind whose end can be natural, (141))."""
    out = [phi]
    if spec.closed or "natural" not in spec.ends:
        return np.array(out)
    alt = phi.copy()
    P = spec.points
    for k, (i, j) in enumerate(((0, 1), (len(P) - 1, len(P) - 2))):
        if spec.ends[k] == "natural":
            d = P[j] - P[i] if k == 0 else P[i] - P[j]
            A = math.atan2(d[1], d[0])
            alt[i] = 2.0 * A - phi[j]
    return np.array(out + [wrap_angles(alt)])


SCATTER = (1e-3, 1e-2)      # radians: the spreads of the random starts (half the starts each)


def _attempt(spec, be, S: np.ndarray, tol: float):
    """Polish from the starts S, each on the branches of its members; (G2 states, all final
    states, problems)."""
    first, solved = probe(spec, be, S, 1e-7, spec.ends)
    ok = [i for i, st in enumerate(first) if math.isfinite(st.norm)]
    if not ok:
        return [], [], solved
    fin, n = polish(spec, be, S[ok], spec.ends, codes=np.array([first[i].codes for i in ok]), tol=tol)
    return [st for st in fin if st.norm <= tol], fin, solved + n


def stage(spec, be, phi: np.ndarray, tol: float, scatter: int = 0, two_sided: bool = True):
    """The polish after the search: (tangents, branch codes or None, |F|, problems, note).  From
    each start (`starts`; where none reaches G2, then `scatter` random starts near phi, seeded)
    the polish keeps every span on the branch (shape, n, root) of its member there; the start
    that reaches |F| <= tol with the least energy gives the spline's tangents and members.  Where
    the paper's members reach no G2 state, two_sided: the same with the spans that must inflect
    made two-sided S members (`inflecting`, docs/spline.md (145)-(151)); else the search's stand
    (the note says so)."""
    good, fin, solved = _attempt(spec, be, starts(spec, phi), tol)
    if not good and scatter:
        rng = np.random.default_rng(0)
        spread = np.repeat(SCATTER, -(-scatter // len(SCATTER)))[:scatter, None]
        S = wrap_angles(phi[None] + spread * rng.standard_normal((scatter, spec.point_count)))
        S[:, list(spec.fixed)] = phi[list(spec.fixed)]
        good, more, n = _attempt(spec, be, S, tol)
        fin, solved = fin + more, solved + n
    note = ""
    if not good and two_sided:
        from ..theory.inflecting import has_smooth_s
        if has_smooth_s(spec.alpha):
            good, more, n, note = inflecting(spec, be, phi, tol)
            fin, solved = fin + more, solved + n
        else:                   # no delta* (109)/(109'): no two-sided S-dLAC for 0 <= alpha <= 1
            note = f"; no two-sided S spans at alpha = {spec.alpha:g} (they need alpha < 0 or alpha > 1)"
    if good:
        best = min(good, key=lambda st: st.energy)
        k = np.flatnonzero(np.asarray(best.codes) >= TWO)
        if len(k):
            note = f", span{'s' if len(k) > 1 else ''} {', '.join(str(int(j)) for j in k)} two-sided S"
        return best.phi, best.codes, best.norm, solved, f"; G2 polish: |F| = {best.norm:.2g}{note}"
    least = min((st.norm for st in fin), default=math.inf)
    (st0,), n = probe(spec, be, phi[None], 1e-7, spec.ends)
    return phi, None, st0.norm, solved + n, (f"; G2 polish: not reached (|F| = {least:.2g} at best: a span's "
                                             f"branch ends before the joints match{note}), the search's tangents kept")


MAX_CONFIGS = 16            # two-sided configurations a start at most (the sign-change joints' choices)
EDGE_ROUNDS = 3             # re-polishes after moving a two-sided span's edge to (112)'s choice


def configurations(spec, st) -> list:
    """The spans to make two-sided at a state (docs/spline.md (147)): every S span (its paper
    member sits on its branch's edge, (150)), and at every joint whose two curvatures have
    opposite signs (the data inflect there, and a C span's end curvature cannot pass through
    zero) one of the two spans beside it, the one in (inflection near its end) or the one out
    (near its start, reversed).  A natural end's span stays a paper C member ((141): an S span's
    end is never natural).  A list of [(span, reverse), ...], at most MAX_CONFIGS."""
    import itertools
    from ..pipeline.solve import SHAPE_S
    K = spec.span_count
    keep = set()
    if not spec.closed:
        if spec.ends[0] == "natural":
            keep.add(0)
        if spec.ends[1] == "natural":
            keep.add(K - 1)
    fixed_s = [(j, False) for j in range(K) if st.codes[j] >= 0 and st.codes[j] < TWO
               and (st.codes[j] >> 40) == SHAPE_S and j not in keep]
    choices = []
    joints = range(spec.point_count) if spec.closed else range(1, spec.point_count - 1)
    taken = {j for j, _ in fixed_s}
    for p in joints:
        into, out = (p - 1) % K, p % K
        if st.c1[into] * st.c0[out] < 0 and not (into in taken or out in taken):
            opts = [(j, r) for j, r in ((into, False), (out, True)) if j not in keep]
            if opts:
                choices.append(opts)
    out = []
    for combo in itertools.product(*choices):
        spans = dict(fixed_s)
        for j, r in combo:
            spans.setdefault(j, r)
        out.append(sorted(spans.items()))
        if len(out) >= MAX_CONFIGS:
            break
    return [c for c in out if c]


def inflecting(spec, be, phi: np.ndarray, tol: float):
    """The polish with two-sided S spans (docs/spline.md (145)-(151)): from every start of
    `starts`, every configuration of `configurations`, each two-sided span at the edge (112)
    picks at the start (`edge_choice`); a G2 state whose edges (112) no longer picks is polished
    again with them (EDGE_ROUNDS times at most).  (G2 states, final states, problems, note)."""
    solved = 0
    S = starts(spec, phi)
    first, n = probe(spec, be, S, 1e-7, spec.ends)
    solved += n
    phis, codes = [], []
    for s_phi, st in zip(S, first):
        if not math.isfinite(st.energy):
            continue
        for conf in configurations(spec, st):
            c = np.array(st.codes, np.int64)
            for j, rev in conf:
                e, m = edge_choice(spec, s_phi, j, rev)
                solved += m
                if e is None:
                    break
                c[j] = two_code(e, rev)
            else:
                phis.append(s_phi)
                codes.append(c)
    if not phis:
        return [], [], solved, "; no two-sided configuration"
    fin, n = polish(spec, be, np.array(phis), spec.ends, codes=np.array(codes), tol=tol)
    solved += n
    good = [st for st in fin if st.norm <= tol]
    for _ in range(EDGE_ROUNDS):
        moved = []
        for st in good:
            c = np.array(st.codes, np.int64)
            for j in np.flatnonzero(c >= TWO):
                (e0,), (rev,) = two_parts([c[j]])
                e, m = edge_choice(spec, st.phi, int(j), bool(rev), around=int(e0))
                solved += m
                if e is not None and e != int(e0):
                    c[j] = two_code(e, bool(rev))
            if np.any(c != st.codes):
                moved.append((st, c))
        if not moved:
            break
        again, n = polish(spec, be, np.array([st.phi for st, _ in moved]), spec.ends,
                          codes=np.array([c for _, c in moved]), tol=tol)
        solved += n
        fin = fin + again
        for (old, _), new in zip(moved, again):
            if new.norm <= tol:
                good[good.index(old)] = new
    return good, fin, solved, "" if good else f", {len(phis)} two-sided configurations tried"


EDGE_WINDOW = 4             # edge_choice around a known edge: n - 4 .. n + 4 first


def edge_choice(spec, phi: np.ndarray, j: int, reverse: bool, around: int | None = None):
    """The inflection edge (112) picks for span j's two-sided member at the tangents phi (the
    least |log kappa_R / kappa_L| over n = 1 .. N - 1, the member nearest one smooth radius law
    (102)); around: first only the edges within EDGE_WINDOW of it, all of them where the best
    lies on that window's inner edge or none is found.  (n or None, problems)."""
    from ..pipeline.twosided import span_members
    s0, s1 = spec.span_points()
    P, N = spec.points, int(spec.N[j])
    solved = 0
    for lo, hi in ((max(1, around - EDGE_WINDOW), min(N - 1, around + EDGE_WINDOW)) if around else (1, N - 1),
                   (1, N - 1)):
        ns = np.arange(lo, hi + 1)
        rep = lambda v: np.full(len(ns), v)  # noqa: E731
        m = span_members(rep(P[s0[j], 0]), rep(P[s0[j], 1]), rep(phi[s0[j]]), rep(P[s1[j], 0]), rep(P[s1[j], 1]),
                         rep(phi[s1[j]]), N, spec.alpha, ns, rep(reverse))
        solved += len(ns)
        f = np.flatnonzero(m["found"])
        if len(f):
            with np.errstate(all="ignore"):
                key = np.abs(np.log(m["kappa_r"][f] / m["kappa_l"][f]))
            best = int(ns[f[np.argmin(key)]])
            if (lo, hi) == (1, N - 1) or (best > lo or lo == 1) and (best < hi or hi == N - 1):
                return best, solved
        elif (lo, hi) == (1, N - 1):
            break
    return None, solved
