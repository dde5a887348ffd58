"""C-shaped G1 data whose smooth LAC inflects (docs/two_sided_s.md, (114)-(116)).

Chord frame, C-shaped data: theta1 < theta0, the tangent turning clockwise by Theta = theta0 -
theta1.  The smooth C-LACs of the data (explorer.theory.lacg1.solve_c) form a one-parameter
family in b = log(q_end / q_0); as b -> +inf (-inf) the curvature at the end (start) tends to 0
and the curve tends to one branch of (76) with its inflection at that end, whose chord leaves
the start at

    A_end = theta1 + arg I(Theta),     A_start = theta0 - arg I(Theta),     I(P) = int_0^P psi^p e^{i psi} d psi   (114)

(p = 1/a; I is lacg1.s_branch, here by its power series (118) to stay free of scipy).  A C-LAC solves the data when the chord direction 0 lies
between the two limits,

    min(A_end, A_start) <= 0 <= max(A_end, A_start),                                            (115)

and otherwise no C-LAC does: the smooth LAC of the data is S-shaped, it inflects (for alpha < 0
or alpha > 1, where (76) exists; for 0 <= alpha <= 1 I(Theta) diverges, A_end -> theta1 and
A_start -> theta0, and (115) always holds).  `inflects` is the negation of (115),

    inflects = C-shaped data, alpha < 0 or alpha > 1, and 0 outside [min(A), max(A)].            (116)

Tested against solve_c's root count and solve_s on random data (tests/test_inflecting.py).
"""
from __future__ import annotations

import numpy as np

SERIES = 80                 # terms of (118): P^k / k! below 1e-16 of the largest for P <= 4 pi


def branch_integral(P, p: float, scaled: bool = False) -> np.ndarray:
    """I(P) = int_0^P psi^p e^{i psi} d psi (p > -1, P >= 0) by its power series

        I(P) = sum_{k >= 0} i^k P^(p + k + 1) / (k! (p + k + 1))                                 (118)

    (term-by-term integration of e^{i psi}); vectorised over P.  scaled: I(P) / P^(p + 1), which
    stays in float64 for p -> inf (alpha -> 1+, docs/two_sided_s.md (127))."""
    P = np.atleast_1d(np.asarray(P, float))
    k = np.arange(SERIES, dtype=float)
    logfact = np.concatenate([[0.0], np.cumsum(np.log(k[1:]))])
    with np.errstate(divide="ignore"):
        mag = np.exp((k[None, :] + (0.0 if scaled else p + 1)) * np.log(P[:, None]) - logfact[None, :]) / (p + k[None, :] + 1)
    return np.sum(mag * (1j ** (k % 4))[None, :], axis=1)


ALPHA_BELOW = -2e-9         # alpha < this (docs/two_sided_s.md (119)-(121): delta* and (118) near p = -1).  Above
                            # it the two-sided member of (112) degenerates: delta* ~ -alpha/2, energy ~ 4/delta*
                            # (4e9 at alpha = -2e-9), every segment but the inflection edge's below 1e-10 of the
                            # chord and theta_I ~ alpha; the solve finds it down to -2e-9 (not at -1e-9), and from
                            # alpha ~ -1e-16 on p = 1/(alpha - 1) rounds to -1 ((118)'s 1/(p + 1) and (109)'s pole
                            # divide by zero).  Such alpha is taken as alpha = 0, where no smooth S-LAC exists.
ALPHA_ABOVE = 1.0           # alpha > this: every alpha > 1 ((122)-(127): (97) scaled, (118) scaled near p = inf)


def has_smooth_s(alpha) -> np.ndarray:
    """alpha < 0 or alpha > 1, where (76), delta* (109)/(109') and (116) exist (all of it:
    docs/two_sided_s.md (119)-(127) keep delta*, (97) and (118) in float64 near 0 and 1), but
    for alpha in [ALPHA_BELOW, 0), which float64 cannot tell from alpha = 0."""
    a = np.asarray(alpha, float)
    return np.isfinite(a) & ((a < ALPHA_BELOW) | (a > ALPHA_ABOVE))


def inflects(theta0, theta1, alpha) -> np.ndarray:
    """(116) for C-shaped chord-frame data (arrays): True where no smooth C-LAC solves the data
    and its smooth LAC is S-shaped."""
    t0, t1 = np.atleast_1d(np.asarray(theta0, float)), np.atleast_1d(np.asarray(theta1, float))
    al = np.broadcast_to(np.asarray(alpha, float), t0.shape)
    out = np.zeros(t0.shape, bool)
    has_s = has_smooth_s(al)
    Th = t0 - t1
    for a in np.unique(al[has_s]):
        i = np.flatnonzero(has_s & (al == a) & (Th > 0))
        if not len(i):
            continue
        I = branch_integral(Th[i], 1.0 / (a - 1.0), scaled=True)          # arg only: I / Theta^(p+1)
        arg = Th[i] / 2 + np.angle(I * np.exp(-0.5j * Th[i]))             # unwrapped about Theta / 2
        A_end, A_start = t1[i] + arg, t0[i] - arg                         # (114)
        out[i] = ~((np.minimum(A_end, A_start) <= 0) & (0 <= np.maximum(A_end, A_start)))   # (115), (116)
    return out
