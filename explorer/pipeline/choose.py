"""Choice criteria over a family: a registry of named functions (Family -> index or None)."""
from __future__ import annotations

from typing import Callable

CRITERIA: dict[str, Callable] = {}


def criterion(name: str):
    def register(fn):
        CRITERIA[name] = fn
        return fn
    return register


@criterion("energy")
def min_energy(family) -> int | None:
    """The minimum of the discrete fairing energy (87)/(89) over feasible members (end of 7.2)."""
    ok = [(s.energy, i) for i, s in enumerate(family.solutions) if s.status == "ok"]
    return min(ok)[1] if ok else None


@criterion("limit")
def limit_consistent(family) -> int | None:
    """The member nearest (Hausdorff) the smooth LAC solving the same G1 problem (lacg1): the one
    that converges to it as N grows.  None, with a note on the family, where no smooth LAC of
    the family's shape exists (e.g. S-shaped for 0 <= alpha <= 1)."""
    from ..theory.limits import limit_member
    index, why = limit_member(family)
    if why:
        family.notes.append(why)
    return index


def choose(family, name: str = "energy") -> int | None:
    from ..model.errors import DLACError
    if name not in CRITERIA:
        raise DLACError(f"unknown choice criterion {name!r}; known: {', '.join(sorted(CRITERIA))}")
    return CRITERIA[name](family)
