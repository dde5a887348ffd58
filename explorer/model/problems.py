"""Many G1 problems as columns (struct of arrays): what a scene expands to and the pipeline takes.

    Problems.of(x0=..., y0=..., theta0=..., x1=..., y1=..., theta1=..., alpha=..., N=..., names=...)
    Problems.from_list([G1Problem, ...])
    len(p), p[i] -> G1Problem, iter(p), p.take(idx), Problems.concat([...])

No Python object per problem: a G1Problem is made only where a caller indexes or iterates.
Names are a small table (`names`) and a code per problem (`name_code`), as a scene gives one
name to every problem of an entry.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from collections.abc import Iterable

import numpy as np

from .errors import InputError
from .forms import p_of
from .problem import MAX_N, VALUE_KEYS, Frames, G1Problem, first_invalid, frames_of

COLUMNS = VALUE_KEYS + ("N",)


@dataclass(frozen=True, eq=False)
class Problems:
    x0: np.ndarray
    y0: np.ndarray
    theta0: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    theta1: np.ndarray
    alpha: np.ndarray
    N: np.ndarray                # int64
    name_code: np.ndarray        # int32, index into names
    names: tuple = ("",)

    @classmethod
    def of(cls, *, names=None, name_code=None, validate: bool = True, **cols) -> "Problems":
        """Columns (broadcast to one length) -> Problems, checked as G1Problem checks one."""
        missing = [k for k in COLUMNS if k not in cols]
        if missing:
            raise InputError(f"missing problem column {missing[0]!r}")
        arrays = np.broadcast_arrays(*(np.asarray(cols[k]) for k in COLUMNS))
        values = {k: np.ascontiguousarray(a, np.float64) for k, a in zip(VALUE_KEYS, arrays)}
        Nf = np.asarray(arrays[-1])
        if Nf.dtype.kind not in "iuf" or Nf.dtype.kind == "f" and np.any(np.abs(Nf) > MAX_N):
            Nf = np.asarray(Nf, object)
            i = int(next((i for i, v in enumerate(Nf.ravel()) if not (isinstance(v, (int, float, np.integer, np.floating))
                                                                   and not isinstance(v, bool) and abs(v) <= MAX_N)), 0))
            raise InputError(f"problem {i + 1}: N must be an integer in 2 .. {MAX_N}, got {Nf.ravel()[i]!r}")
        with np.errstate(invalid="ignore"):
            N = Nf.astype(np.int64)
        if Nf.dtype.kind == "f" and not np.all(np.isfinite(Nf) & (N == Nf)):
            i = int(np.flatnonzero(~(np.isfinite(Nf) & (N == Nf)))[0])
            raise InputError(f"problem {i + 1}: N must be an integer >= 2 (N + 2 vertices), got {Nf[i]!r}")
        names = tuple(names) if names is not None else ("",)
        code = (np.zeros(len(N), np.int32) if name_code is None
                else np.ascontiguousarray(np.broadcast_to(name_code, N.shape), np.int32))
        out = cls(**values, N=np.ascontiguousarray(N), name_code=code, names=names)
        if validate:
            out.validate()
        return out

    @classmethod
    def from_list(cls, problems: Iterable[G1Problem]) -> "Problems":
        problems = list(problems)
        names = sorted({pb.name for pb in problems}) or [""]
        index = {n: i for i, n in enumerate(names)}
        cols = {k: np.array([float(getattr(pb, k)) for pb in problems], np.float64) for k in VALUE_KEYS}
        cols["N"] = np.array([pb.N for pb in problems], np.int64)
        return cls.of(**cols, names=names, name_code=np.array([index[pb.name] for pb in problems], np.int32),
                      validate=False)

    @staticmethod
    def concat(parts: list["Problems"]) -> "Problems":
        if not parts:
            return Problems.empty()
        names = sorted({n for p in parts for n in p.names})
        index = {n: i for i, n in enumerate(names)}
        codes = [np.array([index[n] for n in p.names], np.int32)[p.name_code] for p in parts]
        cols = {k: np.concatenate([getattr(p, k) for p in parts]) for k in COLUMNS}
        return Problems(**cols, name_code=np.concatenate(codes), names=tuple(names))

    @staticmethod
    def empty() -> "Problems":
        z = np.zeros(0)
        return Problems(z, z, z, z, z, z, z, np.zeros(0, np.int64), np.zeros(0, np.int32))

    def validate(self) -> None:
        """DLACError naming the first invalid problem (and its name, where it has one)."""
        bad = first_invalid(*(getattr(self, k) for k in VALUE_KEYS), self.N)
        if bad:
            i, why = bad
            name = self.name(i)
            raise InputError(f"problem {i + 1}{f' ({name})' if name else ''}: {why}")

    def __len__(self) -> int:
        return len(self.N)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return self.take(np.arange(len(self))[i])
        i = int(i)
        if i < 0:
            i += len(self)
        return G1Problem(*(float(getattr(self, k)[i]) for k in VALUE_KEYS), int(self.N[i]), self.name(i))

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def name(self, i: int) -> str:
        return self.names[int(self.name_code[i])]

    def take(self, idx) -> "Problems":
        idx = np.asarray(idx)
        out = Problems(**{k: getattr(self, k)[idx] for k in COLUMNS}, name_code=self.name_code[idx],
                       names=self.names)
        frames = self.__dict__.get("_frames")
        if frames is not None:                          # a sweep's chunks reuse the plan's frames
            object.__setattr__(out, "_frames", frames.take(idx))
        return out

    @functools.cached_property
    def a(self) -> np.ndarray:
        """a = alpha - 1 per problem, the exponent of (74) (the C kernels take it), computed once."""
        return self.alpha - 1.0

    @functools.cached_property
    def p(self) -> np.ndarray:
        """p = 1/a per problem, the exponent of (78) (the S kernels take it; +-inf at alpha = 1),
        computed once (explorer.model.forms.p_of)."""
        return p_of(self.a)

    def frames(self) -> Frames:
        """The problems' Frames, computed once (the columns are not changed in place)."""
        frames = self.__dict__.get("_frames")
        if frames is None:
            frames = frames_of(self.x0, self.y0, self.theta0, self.x1, self.y1, self.theta1)
            object.__setattr__(self, "_frames", frames)
        return frames

def as_problems(problems) -> Problems:
    """Problems, or a list of G1Problem made into Problems (anything else: DLACError)."""
    if isinstance(problems, Problems):
        return problems
    if isinstance(problems, G1Problem):
        return Problems.from_list([problems])
    if isinstance(problems, (str, bytes, dict)) or not isinstance(problems, Iterable):
        raise InputError(f"problems must be a sequence of explorer.G1Problem (or Problems), got {problems!r}"[:200])
    problems = list(problems)
    bad = [i for i, pb in enumerate(problems) if not isinstance(pb, G1Problem)]
    if bad:
        raise InputError(f"problem {bad[0] + 1} must be an explorer.G1Problem, got {problems[bad[0]]!r}"[:200])
    return Problems.from_list(problems)
