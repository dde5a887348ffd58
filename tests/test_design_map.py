"""The design map (explorer.pipeline.design): a theta0 x theta1 grid solved as one batch, its
cells against `dlac sweep`'s Parquet rows of the same problems, `dlac render --map
--resolution`, and the live viewer's map (hover shows a cell's numbers, a click loads it)."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest

from explorer.cli import main
from explorer.io.scene import load_scene
from explorer.pipeline.design import design_cells, grid_axes, grid_problems
from kernels.status import STATUS, STATUS_NAMES
from render_support import ROOT, color_mask, load_png

GRID_SCENE = """title = "design map grid"
angles = "degrees"
[defaults]
alpha = "-2/3"
N = 16
start = [0.0, 0.0]
end = [1.0, 0.0]
[sweep]
theta0 = { start = -80, stop = 80, num = 32 }
theta1 = { start = -80, stop = 80, num = 32 }
"""


def test_map_cells_equal_the_sweep_rows_of_the_same_problems(tmp_path):
    scene_path = tmp_path / "grid.toml"
    scene_path.write_text(GRID_SCENE)
    out = tmp_path / "grid.parquet"
    assert main(["sweep", str(scene_path), "-o", str(out), "--backend", "numpy", "--quiet"]) == 0
    scene = load_scene(scene_path)
    t0, t1 = grid_axes(scene.problems, 32)
    assert np.allclose(t0, np.linspace(-80, 80, 32)) and np.allclose(t1, t0)
    grid = grid_problems(t0, t1, -2 / 3, 16)
    for k in ("theta0", "theta1", "alpha", "N", "x1"):           # the scene's sweep order
        assert np.allclose(getattr(grid, k), getattr(scene.problems, k), rtol=0, atol=1e-15)
    cells = design_cells(t0, t1, -2 / 3, 16, backend="numpy")
    tab = pq.read_table(out).to_pydict()
    P = 32 * 32
    prob = np.asarray(tab["problem"])
    status = np.asarray(tab["status"], dtype=object)
    count = np.bincount(prob[status == "ok"], minlength=P)
    energy = np.full(P, np.nan)
    n = np.full(P, -1)
    for i in np.flatnonzero(np.asarray(tab["chosen"])):
        energy[prob[i]], n[prob[i]] = tab["energy"][i], tab["n"][i] if tab["shape"][i] == "S" else -1
    why = np.full(P, "ok", dtype=object)
    for i in np.flatnonzero(np.asarray([r is not None for r in tab["reason"]])):
        why[prob[i]] = status[i]
    assert np.array_equal(cells.count.ravel(), count)
    assert np.array_equal(np.isnan(cells.energy.ravel()), np.isnan(energy))
    assert np.array_equal(cells.energy.ravel()[~np.isnan(energy)], energy[~np.isnan(energy)])
    assert np.array_equal(cells.n.ravel(), n)
    assert list(np.asarray(STATUS_NAMES, dtype=object)[cells.status.ravel()]) == list(why)
    shape = np.full(P, "", dtype=object)
    shape[prob] = np.asarray(tab["shape"], dtype=object)
    assert list(np.where(cells.shape.ravel() == 0, "S", "C")) == list(shape)
    # the grid is worth mapping: both shapes, members and problems without one
    assert 0 < np.sum(count > 0) < P and set(shape) == {"S", "C"} and len(set(why)) >= 2


def test_a_straight_cell_says_so():
    cells = design_cells([-10.0, 0.0, 10.0], [0.0, 20.0], 0.5, 12)
    assert STATUS_NAMES[cells.status[1, 0]] == "straight_segment" and cells.count[1, 0] == 0
    assert np.array_equal(cells.count > 0, cells.status == STATUS["ok"])


@pytest.mark.parametrize("value", ["abc", "1", "2000", "-3", "8.5", ""])
def test_render_resolution_is_checked_in_one_line(tmp_path, capsys, value):
    out = tmp_path / "m.png"
    rc = main(["render", "design_space", "--map", "--resolution", value, "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--resolution must be an integer in 2 .. 1024" in err[0]
    assert not out.exists()


def test_render_resolution_needs_the_map(tmp_path, capsys):
    rc = main(["render", "design_space", "--resolution", "8", "-o", str(tmp_path / "m.png")])
    assert rc == 2 and "give --map too" in capsys.readouterr().err


def test_render_resolution_draws_the_solved_grid(tmp_path, gl):
    from explorer.figure import FigureOptions, figure_for_scene, palette as P, render_canvas
    from explorer.figure.design_map import DesignGrid
    scene = load_scene("design_space")
    t0, t1 = grid_axes(scene.problems, 24)
    g = DesignGrid.of(design_cells(t0, t1, -2 / 3, 24))
    canvas, info = figure_for_scene(scene, [], FigureOptions(map=True, design=g), (1200, 500))
    assert [k for k, _ in info.cards] == ["design"] and len(info.maps) == 2
    assert "feasible members" in canvas.strings and "log\u2081\u2080(E \u2212 2N)" in canvas.strings
    assert "no n inside (85)" in canvas.strings                 # the status legend
    img = render_canvas(canvas, gl)
    ax = info.maps[0][0]
    i, j = np.argwhere(g.count == 0)[0]                          # a cell without a member: its status colour
    x, y = int(ax.x(g.theta0[i])), int(ax.y(g.theta1[j]))
    assert color_mask(img[y - 2:y + 3, x - 2:x + 3], P.WHY_NONE[g.status[i, j]], 12).mean() > 0.6   # (hatched)
    rc = main(["render", "design_space", "--map", "--resolution", "24", "--size", "1200x800",
               "-o", str(tmp_path / "m.png")])
    assert rc == 0 and load_png(tmp_path / "m.png").shape == (800, 1200, 3)


def test_viewer_map_hover_and_click_load_the_cell_and_follow_alpha():
    from explorer.figure.figure import build_figure
    from explorer.viewer.state import ViewerState
    scene = load_scene(ROOT / "scenes" / "design_space.toml")
    st = ViewerState(scene.problems, "numpy", 0, sweep_axes=scene.sweep_axes, map_resolution=(8, 11))
    st.key("m")

    def frame():
        st.update_map()
        return build_figure("t", [st.family], st.options(), (1400, 900), sweep_axes=st.sweep_axes)[1]
    info = frame()
    ax, g = info.maps[1]
    assert g.count.shape == (8, 11) and np.allclose(g.theta0, np.linspace(10, 80, 8))
    x, y = float(ax.x(40.0)), float(ax.y(-15.0))
    st.move(x, y, info)
    hover = st.map_hover
    assert (hover["theta0"], hover["theta1"]) == pytest.approx((40.0, -15.0)) and hover["count"] >= 1
    st.press(x, y, info)
    st.release(x, y, info)
    pb = scene.problems[st.index]                               # the scene's own problem of that cell
    assert st.index != 0 and (math.degrees(pb.theta0), math.degrees(pb.theta1)) == pytest.approx((40.0, -15.0))
    # the map's cells are the paper's rows (two_sided="never", as `dlac sweep` by default); the
    # loaded family is the API's, which adds the two-sided S-dLAC where it is the least energy
    from explorer import solve_problems
    paper = solve_problems([pb], backend="numpy", two_sided="never")[0]
    assert len([s for s in paper.solutions if s.status == "ok"]) == hover["count"]
    assert paper.chosen.energy == hover["energy"]
    assert st.family.chosen.energy <= hover["energy"] or st.family.chosen.two_sided
    st.key("ctrl+z")
    assert st.index == 0
    key = st.map_key()
    st.key("1")
    st.key("right")                                             # alpha changed: the map follows
    info = frame()
    assert st.map_key() != key and info.maps[0][1].alpha == pytest.approx(st.edit.alpha)


def test_window_map_click_loads_what_the_hover_showed(xdisplay, tmp_path):
    shot = tmp_path / "map.png"
    env = {**os.environ, "DISPLAY": xdisplay}
    env.pop("WAYLAND_DISPLAY", None)
    r = subprocess.run([sys.executable, "-m", "explorer", "view", "figure11", "--size", "1200x800",
                        "--backend", "numpy", "--map-resolution", "16", "--screenshot", str(shot),
                        "--script", "m,hover:design:50:30,click:design:50:30"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    h = s["map_hover"]
    assert s["map"] and s["map_resolution"] == [16, 16] and s["gl_error"] == "GL_NO_ERROR"
    assert abs(h["theta0"] - 50) < 6.1 and abs(h["theta1"] - 30) < 1.1     # the cell nearest (50, 30)
    assert (s["theta0"], s["theta1"]) == pytest.approx((h["theta0"], h["theta1"]), abs=1e-9)
    assert (s["alpha"], s["N"]) == (h["alpha"], h["N"]) and s["feasible"] == h["count"] >= 1
    assert s["energy"] == pytest.approx(h["energy"], rel=1e-12) and s["chosen_n"] == h["n"]
    assert s["undo"] == 1


def test_view_map_resolution_is_checked(capsys):
    rc = main(["view", "figure11", "--map-resolution", "x"])
    assert rc == 2 and "--map-resolution must be an integer" in capsys.readouterr().err


@pytest.mark.parametrize("alpha, N, start, end", [(-2 / 3, 16, (0.0, 0.0), (1.0, 0.0)), (0.5, 7, (0.2, -1.0), (3.0, 2.0)),
                                                  (1.7, 30, (1e8, 0.0), (1e8 + 1e-3, 0.0)), (-5.0, 3, (0.0, 0.0), (0.0, 1.0)),
                                                  (1.0, 12, (0.0, 0.0), (1.0, 0.0))])
def test_the_maps_own_path_gives_the_cells_of_the_whole_batch(alpha, N, start, end):
    """design_cells' map-only path (cell_columns: the batch's stages without its sorted table)
    equals map_cells of solve_batch cell by cell: statuses of every kind (straight cells, the
    grid through 0, 0), far-off ends, alpha = 1 (solved by solve_batch itself)."""
    from explorer.pipeline.design import map_cells
    from explorer.pipeline.solve import solve_batch
    ax0, ax1 = np.linspace(-180, 180, 25), np.linspace(-90, 90, 19)
    got = design_cells(ax0, ax1, alpha, N, start, end, backend="numpy")
    want = map_cells(solve_batch(grid_problems(ax0, ax1, alpha, N, start, end), "numpy", straight="skip"),
                     ax0, ax1, alpha, N, start, end)
    for k in ("shape", "count", "energy", "excess", "n", "status"):
        assert np.array_equal(getattr(got, k), getattr(want, k), equal_nan=True), k
    assert np.any(got.count > 0) and len(np.unique(got.status)) >= 3


def _cells_via_gpu_paths():
    from kernels import available_backends
    names = [b for b in available_backends() if b.startswith("opencl:")][:1]
    if not names:
        return []
    from kernels.opencl.backend import OpenCLBackend, opencl_devices
    return [OpenCLBackend(names[0], dict(opencl_devices())[names[0]], False, as_gpu=True)]


@pytest.mark.parametrize("backend", ["numpy", "opencl:pocl:0", "warp:cpu", "gpu-path", "gpu-rows", "warp-on-device"])
@pytest.mark.parametrize("alpha, N, start, end", [(-2 / 3, 16, (0.0, 0.0), (1.0, 0.0)), (1.7, 30, (1e10, 0.0), (1e10 + 1e-3, 0.0)),
                                                  (0.5, 7, (1e300, 0.0), (1.2e300, 0.0))])
def test_the_cells_fetch_equals_the_batch_on_every_backend(backend, alpha, N, start, end):
    """design_cells through backend.s_family_cells (the summary per problem; GPUs: on the
    device, OpenCL's GPU path run here on its CPU driver) equals map_cells of the same backend's
    solve_batch cell by cell, including the cells whose rows the host checks (ends far off: the
    collapse check; ends near the float range: q_0 l overflows)."""
    from explorer.pipeline.design import cell_columns, map_cells, s_cells
    from explorer.pipeline.solve import solve_batch
    from kernels import available_backends, get_backend
    if backend in ("gpu-path", "gpu-rows"):       # OpenCL GPUs' routes: DLAC_MAP_ROUTE=family / rows
        bes = _cells_via_gpu_paths()
        if not bes:
            pytest.skip("no OpenCL device")
        be = bes[0]
        be.cells_on_device = backend == "gpu-rows"
    elif backend == "warp-on-device":                 # Warp's CUDA paths (c_cells, s_cells_of_rows) on its CPU
        if "warp:cpu" not in available_backends():
            pytest.skip("warp is not installed here")
        be = type(get_backend("warp:cpu")).__new__(type(get_backend("warp:cpu")))
        be.__dict__.update(get_backend("warp:cpu").__dict__, c_on_device=True, cells_on_device=True)
    elif backend not in available_backends():
        pytest.skip(f"{backend} is not installed here")
    else:
        be = get_backend(backend)
    ax0, ax1 = np.linspace(-170, 170, 21), np.linspace(-89, 89, 17)
    got = design_cells(ax0, ax1, alpha, N, start, end, backend=be)
    want = map_cells(solve_batch(grid_problems(ax0, ax1, alpha, N, start, end), be, straight="skip"),
                     ax0, ax1, alpha, N, start, end)
    for k in ("shape", "count", "energy", "excess", "n", "status"):
        assert np.array_equal(getattr(got, k), getattr(want, k), equal_nan=True), k
    assert np.any(got.count > 0)
    pb = grid_problems(ax0, ax1, alpha, N, start, end)
    assert cell_columns(pb, be) is not None
    fr = pb.frames()
    sc, checked, again = s_cells(pb, fr, np.flatnonzero(fr.is_s & ~fr.straight), be)
    if start[0] == 1e10:                         # the host's checks taken on rows the device sent back
        assert np.any(sc.check != 0) and len(checked["problem"]) > 0
    assert not np.any(again & (sc.check != 0))   # a problem is taken from its rows once
    from explorer.pipeline.candidates import c_inputs
    from explorer.pipeline.design import c_cells
    cur = c_inputs(pb, fr, np.flatnonzero(~fr.is_s & ~fr.straight))
    checks = np.concatenate([cc.check for _, cc in c_cells(cur, pb, fr, be)])
    assert len(checks) == len(cur) and np.any(checks == 0)
    if start[0] == 1e10:                         # C curves the host solves again for their collapse check
        assert np.any(checks != 0)


def test_a_key_back_shows_the_map_kept_and_a_new_alpha_solves_it_again():
    """ViewerState keeps the last MAP_CACHE maps by (alpha, N, ends): a key back (or undo) to
    an alpha seen shows its map as it was; a new alpha solves a new one, the cells of
    design_cells at that alpha."""
    from explorer.viewer.state import MAP_CACHE, ViewerState
    scene = load_scene(ROOT / "scenes" / "design_space.toml")
    st = ViewerState(scene.problems, "numpy", 0, sweep_axes=scene.sweep_axes, map_resolution=(6, 7))
    st.key("m")
    st.key("1")                                        # alpha
    st.key("right")                                    # (alpha rounded to the step from here on)
    assert st.update_map()
    first, alpha0 = st.design, st.edit.alpha
    st.key("right")
    assert st.update_map() and st.design is not first and st.edit.alpha != alpha0
    e = st.edit
    fresh = design_cells(*st.map_axes, e.alpha, e.N, e.start, e.end, backend="numpy")
    assert np.array_equal(st.design.count, np.where(fresh.count >= 0, fresh.count, -1))
    st.key("left")
    assert st.edit.alpha == alpha0 and st.update_map() and st.design is first
    for _ in range(MAP_CACHE + 1):
        st.key("right")
        st.update_map()
    assert len(st._maps) == MAP_CACHE


def _cell_images_per_cell(g):
    """The design map's two images computed cell by cell as before the palette (count_rgb and
    energy_color of every cell, then the status colours): what _cells must draw."""
    from explorer.figure import design_map as D, palette as P
    rgb = D.count_rgb(g.shape, g.count)
    none = g.count <= 0
    if g.status is None:
        rgb[none] = P.NONE[:3]
    else:
        for k, (name, col) in enumerate(P.WHY_NONE.items()):
            rgb[none & (np.asarray(g.status, object) == name)] = col[:3]
        rgb[g.count < 0] = P.NONE[:3]
    exc = g.excess if g.excess is not None else g.energy - 2.0 * g.N
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.log10(np.maximum(exc, D.EXCESS_FLOOR))
    fin = v[np.isfinite(g.energy)]
    lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (0.0, 1.0)
    if hi <= lo:
        lo, hi = lo - 0.5, lo + 0.5
    c = P.energy_color(np.nan_to_num((v - lo) / (hi - lo), nan=0.0))
    erg = np.where(np.isfinite(g.energy)[..., None], c, np.asarray(P.NONE[:3]))
    if g.status is None:
        erg[none] = P.NONE[:3]
    else:
        for name, col in P.WHY_NONE.items():
            erg[none & (np.asarray(g.status, object) == name)] = col[:3]
        erg[g.count < 0] = P.NONE[:3]

    def u8(a):
        img = P.to_u8(np.transpose(a, (1, 0, 2))[::-1])
        return np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return u8(rgb), u8(erg)


@pytest.mark.parametrize("alpha, N", [(-2 / 3, 24), (0.5, 12), (-1.5, 30)])
def test_design_map_images_are_the_per_cell_colours(alpha, N):
    """The count image drawn from a palette (each (status, shape, count) coloured once) and the
    energy image coloured only where there is an energy are, byte for byte, every cell's own
    colour; another alpha (other cells) gives another image, never the cached one."""
    from explorer.figure.canvas import Canvas
    from explorer.figure.design_map import DesignGrid, design_grid, draw_design_card
    from explorer.figure.layout import Rect
    from explorer.figure.style import Style
    from explorer import solve_problems
    t0, t1 = np.linspace(-80, 80, 23), np.linspace(-70, 85, 19)
    grids = [DesignGrid.of(design_cells(t0, t1, alpha, N, backend="numpy"))]
    pbs = grid_problems(t0[::4], t1[::4], alpha, N, (0.0, 0.0), (1.0, 0.0))
    grids.append(design_grid(solve_problems(pbs, backend="numpy", two_sided="never")))   # a sweep's cells
    seen = []
    for g in grids:
        want = _cell_images_per_cell(g)
        cv = Canvas(1400, 600)
        draw_design_card(cv, Rect(0, 0, 1400, 600), Style.for_size(1400, 600), "design", g)
        got = [img for _, (x, y, w, h, img, smooth) in cv.layers[1].images]
        assert len(got) == 2
        for a, b in zip(got, want):
            assert a.dtype == np.uint8 and a.shape == b.shape and np.array_equal(a, b)
        seen.append(got[0].tobytes())
    assert len(set(seen)) == len(seen)


def test_colour_ramps_channel_by_channel_are_the_broadcast_formula():
    """palette._ramp computes stops[i] (1 - f) + stops[i + 1] f one channel at a time: the same
    bits as the broadcast expression, at the stops, between them, outside [0, 1] and for 0-d,
    1-d and 2-d t."""
    from explorer.figure import palette as P
    rng = np.random.default_rng(3)
    for stops in (P._PLASMA[1:9], P._POS, P._NEG):
        for t in (np.float64(0.3), np.linspace(-0.5, 1.5, 1001), rng.random((37, 41)),
                  np.arange(len(stops)) / (len(stops) - 1)):
            u = np.clip(np.asarray(t, float), 0.0, 1.0) * (len(stops) - 1)
            i = np.minimum(u.astype(int), len(stops) - 2)
            f = (u - i)[..., None]
            want = stops[i] * (1 - f) + stops[i + 1] * f
            got = P._ramp(stops, t)
            assert got.shape == want.shape and np.array_equal(got, want)


def test_map_route_from_the_environment():
    """DLAC_MAP_ROUTE picks OpenCL GPUs' S route of the map (family by default); a bad value is an
    InputError (one line, exit 2)."""
    from kernels.errors import InputError
    from kernels.opencl.backend import map_route
    assert map_route({}) == "family" and map_route({"DLAC_MAP_ROUTE": " Rows "}) == "rows"
    assert map_route({"DLAC_MAP_ROUTE": "family"}) == "family"
    with pytest.raises(InputError, match="DLAC_MAP_ROUTE"):
        map_route({"DLAC_MAP_ROUTE": "fast"})
    from kernels import available_backends
    names = [b for b in available_backends() if b.startswith("opencl:")][:1]
    if names:                                   # read on a CPU device too: never silently ignored
        r = subprocess.run([sys.executable, "-m", "explorer", "solve", "--scene", "figure11", "--backend", names[0]],
                           cwd=ROOT, env={**os.environ, "DLAC_MAP_ROUTE": "fast"}, capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 2 and r.stdout == "" and r.stderr.strip().count("\n") == 0, r.stderr
        assert "DLAC_MAP_ROUTE='fast'" in r.stderr


@pytest.mark.parametrize("alpha,N,ends", [(-2 / 3, 16, ((0.0, 0.0), (1.0, 0.0))), (0.4, 300, ((2.0, -1.0), (-3.0, 5.0))),
                                          (3.0, 7, ((0.0, 0.0), (1e-3, 2e-3)))])
def test_the_grids_estimate_by_cost_classes_is_the_whole_batchs(alpha, N, ends):
    """design_cells checks its estimate on one problem of each cost class, weighted
    (design.cost_classes): memory, work and the messages equal those of every problem; the
    kept grid's problems at a new alpha are those built afresh (columns and frames)."""
    from explorer.pipeline import design
    from explorer.pipeline.limits import estimate_batch
    from kernels import get_backend
    ax = np.linspace(-90, 90, 41)
    design._kept.clear()
    grid_problems(ax, ax, alpha + 0.25, N, *ends)                  # the grid kept at another alpha
    base = design._grid(ax, ax, N, *ends).problems
    pb = grid_problems(ax, ax, alpha, N, *ends)                    # ... and taken at this one
    assert pb.theta1 is base.theta1 and pb.frames() is base.frames() and len(design._kept) == 1
    design._kept.clear()
    fresh = grid_problems(ax, ax, alpha, N, *ends)                 # built afresh
    assert fresh.theta1 is not base.theta1
    for k in ("x0", "y0", "theta0", "x1", "y1", "theta1", "alpha", "N", "a", "p"):
        assert np.array_equal(getattr(pb, k), getattr(fresh, k)), k
    for k in ("theta0", "theta1", "ell", "is_s", "mirror", "straight", "chord_angle"):
        assert np.array_equal(getattr(pb.frames(), k), getattr(fresh.frames(), k)), k
    rows, counts = design.cost_classes(pb)
    assert counts.sum() == len(pb) and len(rows) < len(pb) / 10
    for name in ("numpy", "opencl:pocl:0"):
        try:
            be = get_backend(name)
        except Exception:  # noqa: BLE001 - PoCL not installed: numpy alone
            continue
        whole = estimate_batch(pb, pb.frames(), be, every_n=False, all_n=False)
        sub = pb.take(rows)
        part = estimate_batch(sub, sub.frames(), be, every_n=False, all_n=False, weights=counts)
        assert part.memory == pytest.approx(whole.memory, rel=1e-12) and part.work == pytest.approx(whole.work, rel=1e-12)
        assert (part.memory_what, part.work_what) == (whole.memory_what, whole.work_what)


def test_a_kept_grid_checks_each_new_alpha():
    from explorer.model.errors import InputError
    ax = np.linspace(-60, 60, 5)
    design_cells(ax, ax, -0.5, 12, backend="numpy")
    with pytest.raises(InputError, match="problem 1: alpha must be a finite number, got nan"):
        design_cells(ax, ax, float("nan"), 12, backend="numpy")
