"""A Batch's rows -> Family and Solution objects (what the API, the viewer and small solves use).

Per problem: its solutions in row order (S: by n, then roots), each computed in full by
explorer.pipeline.sshape / cshape (q_k, u_k, curvature, turning, the residual of (91),
vertices); rejected candidates with their named status (S: every n that was not solved, the
solved n without a root, the roots with z <= 0 or an overflow; C: roots with q_0 <= 0);
members with a non-finite quantity are rejected as non_finite; then the choice criterion.
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from kernels.status import STATUS, STATUS_NAMES

from ..model import forms
from ..model.family import Family, Rejected
from ..theory import logspiral
from . import cshape, sshape, twosided
from .candidates import SOLVABLE, SOLVABLE_ALL_N
from .choose import choose
from .batch import Batch

INFLECTING = ("C-shaped data whose smooth LAC inflects (docs/two_sided_s.md (116)): no C-shaped LAC solves "
              "them, so the C members (status inflecting) do not converge to the smooth curve; the two-sided "
              "S-dLAC (97)-(112) is the member that does")
ROOT_REJECTED = (STATUS["z_nonpositive"], STATUS["non_finite"])


def families(batch: Batch, *, all_n: bool = False, criterion: str = "energy") -> list[Family]:
    rows = batch.rows
    starts = np.searchsorted(rows["problem"], np.arange(len(batch.problems) + 1))
    out = []
    for i in range(len(batch.problems)):
        fr, pb = batch.frames.frame(i), batch.problems[i]
        mine = range(starts[i], starts[i + 1])
        checked: set = set()                         # ids of members known finite (sshape.solutions)
        if batch.frames.straight[i]:                 # the straight segment: its own status, no member
            fam = Family(pb, fr, [], [Rejected("straight_segment", None, None)])
        elif i in batch.spiral:
            sols, rej, roots = _spiral(batch, fr, pb, i, all_n)
            fam = _family(pb, fr, list(sols), list(rej))
            if roots is not None and roots != 1:
                fam.notes.append(f"the alpha = 1 limit of (72) has {roots} roots, not exactly one")
        elif fr.shape == "S":
            fam, checked = _s_family(batch, pb, fr, mine, all_n)
        else:
            fam = _c_family(batch, i, pb, fr, mine)
        bad = [s for s in fam.solutions if id(s) not in checked and not s.is_finite()]   # float64 overflow
        if bad:
            fam.solutions = [s for s in fam.solutions if s.is_finite()]
            fam.rejected += [Rejected("non_finite", s.n, s.delta) for s in bad]
        fam.criterion = criterion
        fam.choice = choose(fam, criterion)
        out.append(fam)
    return out


def _spiral(batch: Batch, fr, pb, i: int, all_n: bool):
    """alpha = 1: the members of the roots solve_batch found (Batch.spiral), made by
    explorer.theory.logspiral: (solutions, rejected, roots of (72) or None)."""
    n, b = batch.spiral.roots_of(i)
    if fr.shape == "C":
        return (*logspiral.c_objects(fr, pb, b.tolist())[:2], len(b))
    by_n: dict[int, list[float]] = {}
    for nn, bb in zip(n.tolist(), b.tolist()):
        by_n.setdefault(nn, []).append(bb)
    return (*logspiral.s_objects(fr, pb, all_n, lambda nn, j, phase: by_n.get(nn, [])), None)


def _family(pb, fr, sols, rej) -> Family:
    if fr.shape == "S":
        return Family(pb, fr, sols, rej, n_range=forms.lemma71_range(fr.theta0, fr.theta1, pb.N),
                      bound_86=forms.bound86(fr.theta0, fr.theta1))
    return Family(pb, fr, sols, rej)


def _s_family(batch: Batch, pb, fr, mine, all_n: bool) -> Family:
    """Every candidate n in 1..N-1 (82)-(85): the n the device solved (SOLVABLE: inside (85),
    with all_n also those violating (83)/(84)) with their roots' rows (none: no_root), the
    others rejected with their status."""
    rows = batch.rows
    r_all = np.arange(mine.start, mine.stop)
    r_all = r_all[rows["two_sided"][r_all] == 0]
    rn = rows["n"][r_all].tolist()
    rst = rows["status"][r_all].tolist()
    rdelta = rows["delta"][r_all].tolist()
    rz = rows["z"][r_all].tolist()
    by_n: dict[int, list[int]] = {}
    for i, n in enumerate(rn):
        by_n.setdefault(n, []).append(i)
    n_all = np.arange(1, max(pb.N, 1))
    kappa, _, status = forms.s_candidates(np.full(len(n_all), fr.theta0), np.full(len(n_all), fr.theta1),
                                        np.full(len(n_all), pb.N), n_all)
    solvable = SOLVABLE_ALL_N if all_n else SOLVABLE
    # the roots that make members, built at once (sshape.solutions: the same objects as
    # sshape.solution one at a time); then every n in order, as before.  The rows come in n
    # order (solve_batch), so the made roots are in (n, row) order as a walk over n_all gives them
    kap_of = dict(zip(n_all.tolist(), kappa.tolist())) if by_n else {}
    made = [i for n in sorted(by_n) if n in kap_of for i in by_n[n]
            if rst[i] not in ROOT_REJECTED and rz[i] >= 0]
    finite: list = []
    built = dict(zip(made, sshape.solutions(
        fr, pb, [rn[i] for i in made], [rdelta[i] for i in made], [rz[i] for i in made],
        [kap_of[rn[i]] for i in made], [STATUS_NAMES[rst[i]] for i in made], finite_out=finite)))
    checked = {id(s) for s, f in zip((s for s in built.values() if not isinstance(s, Rejected)), finite) if f}
    sols, rej = [], []
    for n, st_n in zip(n_all.tolist(), status.tolist()):
        mine_n = by_n.get(n)
        if mine_n is None:
            rej.append(_rejected("no_root" if st_n in solvable else STATUS_NAMES[st_n], n))
            continue
        for i in mine_n:
            # z < 0 (79): no curve, also where the kernel flagged (83)/(84) first; z = 0 or inf is
            # a z out of the float range near alpha = 1 (the statuses test l/g)
            sol = built.get(i)
            if sol is None:
                st = rst[i]
                rej.append(Rejected(STATUS_NAMES[st] if st in ROOT_REJECTED else "z_nonpositive", n, rdelta[i]))
                continue
            (rej if isinstance(sol, Rejected) else sols).append(sol)
    _two_sided(batch, fr, pb, mine, sols, rej)
    return _family(pb, fr, sols, rej), checked


@functools.lru_cache(maxsize=1 << 16)
def _rejected(status: str, n: int) -> Rejected:
    """Rejected(status, n) of a candidate without a root, made once (frozen: the families of a
    drag share them)."""
    return Rejected(status, n)


def _two_sided(batch: Batch, fr, pb, mine, sols: list, rej: list) -> None:
    """The problem's two-sided row (explorer.pipeline.twosided), if any, as the last member."""
    rows = batch.rows
    for r in mine:
        if rows["two_sided"][r]:
            n, kl, dl, dr = int(rows["n"][r]), float(rows["kappa"][r]), float(rows["delta"][r]), float(rows["delta_r"][r])
            sol = twosided.solution(fr, pb, n, fr.theta0 - n * kl, (dl * dr) ** 0.5, STATUS_NAMES[int(rows["status"][r])])
            (rej if isinstance(sol, Rejected) else sols).append(sol)


def _c_family(batch: Batch, i, pb, fr, mine) -> Family:
    rows = batch.rows
    sols, rej = [], []
    for r in mine:
        if rows["two_sided"][r]:
            continue
        sol = cshape.solution(fr, pb, float(rows["s"][r]))
        if not isinstance(sol, Rejected) and rows["status"][r] == STATUS["inflecting"]:
            sol = dataclasses.replace(sol, status="inflecting")
        (rej if isinstance(sol, Rejected) else sols).append(sol)
    count = int(batch.c_count[i])
    if not count:
        rej.append(Rejected("no_root"))
    inflect = np.any(rows["status"][list(mine)] == STATUS["inflecting"]) if len(mine) else False
    _two_sided(batch, fr, pb, mine, sols, rej)
    fam = _family(pb, fr, sols, rej)
    if inflect or any(s.two_sided for s in sols):
        fam.notes.append(INFLECTING)
    if count != 1:
        fam.notes.append(f"(72) has {count} roots beta in (0, inf), not exactly one")
    return fam

