"""solve(): G1 problems -> families of C- or S-shaped dLAC, chosen member marked."""
from __future__ import annotations

import math

import numpy as np

from kernels import get_backend

from . import cshape, logspiral, sshape
from .choose import choose
from .errors import DLACError
from .family import Family, Rejected
from .problem import G1Problem


def solve_problems(problems: list[G1Problem], *, backend="numpy", all_n: bool = False,
                   criterion: str = "energy") -> list[Family]:
    """Solve a batch of G1 problems (C- and S-shaped mixed); one Family each, in order."""
    be = get_backend(backend) if isinstance(backend, str) else backend
    frames = [pb.frame() for pb in problems]
    families: list[Family | None] = [None] * len(problems)

    for i, (fr, pb) in enumerate(zip(frames, problems)):
        if pb.a == 0.0:                                  # alpha = 1: the discrete log spiral
            families[i] = log_spiral_family(fr, pb, all_n)

    s_idx = [i for i, fr in enumerate(frames) if fr.shape == "S" and families[i] is None]
    if s_idx:
        fr_s, pb_s = [frames[i] for i in s_idx], [problems[i] for i in s_idx]
        cands = sshape.build_candidates(fr_s, pb_s)
        roots, nroots = sshape.find_roots(cands, be, all_n)
        rows_of = np.split(np.arange(len(cands)), np.cumsum([pb.N - 1 for pb in pb_s])[:-1])
        for local, i in enumerate(s_idx):
            fr, pb = frames[i], problems[i]
            sols, rej = sshape.assemble(fr, pb, cands, roots, nroots, rows_of[local])
            fam = Family(pb, fr, sols, rej, n_range=sshape.lemma71_range(fr.theta0, fr.theta1, pb.N),
                         bound_86=sshape.bound86(fr.theta0, fr.theta1))
            families[i] = fam

    c_idx = [i for i, fr in enumerate(frames) if fr.shape == "C" and families[i] is None]
    if c_idx:
        fr_c, pb_c = [frames[i] for i in c_idx], [problems[i] for i in c_idx]
        s_roots, count = cshape.find_roots(fr_c, pb_c, be)
        for local, i in enumerate(c_idx):
            fr, pb = frames[i], problems[i]
            sols, rej = [], []
            for s in s_roots[local][np.isfinite(s_roots[local])]:
                r = cshape.solution(fr, pb, float(s))
                (rej if isinstance(r, Rejected) else sols).append(r)
            if not count[local]:
                rej.append(Rejected("no_root"))
            fam = Family(pb, fr, sols, rej)
            if count[local] != 1:
                fam.notes.append(f"(72) has {count[local]} roots beta in (0, inf), not exactly one")
            families[i] = fam

    for fam in families:
        bad = [s for s in fam.solutions if not s.is_finite()]       # float64 overflow: extreme data
        if bad:
            fam.solutions = [s for s in fam.solutions if s.is_finite()]
            fam.rejected += [Rejected("non_finite", s.n, s.delta) for s in bad]
        fam.criterion = criterion
        fam.choice = choose(fam, criterion)
    return families


def log_spiral_family(fr, pb: G1Problem, all_n: bool) -> Family:
    """alpha = 1: the a -> 0 limit, q_k geometric (explorer.logspiral), numpy for every backend."""
    if fr.shape == "S":
        sols, rej = logspiral.solve_s(fr, pb, all_n)
        return Family(pb, fr, sols, rej, n_range=sshape.lemma71_range(fr.theta0, fr.theta1, pb.N),
                      bound_86=sshape.bound86(fr.theta0, fr.theta1))
    sols, rej, count = logspiral.solve_c(fr, pb)
    fam = Family(pb, fr, sols, rej)
    if count != 1:
        fam.notes.append(f"the alpha = 1 limit of (72) has {count} roots, not exactly one")
    return fam


def solve(x0: float, y0: float, theta0: float, x1: float, y1: float, theta1: float, *,
          alpha: float, N: int, backend="numpy", all_n: bool = False,
          criterion: str = "energy") -> Family:
    """G1 Hermite interpolation by a dLAC (angles in radians; argument order as pyclothoids'
    Clothoid.G1Hermite).  Raises DLACError for bad input; an empty family is not an error
    (Family.reason() says why)."""
    pb = G1Problem(float(x0), float(y0), float(theta0), float(x1), float(y1), float(theta1),
                   float(alpha), N)
    return solve_problems([pb], backend=backend, all_n=all_n, criterion=criterion)[0]
