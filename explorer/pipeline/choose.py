"""Choice criteria over a family: a registry of named functions (Family -> index or None)."""
from __future__ import annotations

import math
from typing import Callable

from ..model import forms
from ..model.errors import InputError

CRITERIA: dict[str, Callable] = {}


def criterion(name: str):
    def register(fn):
        CRITERIA[name] = fn
        return fn
    return register


def energy_excess(family, s) -> float:
    """energy - 2N of a member without cancellation (kernels.reference.s_energy_excess,
    c_energy_excess): near alpha = 1 the energies are 2N + O(a^2) and equal after rounding."""
    pb = family.problem
    if s.two_sided:                                                   # (110) - 2N
        m = pb.N - s.n
        return 2.0 * (1 / s.delta - 1 / (s.n + s.delta) + 1 / s.delta_r - 1 / (m + s.delta_r))
    if s.delta is not None:
        return float(forms.s_energy_excess(s.delta, s.n, pb.N))
    if s.beta is not None and pb.a != 0.0 and math.isfinite(s.beta) and s.beta > 0:
        return float(forms.c_energy_excess(pb.a * math.log(s.beta), pb.N))
    return s.energy - 2 * pb.N


@criterion("energy")
def min_energy(family) -> int | None:
    """The minimum of the discrete fairing energy (87)/(89) over feasible members (end of 7.2);
    equal energies (near alpha = 1: 2N after rounding) by energy_excess."""
    ok = [(s.energy, i) for i, s in enumerate(family.solutions) if s.status == "ok"]
    if not ok:
        return None
    e_min = min(e for e, _ in ok)
    ties = [i for e, i in ok if e == e_min]
    if len(ties) == 1 and all(e == e for e, _ in ok):      # no NaN: the one least energy is min() of the triples
        return ties[0]
    sols = family.solutions
    return min((e, energy_excess(family, sols[i]), i) for e, i in ok)[2]


@criterion("limit")
def limit_consistent(family) -> int | None:
    """The member nearest (Hausdorff) the smooth LAC solving the same G1 problem (lacg1): the one
    that converges to it as N grows.  None, with a note on the family, where no smooth LAC of
    the family's shape exists (e.g. S-shaped for 0 <= alpha <= 1)."""
    from ..theory.limits import limit_member
    index, why = limit_member(family)
    if why:
        family.notes.append(why)
        family.no_choice = why
    return index


@criterion("two_sided")
def two_sided(family) -> int | None:
    """The two-sided S-dLAC (112) where the family has one that is ok (docs/two_sided_s.md: continuous
    in the data and converging to the smooth S-LAC like 1/N), else the minimum energy."""
    for i, s in enumerate(family.solutions):
        if s.two_sided and s.status == "ok":
            return i
    return min_energy(family)


ALWAYS_TWO_SIDED = ("limit", "two_sided")    # criteria that measure the two-sided member wherever it exists


def choose(family, name: str = "energy") -> int | None:
    if name not in CRITERIA:
        raise InputError(f"unknown choice criterion {name!r}; known: {', '.join(sorted(CRITERIA))}")
    return CRITERIA[name](family)
