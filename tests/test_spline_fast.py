"""search="newton" (explorer.splines.newton): Newton on the tangents, one batch of stencils an
iteration.  Where J is smooth near the optimum (the scene's spiral-like and closed rows) it
reaches the grid search's optimum with fewer problems; the flat span solve matches the
tables of solve_pairs; bad options give one clear error."""
from __future__ import annotations

import numpy as np
import pytest

import explorer
from explorer import InputError
from explorer.cli import main
from explorer.io.scene import load_scene
from explorer.splines import SearchOptions
from explorer.splines.newton import STENCIL, probe
from explorer.splines.search import joint_spans, scale_of, start_tangents
from explorer.splines.spans import solve_flat, solve_pairs
from kernels import available_backends

FAST = next((b for b in ("opencl:pocl:0", "warp:cpu") if b in available_backends()), "numpy")
SCENE = "scenes/spline.toml"


def scene_spline(name):
    return next(sp for sp in load_scene(SCENE).splines if sp.name == name)


@pytest.mark.parametrize("name", ["spiral-like row", "closed row"])
def test_newton_reaches_the_grid_optimum(name):
    spec = scene_spline(name)
    grid = explorer.splines.solve(spec, FAST, SearchOptions(search="grid"))
    fast = explorer.splines.solve(spec, FAST, SearchOptions(search="newton"))
    assert fast.converged and "Newton" in fast.stop_reason
    assert fast.energy <= grid.energy * (1 + 1e-6)
    d = np.angle(np.exp(1j * (fast.tangents - grid.tangents)))
    assert np.max(np.abs(d)) < 1e-4
    # no larger jumps, down to the float64 floor that both G2 polishes reach (~1e-15)
    assert np.max(np.abs(fast.joint_curvature_jumps)) <= np.max(np.abs(grid.joint_curvature_jumps)) * (1 + 1e-3) + 1e-13
    assert fast.problems_solved < grid.problems_solved


def test_flat_solve_matches_the_pair_tables():
    spec = scene_spline("spiral-like row")
    phi = start_tangents(spec, "circle")
    s0, s1 = spec.span_points()
    K = spec.span_count
    off = np.array([-0.05, 0.0, 0.07])
    A = [phi[s0[j]] + off for j in range(K)]
    B = [phi[s1[j]] + off[::-1] for j in range(K)]
    pairs = solve_pairs(spec.points, s0, s1, spec.N, spec.alpha, A, B, FAST)
    span = np.repeat(np.arange(K), 9)
    t0 = np.concatenate([np.repeat(a, 3) for a in A])
    t1 = np.concatenate([np.tile(b, 3) for b in B])
    ex, c0, c1, ci, code = solve_flat(spec.points, s0, s1, spec.N, spec.alpha, span, t0, t1, FAST)
    assert np.array_equal(np.isfinite(ex), np.isfinite(np.concatenate([e.ravel() for e in pairs.excess])))
    for flat, tab in ((ex, pairs.excess), (c0, pairs.c0), (c1, pairs.c1), (ci, pairs.ci)):
        ref = np.concatenate([t.ravel() for t in tab])
        ok = np.isfinite(ref)
        assert np.allclose(flat[ok], ref[ok], rtol=1e-12, atol=1e-14)
    assert np.all((code >= 0) == np.isfinite(ex))


def test_stencil_gradient_against_differences_of_J():
    """The stencil's J at the centre is the true J, and its gradient matches central differences
    of J over a 100x larger step (a smooth optimum's neighbourhood: the spiral-like row)."""
    from explorer.splines.newton import gradient_hessian
    spec = scene_spline("spiral-like row")
    phi = explorer.splines.solve(spec, FAST, SearchOptions(search="newton")).tangents + 0.01
    lam = spec.weight * scale_of(spec) ** 2
    into, out = joint_spans(spec)
    h = 1e-4
    P = spec.point_count
    rows = np.vstack([phi] + [phi + s * h * np.eye(P)[i] for i in range(P) for s in (1, -1)])
    sts, n = probe(spec, rows, 1e-6, FAST, lam, 0.0, into, out)
    assert n == len(rows) * spec.span_count * len(STENCIL)
    assert sts[0].J == pytest.approx(explorer.splines.evaluate(spec, phi, FAST).energy, rel=1e-12)
    g, H = gradient_hessian(sts[0], spec, lam, into, out)
    fd = np.array([(sts[1 + 2 * i].J - sts[2 + 2 * i].J) / (2 * h) for i in range(P)])
    assert np.allclose(g, fd, rtol=1e-3, atol=1e-6 * np.max(np.abs(fd)))
    assert np.allclose(H, H.T)


def test_bad_search_options(tmp_path, capsys):
    with pytest.raises(InputError, match="search must be one of auto, direct, fast, grid, newton"):
        explorer.spline([[0, 0], [1, 0.3], [2, 0]], alpha=-1, N=9, search="quick")
    with pytest.raises(InputError, match="eps must be in"):
        explorer.spline([[0, 0], [1, 0.3], [2, 0]], alpha=-1, N=9, search="newton", eps=0.5)


def test_cli_spline_newton(tmp_path, capsys):
    import json
    scene = tmp_path / "s.toml"
    scene.write_text('[[spline]]\nname = "arc"\npoints = [[0, 0], [1, 0.5], [2, 0.6], [3, 0.3]]\nalpha = -1\nN = 15\n')
    assert main(["spline", str(scene), "--backend", FAST, "--search", "newton", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)[0]
    assert d["converged"] and len(d["tangents"]) == 4
    assert main(["spline", str(scene), "--search", "quick"]) == 2
    assert "invalid choice" in capsys.readouterr().err


@pytest.mark.parametrize("P, closed", [(7, False), (9, True), (10, True), (11, True), (4, True)])
def test_colours_are_three_apart(P, closed):
    """The coordinate rounds move one colour's points at once: every point in one class, the
    points of a class at least three apart (cyclically where closed)."""
    from explorer.model.splinespec import SplineSpec
    from explorer.splines.newton import colours
    th = np.linspace(0, 2 * np.pi, P, endpoint=False) if closed else np.linspace(0, 2, P)
    spec = SplineSpec.make(np.stack([np.cos(th), np.sin(th)], 1), alpha=-1, N=9, closed=closed)
    cls = colours(spec)
    assert sorted(np.concatenate(cls).tolist()) == list(range(P))
    for c in cls:
        d = np.abs(c[:, None] - c[None, :])
        if closed:
            d = np.minimum(d, P - d)
        assert np.all((d >= 3) | (d == 0))
