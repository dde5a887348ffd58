"""What the one batched solve returns: row columns over every root of every problem of a batch."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.problem import Frames
from ..model.problems import Problems

ROW_INTS = ("problem", "order", "shape", "n", "status", "two_sided")
ROW_FLOATS = ("delta", "z", "ratio", "beta", "s", "q0", "kappa", "energy", "energy_direct", "residual_91",
              "residual_80", "excess", "kappa_r", "delta_r")
# two_sided = 1: a two-sided S-dLAC (docs/two_sided_s.md (97)-(112), explorer.pipeline.twosided):
# n, delta = delta_L, kappa = kappa_L, z = z_L; kappa_r, delta_r its right branch (NaN on other rows)
SHAPE_S, SHAPE_C = 0, 1


@dataclass
class Spiral:
    """The alpha = 1 problems of a batch (explorer.theory.logspiral_rows): their indices
    (sorted) and every root found, member or not, as columns in (problem, n, root) order:
    problem, n (C: 0) and b.  `i in spiral`; explorer.pipeline.families makes the Solution
    objects from the roots where they are asked for."""
    problems: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    roots: dict = field(default_factory=lambda: dict(problem=np.zeros(0, np.int64), n=np.zeros(0, np.int64),
                                                     b=np.zeros(0)))

    def __contains__(self, i) -> bool:
        k = np.searchsorted(self.problems, i)
        return bool(k < len(self.problems) and self.problems[k] == i)

    def __len__(self) -> int:
        return len(self.problems)

    def roots_of(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(n, b) of the roots of problem i, in (n, root) order."""
        P = self.roots["problem"]
        lo, hi = np.searchsorted(P, i), np.searchsorted(P, i, side="right")
        return self.roots["n"][lo:hi], self.roots["b"][lo:hi]


@dataclass
class Batch:
    """What solve_batch computed for a batch of problems (indices: positions in `problems`)."""
    problems: Problems
    frames: Frames
    rows: dict                                  # columns, one row per root (see the module doc)
    chosen: np.ndarray                          # bool per row
    s_solved: np.ndarray | None = None          # S candidates n solved per problem (0: none, or not S)
    c_count: np.ndarray | None = None           # roots of (72) per problem (-1: not C-shaped)
    spiral: "Spiral" = field(default_factory=lambda: Spiral())   # alpha = 1 problems and their roots

    def __len__(self) -> int:
        return len(self.rows["problem"])

    def choice(self) -> np.ndarray:
        """Per problem, the index of its chosen row, -1 where none."""
        out = np.full(len(self.problems), -1, np.int64)
        idx = np.flatnonzero(self.chosen)
        out[self.rows["problem"][idx]] = idx
        return out
