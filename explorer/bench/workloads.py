"""The seeded workloads of `dlac bench`, identical for every backend.

    eval_workload(N, points)            s_evaluate inputs: candidates x POINTS_PER_CANDIDATE deltas
    g1_problems(count, shape, N, ...)   random G1 problems of one shape (Problems columns)
    s_workload(count, alphas)           S problems -> the candidates a sweep solves (inside (85))
    s_problems(count, alphas)           the same problems as s_family_solve takes them
    c_workload(count, alphas)           C problems -> the curves of c_solve
    sweep_scene_text(count, shape)      a scene file whose [sweep] expands to `count` problems
"""
from __future__ import annotations

import math

import numpy as np

from ..model import forms
from ..model.problems import Problems
from ..pipeline.candidates import c_inputs, s_candidates, solvable

ALPHAS = (-2.0 / 3.0, -0.5, -2.0, 0.5, 1.5, 3.0)
# S family solve workload mixes: the design range of LACs (alpha < 1) and alpha > 1; with one
# sign change of the coefficients (80) has at most one root per n for either (s_root_bound), so
# the signs at the tail bounds decide and no grid is needed
S_MIXES = (("alpha<1", (-2.0 / 3.0, -0.5, -2.0, 0.5)), ("alpha>1", (1.5, 3.0)))
POINTS_PER_CANDIDATE = 16
# the end-to-end scenes: slopes of both mixes, tangents on a grid of degrees
SWEEP_ALPHAS = ("-2", "-1", "-2/3", "-1/2", "-1/4", "1/4", "1/2", "3/2", "2", "3")


def eval_workload(N: int, points: int, seed: int = 1):
    """Candidates of one N with POINTS_PER_CANDIDATE deltas each, about `points` in all."""
    rng = np.random.default_rng(seed + N)
    C = max(1, math.ceil(points / POINTS_PER_CANDIDATE))
    theta0, theta1 = rng.uniform(0.05, 1.45, C), rng.uniform(0.05, 1.45, C)
    n = rng.integers(1, N, C)
    kappa, theta_i, status = forms.s_candidates(theta0, theta1, np.full(C, N), n)
    p = forms.p_of(rng.choice(ALPHAS, C) - 1.0)
    delta = np.exp(rng.uniform(-6.0, 6.0, (C, POINTS_PER_CANDIDATE)))
    return (delta, n, np.full(C, N), theta_i, kappa, p, np.ones(C), status)


def g1_problems(count: int, shape: str, N: int, seed: int = 2, alphas=ALPHAS) -> Problems:
    """Random G1 problems of one shape on random chords; alpha from `alphas`."""
    rng = np.random.default_rng(seed)
    x0, y0 = rng.uniform(-2, 2, (2, count))
    ang, length = rng.uniform(-math.pi, math.pi, count), rng.uniform(0.2, 5.0, count)
    t0, t1 = rng.uniform(0.05, 1.45, (2, count))
    t1 = -t1 if shape == "S" else t1                    # S: tangents on opposite sides of the chord
    return Problems.of(x0=x0, y0=y0, theta0=ang + t0, x1=x0 + length * np.cos(ang), y1=y0 + length * np.sin(ang),
                       theta1=ang - t1, alpha=rng.choice(alphas, count), N=np.full(count, N))


def s_workload(count: int, N: int = 39, alphas=ALPHAS):
    """S-shaped problems and the candidates a sweep solves for them (inside (85)), built by the
    pipeline (explorer.pipeline.candidates): what the S kernel stage takes."""
    pbs = g1_problems(count, "S", N, seed=3, alphas=alphas)
    frames = pbs.frames()
    assert np.all(frames.is_s)
    cands = s_candidates(pbs, frames, np.arange(count), every_n=False)
    return dict(problems=pbs, frames=frames, rows=np.arange(count),
                cands=cands.take(np.flatnonzero(solvable(cands, all_n=False))), count=count)


def s_problems(count: int, N: int = 39, alphas=ALPHAS) -> dict:
    """The S problems of s_workload as the arrays of s_family_solve: theta0, theta1 (the
    normalised frame's), N, p = 1/a, ell = 1 (the unit chord, as the pipeline solves)."""
    pbs = g1_problems(count, "S", N, seed=3, alphas=alphas)
    frames = pbs.frames()
    return dict(theta0=frames.theta0, theta1=frames.theta1, N=pbs.N, p=1.0 / pbs.a, ell=np.ones(count))


def c_workload(count: int, N: int = 300, alphas=ALPHAS):
    """C-shaped problems and their curves (unit chord, as the pipeline solves them)."""
    pbs = g1_problems(count, "C", N, seed=4, alphas=alphas)
    return dict(problems=pbs, curves=c_inputs(pbs, pbs.frames(), np.arange(count)), count=count)


def sweep_scene_text(count: int, shape: str) -> str:
    """A scene whose [sweep] is theta0 x theta1 x alpha with `count` problems (a multiple of
    the ten SWEEP_ALPHAS): S-shaped at N = 39, C-shaped at N = 300."""
    per = max(1, count // len(SWEEP_ALPHAS))
    n0 = int(round(math.sqrt(per)))
    while per % n0:
        n0 -= 1
    n1 = per // n0
    N, t1 = (39, "{ start = 5, stop = 85, num = %d }" % n1) if shape == "S" else \
        (300, "{ start = -5, stop = -85, num = %d }" % n1)
    alphas = ", ".join(f'"{a}"' for a in SWEEP_ALPHAS)
    return (f'title = "bench: {len(SWEEP_ALPHAS) * n0 * n1} {shape}-shaped problems"\n'
            f"[defaults]\nN = {N}\n[sweep]\ntheta0 = {{ start = 5, stop = 85, num = {n0} }}\n"
            f"theta1 = {t1}\nalpha = [{alphas}]\n")
