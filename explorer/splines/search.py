"""The tangents of a dLAC spline by a batched, coarse-to-fine search.

Objective (scale-free): over the spans i and the joints j (an open spline's inner points, every
point of a closed one)

    J(phi) = sum_i X_i  +  w sum_j (L (c0_(j) - c1_(j-1)))^2

with X_i the span's excess fairing energy ((87)/(89) minus 2N_i: 0 for a circular arc, see
explorer.splines.spans), c1_(j-1) and c0_(j) the discrete curvature (Remark 5.1) on the last
segment of the span into point j and on the first segment of the span out of it, and L the mean
chord (so both terms are free of the drawing's scale).

Each level: every free point gets a window phi_i + h [-1, 1]; `samples` candidates in it
(Chebyshev points) are solved, all spans' pairs in ONE solve_batch call; the tables are carried
to M evenly spaced DP candidates (explorer.splines.interp; `samples=None` solves all M and needs
no interpolation); dynamic programming on pairs of candidates (explorer.splines.dp) picks the
angles, and their true J is checked (one problem a span).  The window is a trust region: a pick
that lowers J is taken; h shrinks by `shrink` around a pick inside the window that the model
predicted well (rho = actual / predicted decrease > 3/4) - to four times its step, at most
by `shrink` - by half for a fair prediction, to a quarter of the step after a poor or
rejected one, and doubles (up to `window`) when a well-predicted pick went more than half-way
to the window's edge.  Stop when the DP grid is finer than `tol` and
no angle moved more than `tol` in its last level, or after max_levels.

A closed spline's cycle is cut at two consecutive points (held at their current angles for the
level; the cut moves every level), which makes the rest an exact chain.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from kernels import get_backend
from kernels.status import STATUS

from ..model import forms
from ..model.errors import DLACError, InputError
from ..model.problem import frames_of, wrap_angles
from ..model.splinespec import SplineSpec
from . import dp
from .interp import LevelModel, chebyshev_nodes, even_nodes
from .polish import polish
from .spans import CHORD_TOL, Pairs, solve_flat, solve_pairs
from .tangents import ESTIMATES


SEARCHES = ("auto", "direct", "fast", "grid", "newton")
POLISHED = 1e-3            # a window this small (radians) is resolved by Newton on its model
AHEAD = 2048               # the next level's samples go with a check where they are at most this many
                           # problems (a call's fixed cost, 3-10 ms on PoCL, is some 200-700 problems'
                           # solve; a missed guess, 1 in 7 on the bench wave, wastes them)


@dataclass(frozen=True)
class SearchOptions:
    M: int = 64                     # DP candidates per point of the first level (and the start)
    samples: int | None = 7         # solved candidates per point of a level (None: the DP's, every one solved)
    M_fine: int = 16                # DP candidates per point of the later levels
    polish: bool = True             # Newton on each level's model from the DP's pick (explorer.splines.polish)
    window: float = 0.5             # initial half-width of every window (radians)
    shrink: float = 0.125           # window factor per level
    tol: float = 1e-6               # radians
    ftol: float = 1e-5              # stop when J fell by less than this (relative) in two accepted levels
    max_levels: int = 40            # of the last stage
    stage_levels: int = 4           # of each stage between the first and the last
    first_levels: int = 12          # of the first stage (where the start is far from the optimum)
    start: str = "circle"           # the start estimate: circle | bessel
    continuation: float | None = 100.0   # the first stage's weight, x 10 a stage up to w (None: w alone)
    stage_tol: float = 1e-4         # tol of the stages before the last
    restart: float = 0.05           # the window (radians) a later stage starts with
    search: str = "auto"            # auto: direct, and where its spline inflects also grid + the polish, the
                                    # G2 state of least J (explorer.splines.solve); direct: the G2 equations
                                    # from the start (explorer.splines.direct; the grid and the polish where
                                    # they do not converge); fast: coarse-to-fine DP + Newton
                                    # (explorer.splines.fast); grid: these levels; newton: Newton on J from
                                    # the start (explorer.splines.newton)
    M_coarse: int = 9               # fast: candidates per point of the coarse round
    rounds: int = 3                 # fast: refining DP rounds
    M_refine: int = 5               # fast: candidates per point of a refining round
    eps: float = 1e-6               # newton: the stencil step (radians)
    g2: bool = True                 # the G2 polish after the search (explorer.splines.g2)
    g2_tol: float = 1e-9            # its target |F| (L x the joints' jumps, the natural ends' (142)/(143))
    g2_scatter: int = 0             # random starts of the polish where its own starts miss G2 (0: none)

    def check(self) -> "SearchOptions":
        for key in ("M", "M_fine", "max_levels", "stage_levels", "first_levels", "M_coarse", "M_refine"):
            v = getattr(self, key)
            least = 1 if key.endswith("levels") else 2
            if isinstance(v, bool) or not isinstance(v, int) or v < least:
                raise InputError(f"spline search: {key} must be an integer >= {least}, got {v!r}")
        if self.samples is not None and (isinstance(self.samples, bool) or not isinstance(self.samples, int)
                                         or self.samples < 3):
            raise InputError(f"spline search: samples must be an integer >= 3 (or None), got {self.samples!r}")
        if not (0 < self.window <= math.pi / 2):
            raise InputError(f"spline search: window must be in (0, pi/2], got {self.window!r}")
        if not (0 < self.shrink < 1):
            raise InputError(f"spline search: shrink must be in (0, 1), got {self.shrink!r}")
        if not (self.tol > 0 and self.ftol >= 0 and self.stage_tol > 0):
            raise InputError(f"spline search: tol and stage_tol must be > 0 and ftol >= 0, got {self.tol!r}, "
                             f"{self.stage_tol!r}, {self.ftol!r}")
        if self.continuation is not None and not self.continuation > 0:
            raise InputError(f"spline search: continuation must be > 0 (or None), got {self.continuation!r}")
        if not (0 < self.restart <= math.pi / 2):
            raise InputError(f"spline search: restart must be in (0, pi/2], got {self.restart!r}")
        if isinstance(self.rounds, bool) or not isinstance(self.rounds, int) or self.rounds < 0:
            raise InputError(f"spline search: rounds must be an integer >= 0, got {self.rounds!r}")
        if self.search not in SEARCHES:
            raise InputError(f"spline search: search must be one of {', '.join(SEARCHES)}, got {self.search!r}")
        if isinstance(self.g2_scatter, bool) or not isinstance(self.g2_scatter, int) or self.g2_scatter < 0:
            raise InputError(f"spline search: g2_scatter must be an integer >= 0, got {self.g2_scatter!r}")
        if not (isinstance(self.g2_tol, (int, float)) and self.g2_tol > 0):
            raise InputError(f"spline search: g2_tol must be > 0, got {self.g2_tol!r}")
        if not (isinstance(self.eps, (int, float)) and 0 < self.eps <= 1e-2):
            raise InputError(f"spline search: eps must be in (0, 0.01], got {self.eps!r}")
        if self.start not in ESTIMATES:
            raise InputError(f"spline search: start must be one of {', '.join(ESTIMATES)}, got {self.start!r}")
        return self

    @property
    def interpolated(self) -> bool:
        return self.samples is not None


@dataclass
class Level:
    """One level of the search (the history a result carries)."""
    problems: int                   # G1 problems solved (the samples, and the pick's check)
    cost: float                     # true J before the level
    model_cost: float               # the DP's least cost on the interpolated tables
    pick_cost: float                # true J at the DP's pick
    max_move: float                 # largest angle change of the pick (radians)
    window: float                   # the half-width h the level searched
    cut: tuple                      # closed: the two points held this level
    accepted: bool                  # the pick lowered J and became the current tangents


def joint_points(spec: SplineSpec) -> np.ndarray:
    """The points where two spans meet: 1..K-1 (open), every point (closed)."""
    return np.arange(spec.point_count) if spec.closed else np.arange(1, spec.point_count - 1)


def joint_spans(spec: SplineSpec) -> tuple[np.ndarray, np.ndarray]:
    """For every joint point j: the span into it and the span out of it."""
    j = joint_points(spec)
    K = spec.span_count
    return (j - 1) % K, j % K


def start_tangents(spec: SplineSpec, start: str, initial=None) -> np.ndarray:
    """The search's start: `initial` (radians, one a point) or the estimate `start`; the fixed
    tangents as given."""
    if initial is not None:
        phi = np.array(initial, np.float64)
        if phi.shape != (spec.point_count,) or not np.all(np.isfinite(phi)):
            raise InputError(f"{spec.label()}: the initial tangents must be {spec.point_count} finite angles")
    else:
        phi = ESTIMATES[start](spec.points, spec.closed)
    for i, v in spec.fixed.items():
        phi[i] = v
    return phi


def scale_of(spec: SplineSpec) -> float:
    """L, the mean chord: curvature x L is what the joint term compares."""
    return float(np.mean(spec.chords()))


def true_cost(spec: SplineSpec, cost: np.ndarray, c0: np.ndarray, c1: np.ndarray, ci=None) -> tuple[float, np.ndarray]:
    """J of per-span values and the joint jumps c0 - c1 (world).  cost: each span's excess
    energy, plus (where ci, the S members' curvature beside the inflection edge, is given and
    spec.inflection) the inflection term w (L 2 ci)^2; without ci, cost is the whole span cost."""
    into, out, L = _geometry(spec)
    jumps = c0[out] - c1[into]
    with np.errstate(invalid="ignore", over="ignore"):
        J = float(np.sum(cost) + spec.weight * np.sum((L * jumps) ** 2))
        if ci is not None and spec.inflection:
            J += float(spec.weight * np.sum((L * 2.0 * np.asarray(ci)) ** 2))
    return (J if math.isfinite(J) else math.inf), jumps


_GEOMETRY = (None, None, None, None)


def _geometry(spec: SplineSpec) -> tuple:
    """joint_spans(spec) and scale_of(spec), kept for the last spec asked (true_cost runs some
    hundred times a search on one spec)."""
    global _GEOMETRY
    got = _GEOMETRY
    if got[0] is not spec:
        got = _GEOMETRY = (spec, *joint_spans(spec), scale_of(spec))
    return got[1:]


def weights(w: float, start: float | None) -> list:
    """The joint weights of the continuation: start, 10 start, ... up to w (just w without one)."""
    if not start or w <= start:
        return [w]
    out = [float(start)]
    while out[-1] * 10 < w:
        out.append(out[-1] * 10)
    return out + [w]


def search(spec: SplineSpec, backend="auto", options: SearchOptions = SearchOptions(), initial=None):
    """The search; returns (tangents, levels, problems solved, converged, why it stopped).

    With a large weight w the joint term makes J a narrow valley whose basin a coarse first
    level finds badly; the search follows the weights of `weights` (continuation): each stage
    starts from the last one's tangents, the stages before the last with a looser tolerance.
    initial: the start tangents (radians, one a point; default the estimate options.start)."""
    opt = options.check()
    be = get_backend(backend, batches="small") if isinstance(backend, str) else backend
    phi = start_tangents(spec, opt.start, initial)
    if opt.search == "fast":
        return _fast(spec, be, opt, phi)
    if opt.search == "newton":
        found = _newton(spec, be, opt, phi)
        if found is not None:
            return found
    ws = weights(spec.weight, opt.continuation)
    levels, solved = [], 0
    for k, w in enumerate(ws):
        last = k == len(ws) - 1
        stage = spec if last else replace(spec, weight=w)
        phi, lv, n, converged, reason = _stage(stage, be, opt, phi, opt.window if k == 0 else opt.restart,
                                               opt.tol if last else opt.stage_tol, first=k == 0,
                                               max_levels=opt.max_levels if last else
                                               (opt.first_levels if k == 0 else opt.stage_levels))
        levels += lv
        solved += n
    if len(ws) > 1:
        reason += f" (after {len(ws) - 1} continuation stage{'s' if len(ws) > 2 else ''} in w)"
    return phi, levels, solved, converged, reason


def _newton(spec: SplineSpec, be, opt: SearchOptions, phi: np.ndarray):
    """search="newton": (tangents, [], problems, converged, reason), or None where a span is
    infeasible at the start (the grid search then runs)."""
    from .newton import newton
    lam = spec.weight * scale_of(spec) ** 2
    into, out = joint_spans(spec)
    phi, J, its, n, converged, reason = newton(spec, be, phi, lam=lam, lam_i=lam if spec.inflection else 0.0,
                                               into=into, out=out, tol=opt.tol, window=opt.window, eps=opt.eps,
                                               max_iter=opt.max_levels)
    if not math.isfinite(J):
        return None
    return phi, [], n, converged, f"{reason} (Newton, {its} iterations)"


def _fast(spec: SplineSpec, be, opt: SearchOptions, phi: np.ndarray):
    """search="fast": (tangents, [], problems, converged, reason)."""
    from .fast import fast
    lam = spec.weight * scale_of(spec) ** 2
    into, out = joint_spans(spec)
    phi, J, its, n, converged, reason = fast(spec, be, opt, phi, lam=lam, lam_i=lam if spec.inflection else 0.0,
                                             into=into, out=out)
    return phi, [], n, converged, f"{reason} (coarse-to-fine DP, Newton {its} iterations)"


def _stage(spec: SplineSpec, be, opt: SearchOptions, phi: np.ndarray, h: float, tol: float, first: bool,
           max_levels: int):
    """Levels at one weight from tangents phi and window h."""
    P, K = spec.point_count, spec.span_count
    s0, s1 = spec.span_points()
    lam = spec.weight * scale_of(spec) ** 2
    user = np.zeros(P, bool)
    user[list(spec.fixed)] = True
    grid = np.union1d(even_nodes(opt.M if (first or not opt.interpolated) else opt.M_fine), [0.0])  # level 0's
    fine = np.union1d(even_nodes(opt.M_fine), [0.0])  # the later levels' (interpolated search)
    sampled = chebyshev_nodes(opt.samples) if opt.interpolated else None
    into, out = joint_spans(spec)
    joints = list(zip(into, out, joint_points(spec)))
    zoom = max(opt.shrink, 4.0 / (len(grid) - 1))           # never below the DP grid's own resolution
    last_move = np.where(user, 0.0, np.inf)
    levels, gains = [], []
    cut_fixed = _permanent_cut(spec, user)
    converged = not np.any(~user)
    free = ~user
    reason = "every tangent fixed" if converged else ""
    # pending: (h, phi, Pairs, problems not yet counted): a level's samples, solved with a check
    if opt.interpolated and not converged:      # the start's J and level 0's samples: one batch
        J, both, pairs = check_and_sample(spec, phi, be, (h, [np.zeros(1) if user[i] else sampled
                                                              for i in range(P)]))
        solved, pending = both - pairs.solved, (h, phi, pairs, pairs.solved)
    else:
        J, solved = cost_at(spec, phi, be)
        pending = None
    for level in range(max_levels if not converged else 0):
        model_level = opt.interpolated                    # tables interpolated from samples
        g = grid if (level == 0 or not model_level) else fine
        nodes = [np.zeros(1) if user[i] else (sampled if model_level else g) for i in range(P)]
        edge = 1.0 - 1.5 * 2.0 / (len(g) - 1)
        if pending is not None and pending[0] == h and (pending[1] is phi or np.array_equal(pending[1], phi)):
            pairs, sample_n = pending[2], pending[3]    # (0: counted with the check that solved them)
        else:
            W = windows(phi, h, nodes)
            A, B = [W[i] for i in s0], [W[i] for i in s1]
            pairs = solve_pairs(spec.points, s0, s1, spec.N, spec.alpha, A, B, be, branches=model_level)
            sample_n = pairs.solved
        pending = None
        solved += sample_n
        if level == 0 and first:
            _check_feasible(spec, pairs, phi, be)
        lm = _level_model(spec, pairs, nodes, model_level, phi, h)
        off = np.zeros(P)
        cuts = [()] if not spec.closed else ([cut_fixed] if cut_fixed is not None else
                                             [_rotating_cut(level, K), _rotating_cut(level, K, 1)])
        model = math.inf
        for cut in cuts:             # a closed spline: DP passes, each with its cut held at the last pick
            hold = user.copy()
            hold[list(cut)] = True
            xs = [np.zeros(1) if user[i] else (off[i:i + 1] if hold[i] else g) for i in range(P)]
            m, path = _dp(spec, lm, cut, xs, lam)
            if not math.isfinite(m) and cut_fixed is None and cut:
                # the held angles leave no feasible chain: hold the cut at its span's best pair
                free_xs = [np.zeros(1) if user[i] else g for i in range(P)]
                E = lm.tables(free_xs)[cut[0]][0]
                if np.any(np.isfinite(E)):
                    a, b = np.unravel_index(int(np.argmin(E)), E.shape)
                    off[cut[0]], off[cut[1]] = free_xs[cut[0]][a], free_xs[cut[1]][b]
                    xs = [np.zeros(1) if user[i] else (off[i:i + 1] if hold[i] else g) for i in range(P)]
                    m, path = _dp(spec, lm, cut, xs, lam)
            if not math.isfinite(m):
                continue
            model = m
            order = _chain_order(spec, cut)
            for i, a in zip([s0[order[0]]] + [s1[j] for j in order], path):
                off[i] = xs[i][a]
        if not math.isfinite(model):
            if level == 0 and first:
                raise DLACError(f"{spec.label()}: no chain of feasible spans at the candidate tangents "
                                f"(every span has feasible pairs, but no choice makes all of them feasible)")
            levels.append(Level(sample_n, J, model, math.nan, 0.0, h, (), False))
            h *= 0.25
            continue
        if model_level and opt.polish and any(lm.smooth(j) for j in range(K)):   # Newton on the model
            off, at = polish(lm, lambda e, a, b: true_cost(spec, e, a, b)[0], lm.spans, joints, off, user, lam,
                             with_cost=True)              # at: the model's J at off (true_cost of model_values)
            model = min(model, at)
        pick = np.where(user, phi, phi + h * off)
        move = np.abs(pick - phi)
        step = float(np.max(move[free], initial=0.0))
        at_edge = bool(np.any(free & (move >= edge * h)))
        if step == 0:
            J_new, n = J, 0
        elif not model_level:           # every candidate solved: the DP's cost is the pick's true J
            J_new, n = model, 0
        else:                           # the check; with it the next level's samples if the pick is
            h_next = (min(2.0 * h, opt.window) if (at_edge or step > 0.5 * h)     # taken and well predicted
                      else min(h, max(h * zoom, 4.0 * step)))
            nxt = [np.zeros(1) if user[i] else sampled for i in range(P)]
            small = sum(len(nxt[s0[j]]) * len(nxt[s1[j]]) for j in range(K)) <= AHEAD
            ahead = (h_next, nxt) if (small and level + 1 < max_levels) else None
            J_new, n, ahead_pairs = check_and_sample(spec, wrap_angles(pick), be, ahead)
            solved += n
        accepted = J_new < J or (not math.isfinite(J) and math.isfinite(J_new))
        pred = J - model
        rho = (J - J_new) / pred if (pred > 0 and math.isfinite(J)) else (1.0 if accepted else -1.0)
        levels.append(Level(sample_n + n, J, model, J_new, step, h, cuts[-1], accepted))
        gain = (J - J_new) / max(abs(J_new), 1e-300) if (accepted and math.isfinite(J)) else math.inf
        if accepted:
            last_move[free] = move[free]
            phi, J = wrap_angles(pick), J_new
            gains.append(gain)
        # the trust region: h for the next level
        if step == 0:                   # the model's best is the current tangents: look closer
            if 2.0 * h / (len(g) - 1) <= tol:
                last_move[free] = 0.0
            h *= zoom
        elif not accepted:
            h = max(min(h, step) * 0.25, 1e-3 * tol)
        elif rho < 0.25:
            h = max(step, 0.25 * h) * 0.5
        elif at_edge or (rho > 0.75 and step > 0.5 * h):
            h = min(2.0 * h, opt.window)
        elif rho > 0.75:                # a good step well inside: close in on it
            h = min(h, max(h * zoom, 4.0 * step))
        else:
            h *= 0.5
        if accepted and n and ahead_pairs is not None and h == h_next:
            pending = (h, phi, ahead_pairs, 0)
        resolved = 2.0 * h / (len(g) - 1) <= tol or (model_level and opt.polish and h <= POLISHED)
        if resolved and np.all(last_move <= tol):
            converged, reason = True, f"no tangent moved more than tol = {tol:g}"
            break
        if len(gains) >= 2 and max(gains[-2:]) < opt.ftol:
            converged, reason = True, f"J fell by less than ftol = {opt.ftol:g} (relative) in two levels"
            break
        if h <= 1e-3 * tol:
            converged, reason = True, "the window shrank below tol / 1000 (no better tangents found)"
            break
    if not converged:
        reason = f"stopped after {max_levels} levels"
    return phi, levels, solved, converged, reason


def cost_at(spec: SplineSpec, phi: np.ndarray, backend) -> tuple[float, int]:
    """The true J at tangents phi (one G1 problem a span; inf where a span is infeasible) and
    the problems solved."""
    s0, s1 = spec.span_points()
    ex, k0, k1, kin, _ = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, np.arange(spec.span_count), phi[s0],
                                    phi[s1], backend)
    return true_cost(spec, ex, k0, k1, kin)[0], int(np.count_nonzero(_sent(spec, phi)))


def check_and_sample(spec: SplineSpec, pick: np.ndarray, backend, ahead=None):
    """cost_at(spec, pick) and, with ahead = (h, nodes), the samples of the level that would
    follow an accepted, well-predicted pick (window pick + h nodes, as _stage builds them), in
    the same batch: (J, problems, that level's Pairs or None).  The level uses them where the
    trust region's h turns out to be that h (a problem's solution does not depend on its batch)."""
    if ahead is None:
        J, n = cost_at(spec, pick, backend)
        return J, n, None
    s0, s1 = spec.span_points()
    K = spec.span_count
    h, nodes = ahead
    W = windows(pick, h, nodes)
    A = [pick[i:i + 1] for i in s0] + [W[i] for i in s0]
    B = [pick[i:i + 1] for i in s1] + [W[i] for i in s1]
    both = solve_pairs(spec.points, np.concatenate([s0, s0]), np.concatenate([s1, s1]),
                       np.concatenate([spec.N, spec.N]), spec.alpha, A, B, backend, branches=True)
    J = true_cost(spec, *(np.array([t[0, 0] for t in tab[:K]]) for tab in (both.excess, both.c0, both.c1, both.ci)))[0]
    checked = int(np.count_nonzero(_sent(spec, pick)))
    nxt = Pairs(*(tab[K:] for tab in (both.excess, both.c0, both.c1, both.branch, both.param, both.ci)),
                both.solved - checked, None if both.branches is None else both.branches[K:])
    return J, both.solved, nxt


def windows(phi: np.ndarray, h: float, nodes: list) -> list:
    """Each point's candidates wrap_angles(phi[i] + h nodes[i]), in one call."""
    lens = [len(x) for x in nodes]
    flat = wrap_angles(np.repeat(phi, lens) + h * np.concatenate(nodes))
    return np.split(flat, np.cumsum(lens)[:-1])


def _sent(spec: SplineSpec, phi: np.ndarray) -> np.ndarray:
    """The spans solve_flat sends to the pipeline at tangents phi (not along their chord)."""
    s0, s1 = spec.span_points()
    P0, P1 = spec.points[s0], spec.points[s1]
    fr = frames_of(P0[:, 0], P0[:, 1], phi[s0], P1[:, 0], P1[:, 1], phi[s1])
    return (np.abs(fr.theta0) > CHORD_TOL) & (np.abs(fr.theta1) > CHORD_TOL)


def _dp(spec: SplineSpec, model: LevelModel, cut: tuple, xs: list, lam: float):
    """The chain's least cost and path on the candidates xs (the model's tables there)."""
    tables = model.tables(xs)
    order = _chain_order(spec, cut)
    E = [tables[j][0] for j in order]
    C0 = [tables[j][1] for j in order]
    C1 = [tables[j][2] for j in order]
    if spec.closed:                   # the joint at the cut: the last span's end meets the first's start
        jump = C1[-1] - C0[0][0, 0]
        E[-1] = E[-1] + lam * jump * jump
    return dp.chain(E, C0, C1, lam)


def _level_model(spec: SplineSpec, pairs, nodes: list, interpolated: bool, phi: np.ndarray,
                 h: float) -> LevelModel:
    s0, s1 = spec.span_points()
    branches = [pairs.branches[j] if (interpolated and pairs.branches is not None) else None
                for j in range(spec.span_count)]

    def valid(span, n, xa, xb):
        """S branches n of the spans `span` are members where (83)/(84) hold at the candidate
        angles (Lemma 7.1): (branches, len(xa), len(xb))."""
        A, B = xa.shape[1], xb.shape[1]
        P0, P1 = spec.points[s0[span]], spec.points[s1[span]]
        t0 = np.repeat(phi[s0[span]][:, None] + h * xa, B, axis=1)
        t1 = np.tile(phi[s1[span]][:, None] + h * xb, (1, A))
        fr = frames_of(P0[:, 0:1], P0[:, 1:2], t0, P1[:, 0:1], P1[:, 1:2], t1)
        shape = fr.theta0.shape
        _, _, status = forms.s_candidates(fr.theta0, fr.theta1, np.broadcast_to(spec.N[span][:, None], shape),
                                        np.broadcast_to(n[:, None], shape))
        return (fr.is_s & (status == STATUS["ok"])).reshape(len(span), A, B)

    lam_i = spec.weight * scale_of(spec) ** 2 if spec.inflection else 0.0
    return LevelModel(pairs, list(zip(s0, s1)), nodes, branches, spec.N, interpolated, valid, lam_i)


def _permanent_cut(spec: SplineSpec, user: np.ndarray):
    """Two consecutive user-fixed points of a closed spline cut its cycle for good."""
    if not spec.closed:
        return None
    P = spec.point_count
    for c in range(P):
        if user[c] and user[(c + 1) % P]:
            return (c, (c + 1) % P)
    return None


def _rotating_cut(level: int, K: int, shift: int = 0) -> tuple:
    """A closed spline's cut for a level (shift 1: the level's second DP pass, half-way round)."""
    c = (level + shift * (K // 2)) % K
    return (c, (c + 1) % K)


def _chain_order(spec: SplineSpec, cut: tuple) -> list:
    K = spec.span_count
    if not spec.closed:
        return list(range(K))
    c = cut[0]
    return [(c + t) % K for t in range(K)]


def _check_feasible(spec: SplineSpec, pairs, phi, backend) -> None:
    """A span without a feasible pair at any candidate: an error naming it (with the reason at the
    start estimate, from its Family)."""
    s0, s1 = spec.span_points()
    for j, e in enumerate(pairs.excess):
        if np.all(~np.isfinite(e)):
            from ..pipeline.solve import solve_problems
            from ..model.problem import G1Problem
            P0, P1 = spec.points[s0[j]], spec.points[s1[j]]
            why = ""
            try:
                fam = solve_problems([G1Problem(float(P0[0]), float(P0[1]), float(phi[s0[j]]), float(P1[0]),
                                                float(P1[1]), float(phi[s1[j]]), spec.alpha, int(spec.N[j]))],
                                     backend=backend)[0]
                why = fam.reason() or ""
            except DLACError as e:
                why = str(e)
            raise DLACError(f"{spec.label()}: span {j} (point {s0[j]} -> point {s1[j]}): no feasible dLAC at any "
                            f"candidate tangent pair" + (f"; at the start tangents: {why}" if why else ""))
