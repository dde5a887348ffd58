"""Problems -> the kernels' inputs, vectorised: S candidates (problem, n) and C curves.

S-shaped (Sec. 7.2): a candidate is one inflection edge n of one problem, with kappa (82),
theta_I = theta0 - n kappa and the status of (83)/(84)/(82) (kernels.reference.s_candidates).
Lemma 7.1 (85) bounds the n with status ok; a sweep builds only the n near that range
(`every_n=False`), the API every n in 1..N-1 (its families list every rejected n).
C-shaped (Sec. 7.1): kappa = theta2/N, theta2 = theta0 - theta1 (segment k along theta0 - k kappa).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kernels.status import STATUS

from ..model import forms
from ..model.problem import Frames
from ..model.problems import Problems

SOLVABLE = (STATUS["ok"],)
SOLVABLE_ALL_N = (STATUS["ok"], STATUS["violates_83"], STATUS["violates_84"])


class _Columns:
    """Equal-length columns of a dataclass: `take` the rows idx of every column; len = the rows."""
    _rows: str                            # the column whose length is the number of rows

    def take(self, idx):
        return type(self)(**{k: getattr(self, k)[idx] for k in self.__dataclass_fields__})

    def __len__(self):
        return len(getattr(self, self._rows))


@dataclass
class SCandidates(_Columns):
    """Structure of arrays over (problem, n); `problem` indexes the batch."""
    problem: np.ndarray
    n: np.ndarray
    N: np.ndarray
    theta0: np.ndarray
    theta1: np.ndarray
    kappa: np.ndarray
    theta_i: np.ndarray
    p: np.ndarray
    ell: np.ndarray
    status: np.ndarray

    _rows = "n"


def _ranges(start: np.ndarray, stop: np.ndarray):
    """(owner, value) of the integers start[i] <= value < stop[i], every i, in order."""
    count = np.maximum(stop - start, 0)
    owner = np.repeat(np.arange(len(count)), count)
    first = np.cumsum(count) - count
    return owner, start[owner] + (np.arange(len(owner)) - first[owner])


def n_ranges(problems: Problems, frames: Frames, rows: np.ndarray, *, every_n: bool):
    """(lo, hi): the candidates n of each S-shaped problem `rows` are lo <= n < hi: every n
    (every_n), else the window around Lemma 7.1's range (85) that s_family_solve builds
    (reference.s_candidate_window)."""
    return forms.s_candidate_window(frames.theta0[rows], frames.theta1[rows], problems.N[rows], solve_all=every_n)


def s_candidates(problems: Problems, frames: Frames, rows: np.ndarray, *, every_n: bool) -> SCandidates:
    """The candidates of the S-shaped problems `rows` (indices into the batch): every n in
    1..N-1 (every_n), or those within reference.WINDOW_MARGIN of Lemma 7.1's range (85)."""
    rows = np.asarray(rows, np.int64)
    N = problems.N[rows]
    t0, t1 = frames.theta0[rows], frames.theta1[rows]
    owner, n = _ranges(*n_ranges(problems, frames, rows, every_n=every_n))
    Nc = N[owner]
    kappa, theta_i, status = forms.s_candidates(t0[owner], t1[owner], Nc, n)
    p = problems.p[rows]
    return SCandidates(problem=rows[owner], n=n, N=Nc, theta0=t0[owner], theta1=t1[owner], kappa=kappa,
                       theta_i=theta_i, p=p[owner], ell=np.ones(len(n)), status=status)


def solvable(cands: SCandidates, all_n: bool) -> np.ndarray:
    """The candidates whose (80) is solved: inside (85) (status ok), or with all_n also those
    violating (83)/(84), flagged; kappa > 0 either way (the one place this is decided)."""
    return np.isin(cands.status, SOLVABLE_ALL_N if all_n else SOLVABLE)


@dataclass
class CInputs(_Columns):
    """The C-shaped curves of a batch: `problem` indexes the batch; unit chord (ell = 1)."""
    problem: np.ndarray
    N: np.ndarray
    theta0: np.ndarray
    kappa: np.ndarray
    a: np.ndarray
    ell: np.ndarray

    _rows = "N"


def c_kappa(theta0, theta1, N):
    """Turning angle theta2/N with theta2 = theta0 - theta1 (segment k at theta0 - k kappa)."""
    return (theta0 - theta1) / N


def c_inputs(problems: Problems, frames: Frames, rows: np.ndarray) -> CInputs:
    rows = np.asarray(rows, np.int64)
    N = problems.N[rows]
    return CInputs(problem=rows, N=N, theta0=frames.theta0[rows],
                   kappa=c_kappa(frames.theta0[rows], frames.theta1[rows], N), a=problems.a[rows],
                   ell=np.ones(len(rows)))
